"""The training side of the vision stage: data sets, fine-tuning, evaluation and build-time weight import.

Nothing here runs when a photo is estimated: ``pose2robot estimate`` (and the pipeline, service and viewer
behind it) import only the run-time modules of :mod:`pose2robot.vision`, and never a module of this package
(``tests/vision/test_runtime_imports.py`` checks it). The commands and scripts that use it:
``pose2robot train`` (:mod:`.blazepose.finetune`), ``pose2robot evaluate`` (:mod:`.evaluate`), the
``scripts/eval_*.py`` evaluations and ``scripts/import_*.py`` (the build-time MediaPipe import).

* :mod:`.lspet` - the LSP / LSPET annotations and the one train/validation split;
* :mod:`.evaluate` - the full-path evaluation behind ``pose2robot evaluate``;
* :mod:`.blazepose` - BlazePose fine-tuning, its crops, two-person composites, and the build-time import.
"""
