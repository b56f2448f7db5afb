"""The optimisation report: (a), (b), (c) side by side as JSON, plus the matplotlib figures.

Figures (``plots`` folder): ``joints.png`` taught vs fitted vs optimised joint curves (each against its own
time), ``iterations.png`` best execution time per evaluation for (a) and (b) against the (c) bound.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pose2robot.motion.execution import DEFAULT_EXECUTION, Execution, execute
from pose2robot.motion.limits import MotionLimits, motion_limits
from pose2robot.motion.optimise import OptimisationResult, path_points
from pose2robot.motion.timefn import TimeFunction
from pose2robot.motion.topp import ToppResult


def _row(time_s: float, t_taught: float, **extra: Any) -> dict[str, Any]:
    pct = 100.0 * (1.0 - time_s / t_taught) if np.isfinite(time_s) and np.isfinite(t_taught) else float("nan")
    return {"time_s": float(time_s), "shortening_pct": round(pct, 2), **extra}


def optimisation_report(
    tf: TimeFunction,
    q_taught: np.ndarray,
    taught: Execution,
    results: dict[str, OptimisationResult],
    topp: ToppResult,
    plots: Path | None = None,
    limits: MotionLimits | None = None,
) -> dict[str, Any]:
    """The report JSON (``robot``, ``joint_names``, ``dt_s``, ``summary``, ``references``); ``limits``: the
    robot's (default: those of ``tf.robot``), which (c) executed is judged by as (a) and (b) are."""
    limits = limits if limits is not None else motion_limits(tf.robot)
    t_taught = float(taught.time_s[0])
    summary = {"taught": _row(t_taught, t_taught, max_deviation_rad=float(taught.max_deviation_rad[0]),
                              limit_hits=int(taught.limit_hits[0]))}  # fmt: skip
    refs: dict[str, Any] = {"taught": {"q_rad": q_taught.round(7).tolist()}}
    for name, r in results.items():
        ex = r.execution
        summary[name] = _row(r.best_time_s, t_taught, evaluations=r.evaluations,
                             max_deviation_rad=None if ex is None else float(ex.max_deviation_rad[0]),
                             limit_hits=None if ex is None else int(ex.limit_hits[0]),
                             kept_taught=r.kept_taught)  # fmt: skip
        if r.q_ref is not None:
            refs[name] = {"q_rad": r.q_ref.round(7).tolist(), "history_s": r.history_s}
    # (c) in both measures: the time-optimal traversal of the whole path (the physical bound) and the same
    # reference run through the robot model, which, like (a) and (b), is done once within the path tolerance
    # of the end pose (so it can finish a little before the traversal's end)
    path = path_points(tf, DEFAULT_EXECUTION.n_path_points)
    ex_c = execute(topp.q_ref[None], path, DEFAULT_EXECUTION, limits)
    summary["topp_bound"] = _row(topp.duration_s, t_taught, traversal=True)
    summary["topp_executed"] = _row(float(ex_c.time_s[0]), t_taught, max_deviation_rad=float(ex_c.max_deviation_rad[0]),
                                    limit_hits=int(ex_c.limit_hits[0]))  # fmt: skip
    for name, r in results.items():
        if r.q_ref is not None:
            summary[name]["reference_s"] = round(_reference_duration(r.q_ref), 4)
    refs["topp"] = {"q_rad": topp.q_ref.round(7).tolist()}
    if plots is not None:
        plot_figures(plots, tf, q_taught, results, topp, float(ex_c.time_s[0]))
    return {"robot": tf.robot, "joint_names": list(limits.joint_names), "dt_s": DEFAULT_EXECUTION.dt_s,
            "path_tol_rad": DEFAULT_EXECUTION.path_tol_rad, "summary": summary, "references": refs}  # fmt: skip


def _reference_duration(q_ref: np.ndarray, tol_rad: float = 1e-6) -> float:
    """Time until a reference reaches its final sample (and stays), to compare with the traversal bound."""
    moving = np.nonzero(np.max(np.abs(q_ref - q_ref[-1]), axis=1) > tol_rad)[0]
    return 0.0 if len(moving) == 0 else float((moving[-1] + 1) * DEFAULT_EXECUTION.dt_s)


def plot_figures(
    folder: Path,
    tf: TimeFunction,
    q_taught: np.ndarray,
    results: dict[str, OptimisationResult],
    topp: ToppResult,
    topp_executed_s: float | None = None,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    dt = DEFAULT_EXECUTION.dt_s
    moving = [j for j in range(q_taught.shape[1]) if np.ptp(q_taught[:, j]) > 1e-3]
    fig, axes = plt.subplots(len(moving), 1, figsize=(7, 1.6 * len(moving) + 0.5), sharex=True, squeeze=False)
    for ax, j in zip(axes[:, 0], moving, strict=True):
        ax.plot(np.arange(len(q_taught)) * dt, np.degrees(q_taught[:, j]), label="fitted (taught timing)")
        for name, r in results.items():
            if r.q_ref is not None:
                ax.plot(np.arange(len(r.q_ref)) * dt, np.degrees(r.q_ref[:, j]), label=f"optimised ({name})")
        ax.plot(np.arange(len(topp.q_ref)) * dt, np.degrees(topp.q_ref[:, j]), "--", label="TOPP bound")
        ax.set_ylabel(f"j{j} [deg]")
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(folder / "joints.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for name, r in results.items():
        ax.plot(np.arange(1, len(r.history_s) + 1), r.history_s, label=name)
    ax.axhline(topp.duration_s, color="k", ls="--", label="(c) TOPP bound (traversal)")
    if topp_executed_s is not None and np.isfinite(topp_executed_s):
        ax.axhline(topp_executed_s, color="grey", ls=":", label="(c) executed by the robot model")
    ax.set_xscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best execution time [s]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(folder / "iterations.png", dpi=110)
    plt.close(fig)
