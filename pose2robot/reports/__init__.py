"""Accuracy reports of transfers (paper 001, §4): type I/II, joint errors, figures, HTML and JSON.

``evaluation.py`` (the figures, from ``pose2robot.metrics``) -> ``figures.py`` (PNG) -> ``single.py``
(``build_report`` / ``write_report``) and ``batch.py`` (``run_batch``: the Fig. 8/9 table). docs/reports.md.
"""
