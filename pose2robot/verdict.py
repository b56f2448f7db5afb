"""Honest uncertainty: the per-transfer quality verdict ``ok`` / ``uncertain`` and its reasons.

A transfer is ``uncertain`` when any rule below fires; each firing rule is one :class:`Reason` naming its
cause, the measured value and the threshold it crossed (and the joints, where joints are the cause). The
front ends refuse to send an uncertain pose to the robot without an explicit confirmation (``pose2robot run
--confirm-uncertain``, ``"confirm_uncertain": true`` on the API, a separate click on the page).

Rules (thresholds in :class:`Thresholds`, chosen and measured in docs/vision.md, "Verdict"):

* ``low_person_score``: the estimator's person score below ``min_person_score``;
* ``low_confidence_joints``: the mean confidence of the *mapped* joints (head, neck, shoulders, elbows,
  wrists, hips: the ones that set the chest frame, the arms and the head; the legs move no robot joint) is
  below ``min_mean_confidence``; the reason names the joints below that value, lowest first;
* ``ambiguous_person``: the estimator's detector found several people (``PoseEstimate.candidates``) and
  either no person box was given and another one scores at least ``max_runner_up_ratio`` of the chosen
  one, or another one's body square covers more than ``max_candidate_overlap`` of the chosen one's (the
  bodies overlap: the skeleton may take limbs of both, box or not), or the mapped joints reach more than
  ``max_skeleton_spill`` x the chosen body square's side outside it (BlazePose: only the ratio is on; the
  other two were measured not to separate, docs/vision.md);
* ``implausible_skeleton``: a mapped segment's share of the mapped segments' total length is more than
  ``max_segment_ratio`` times (or less than 1 / that) its anthropometric share (Drillis & Contini, the
  human twin's proportions);
* ``robot_unreachable``: the mapping held joints at their limits and the robot's arms are far from the
  person's (accuracy type II below ``min_type_ii_pct``);
* ``box_barely_overlaps``: a person box was given and fewer than ``min_box_inside`` of the mapped joints'
  2D keypoints lie inside it (the estimate is of someone, or something, beside the box).

A twin set by hand (semi-automatic mode) is ``ok`` by construction (:func:`by_hand`): the operator chose
every joint angle on the page and sees the robot's answer; nothing was estimated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cache
from typing import Any, Literal, Protocol

import numpy as np

from pose2robot.twins.human.anthropometry import Anthropometry
from pose2robot.twins.human.joints import JOINT_NAMES, PARENT_INDEX, SEGMENT_OF
from pose2robot.twins.human.joints import HumanJoint as J

#: The joints whose estimates move the robot: the chest frame (hips, neck, shoulders), the arms and the head.
MAPPED_JOINTS: tuple[J, ...] = (
    J.NECK, J.HEAD, J.LEFT_SHOULDER, J.LEFT_ELBOW, J.LEFT_WRIST, J.RIGHT_SHOULDER, J.RIGHT_ELBOW,
    J.RIGHT_WRIST, J.LEFT_HIP, J.RIGHT_HIP,
)  # fmt: skip
#: The segments between mapped joints (each named by the joint it ends at), for the plausibility rule.
MAPPED_SEGMENTS: tuple[J, ...] = (
    J.NECK, J.LEFT_SHOULDER, J.LEFT_ELBOW, J.LEFT_WRIST, J.RIGHT_SHOULDER, J.RIGHT_ELBOW, J.RIGHT_WRIST,
    J.LEFT_HIP, J.RIGHT_HIP,
)  # fmt: skip


class Cause(StrEnum):
    LOW_PERSON_SCORE = "low_person_score"
    LOW_CONFIDENCE_JOINTS = "low_confidence_joints"
    AMBIGUOUS_PERSON = "ambiguous_person"
    IMPLAUSIBLE_SKELETON = "implausible_skeleton"
    ROBOT_UNREACHABLE = "robot_unreachable"
    BOX_BARELY_OVERLAPS = "box_barely_overlaps"


@dataclass(frozen=True)
class Thresholds:
    """The verdict's thresholds (docs/vision.md, "Verdict": what each is and how it was chosen). The
    defaults are the ones for a skeleton given as such (no estimator); :data:`THRESHOLDS` has each backend's."""

    min_person_score: float = 0.75
    min_mean_confidence: float = 0.175
    max_runner_up_ratio: float = 0.8
    max_candidate_overlap: float = 1.0
    max_skeleton_spill: float = math.inf
    max_segment_ratio: float = 2.0
    min_type_ii_pct: float = 50.0
    min_box_inside: float = 0.5

    def __post_init__(self) -> None:
        unit = (
            "min_person_score",
            "min_mean_confidence",
            "max_runner_up_ratio",
            "max_candidate_overlap",
            "min_box_inside",
        )
        for name in unit:
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"Thresholds.{name} must be within [0, 1], got {getattr(self, name)}")
        if not self.max_skeleton_spill >= 0.0:
            raise ValueError(f"Thresholds.max_skeleton_spill must be >= 0, got {self.max_skeleton_spill}")
        if not self.max_segment_ratio >= 1.0:
            raise ValueError(f"Thresholds.max_segment_ratio must be >= 1, got {self.max_segment_ratio}")


DEFAULT_THRESHOLDS = Thresholds()
#: Per estimator backend (``PoseEstimate.backend``), measured on the LSPET validation split (docs/vision.md).
#: MediaPipe's network is BlazePose GHUM too: it takes BlazePose's values (not measured: not installed here).
THRESHOLDS: dict[str, Thresholds] = {
    # ours: its person score is ~1.0 on good and bad estimates alike (0.5 is the estimator's own floor: the
    # rule is off), and its lifter's proportions do not tell good from bad (the segment rule is off)
    "ours": Thresholds(min_person_score=0.5, min_mean_confidence=0.175, max_segment_ratio=math.inf),
    # blazepose (detector first crop): score, confidence and segments from verdict_thresholds.py --choose 0.25
    # (the confidence rule is off: 0.0); the runner-up ratio from eval_ambiguity.py (two-person composites)
    "blazepose": Thresholds(
        min_person_score=0.775, min_mean_confidence=0.0, max_runner_up_ratio=0.85, max_segment_ratio=1.5
    ),
}
THRESHOLDS["mediapipe"] = THRESHOLDS["blazepose"]


def thresholds_for(backend: str | None) -> Thresholds:
    """The thresholds of an estimator backend (an unknown one gets ours), or for a skeleton (None)."""
    if backend is None:
        return DEFAULT_THRESHOLDS
    return THRESHOLDS.get(backend, THRESHOLDS["ours"])


@dataclass(frozen=True)
class Reason:
    """One rule that fired: ``cause``, the ``measured`` value against ``threshold`` (``message`` says which
    way and what it means), and the ``joints`` concerned (names, may be empty)."""

    cause: Cause
    measured: float
    threshold: float
    message: str
    joints: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "cause": str(self.cause),
            "measured": round(float(self.measured), 4),
            "threshold": round(float(self.threshold), 4),
            "message": self.message,
        }
        if self.joints:
            out["joints"] = list(self.joints)
        return out


@dataclass(frozen=True)
class Verdict:
    """``status`` "ok" or "uncertain" (uncertain iff ``reasons``); ``basis``: what was judged ("estimate",
    "skeleton" or "hand-set twin")."""

    reasons: tuple[Reason, ...] = ()
    basis: str = "estimate"
    status: Literal["ok", "uncertain"] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", "uncertain" if self.reasons else "ok")

    @property
    def ok(self) -> bool:
        return not self.reasons

    def explain(self) -> str:
        """One line: "ok", or "uncertain: reason; reason"."""
        return "ok" if self.ok else "uncertain: " + "; ".join(r.message for r in self.reasons)

    def to_json(self) -> dict[str, Any]:
        return {"status": self.status, "basis": self.basis, "reasons": [r.to_json() for r in self.reasons]}


def by_hand() -> Verdict:
    """Semi-automatic mode: every angle was set by the operator; nothing estimated, ``ok`` by construction."""
    return Verdict((), basis="hand-set twin")


# ---- the rules (pure: numbers in, a Reason or None out) ------------------------------------------------
def person_score_rule(score: float, t: Thresholds = DEFAULT_THRESHOLDS) -> Reason | None:
    if score >= t.min_person_score:
        return None
    return Reason(
        Cause.LOW_PERSON_SCORE,
        score,
        t.min_person_score,
        f"person score {score:.3f} is below {t.min_person_score:g}: the estimator is unsure a person is there",
    )


def confidence_rule(confidence: np.ndarray, t: Thresholds = DEFAULT_THRESHOLDS) -> Reason | None:
    """``confidence`` (15,) per joint in [0, 1]."""
    c = np.asarray(confidence, dtype=float)[list(MAPPED_JOINTS)]
    mean = float(c.mean())
    if mean >= t.min_mean_confidence:
        return None
    order = np.argsort(c, kind="stable")
    low = tuple(JOINT_NAMES[MAPPED_JOINTS[k]] for k in order if c[k] < t.min_mean_confidence)
    values = ", ".join(f"{JOINT_NAMES[MAPPED_JOINTS[k]]} {c[k]:.2f}" for k in order if c[k] < t.min_mean_confidence)
    return Reason(
        Cause.LOW_CONFIDENCE_JOINTS,
        mean,
        t.min_mean_confidence,
        f"the joints that move the robot have a mean confidence of {mean:.3f}, below {t.min_mean_confidence:g}; "
        f"below {t.min_mean_confidence:g}: {values}",
        low,
    )


class PersonCandidate(Protocol):
    """A person the estimator's detector found (:class:`pose2robot.vision.result.Candidate`)."""

    @property
    def score(self) -> float: ...
    @property
    def box_px(self) -> tuple[float, float, float, float]: ...
    @property
    def chosen(self) -> bool: ...


def candidate_features(candidates: Sequence[PersonCandidate]) -> tuple[int, float, float]:
    """(index of the chosen candidate (the best score when none is marked), the best other score over the
    chosen one's, the largest share of the chosen one's body square that another's covers); (k, 0, 0)
    with fewer than two candidates."""
    scores = np.array([float(c.score) for c in candidates])
    marked = [i for i, c in enumerate(candidates) if c.chosen]
    k = marked[0] if marked else int(np.argmax(scores))
    if len(candidates) < 2:
        return k, 0.0, 0.0
    others = [i for i in range(len(candidates)) if i != k]
    best = float(scores[k])
    ratio = float(scores[others].max()) / best if best > 0 else 1.0
    x0, y0, x1, y1 = (float(v) for v in candidates[k].box_px)
    area = max(x1 - x0, 0.0) * max(y1 - y0, 0.0)
    cover = 0.0
    for i in others:
        a0, b0, a1, b1 = (float(v) for v in candidates[i].box_px)
        inter = max(min(x1, a1) - max(x0, a0), 0.0) * max(min(y1, b1) - max(y0, b0), 0.0)
        cover = max(cover, inter / area if area > 0 else 0.0)
    return k, ratio, cover


def skeleton_spill(candidates: Sequence[PersonCandidate], keypoints_px: np.ndarray) -> float:
    """How far the mapped joints' 2D keypoints (15, 2) reach outside the chosen candidate's body square: the
    largest distance outside it over the square's side (0 when all lie inside; 0 without candidates)."""
    if not candidates:
        return 0.0
    k, _, _ = candidate_features(candidates)
    x0, y0, x1, y1 = (float(v) for v in candidates[k].box_px)
    kp = np.asarray(keypoints_px, dtype=float)[list(MAPPED_JOINTS)]
    dx = np.maximum(np.maximum(x0 - kp[:, 0], kp[:, 0] - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - kp[:, 1], kp[:, 1] - y1), 0.0)
    side = max(x1 - x0, y1 - y0, 1e-9)
    return float(np.hypot(dx, dy).max() / side)


def candidates_rule(
    candidates: Sequence[PersonCandidate] | None,
    box_given: bool = False,
    t: Thresholds = DEFAULT_THRESHOLDS,
    keypoints_px: np.ndarray | None = None,
) -> Reason | None:
    """``candidates``: the people the detector found (one marked ``chosen``); ``box_given``: whether a person
    box chose among them (then a close runner-up is no ambiguity; overlapping bodies still are);
    ``keypoints_px`` (15, 2): the estimate's 2D joints (for the spill test: joints far outside the chosen
    person's body square belong to someone, or something, else)."""
    if not candidates:
        return None
    k, ratio, cover = candidate_features(candidates)
    spill = 0.0 if keypoints_px is None else skeleton_spill(candidates, keypoints_px)
    close = len(candidates) >= 2 and not box_given and ratio >= t.max_runner_up_ratio
    overlapping = len(candidates) >= 2 and cover > t.max_candidate_overlap
    spilling = spill > t.max_skeleton_spill
    if not (close or overlapping or spilling):
        return None
    others = sorted((float(c.score) for i, c in enumerate(candidates) if i != k), reverse=True)
    scores = ", ".join([f"{float(candidates[k].score):.2f} (chosen)"] + [f"{v:.2f}" for v in others])
    why = []
    if close:
        why.append(f"the runner-up scores {ratio:.2f} of the chosen one (ambiguous from {t.max_runner_up_ratio:g})")
    if overlapping:
        why.append(f"another body covers {cover:.0%} of the chosen one's square (more than "
                   f"{t.max_candidate_overlap:.0%}: the skeleton may mix them)")  # fmt: skip
    if spilling:
        why.append(f"joints reach {spill:.2f} of its side outside the chosen person's square (more than "
                   f"{t.max_skeleton_spill:g}: they may be another person's)")  # fmt: skip
    measured, threshold = ((ratio, t.max_runner_up_ratio) if close else (cover, t.max_candidate_overlap)
                           if overlapping else (spill, t.max_skeleton_spill))  # fmt: skip
    return Reason(
        Cause.AMBIGUOUS_PERSON,
        measured,
        threshold,
        f"{len(candidates)} {'people' if len(candidates) > 1 else 'person'} found, scores {scores}: "
        f"{'; '.join(why)}; the pose may be another person's" + ("" if box_given else "; give a person box to choose"),
    )


@cache
def _reference_shares() -> np.ndarray:
    return segment_shares(Anthropometry().rest_positions())


def segment_shares(p_m: np.ndarray) -> np.ndarray:
    """(len(MAPPED_SEGMENTS),) each mapped segment's length over the mapped segments' total."""
    p = np.asarray(p_m, dtype=float)
    lengths = np.array([np.linalg.norm(p[j] - p[PARENT_INDEX[j]]) for j in MAPPED_SEGMENTS])
    total = float(lengths.sum())
    return lengths / total if total > 0 else np.full(len(lengths), np.nan)


def segment_ratios(p_m: np.ndarray) -> np.ndarray:
    """Each mapped segment's share against its anthropometric share (1 = the human twin's proportions)."""
    return segment_shares(p_m) / _reference_shares()


def skeleton_rule(p_m: np.ndarray, t: Thresholds = DEFAULT_THRESHOLDS) -> Reason | None:
    """``p_m`` (15, 3) joints (any rigid frame, any scale)."""
    ratios = segment_ratios(p_m)
    off = np.maximum(ratios, 1.0 / np.maximum(ratios, 1e-9))  # >= 1: how many times too long or too short
    bad = [int(k) for k in np.flatnonzero(~(off <= t.max_segment_ratio))]
    if not bad:
        return None
    worst = max(bad, key=lambda k: off[k])
    names = tuple(SEGMENT_OF[MAPPED_SEGMENTS[k]] for k in bad)
    parts = ", ".join(f"{SEGMENT_OF[MAPPED_SEGMENTS[k]]} {ratios[k]:.2f}×" for k in bad)
    return Reason(
        Cause.IMPLAUSIBLE_SKELETON,
        float(off[worst]),
        t.max_segment_ratio,
        f"implausible proportions: segment length against the human body's share ({parts}; a factor of "
        f"{t.max_segment_ratio:g} either way is tolerated)",
        names,
    )


def robot_rule(saturated: Sequence[str], type_ii_pct: float, t: Thresholds = DEFAULT_THRESHOLDS) -> Reason | None:
    """``saturated``: the robot joints the mapping held at a limit; ``type_ii_pct``: accuracy type II (mean)."""
    if not saturated or type_ii_pct >= t.min_type_ii_pct:
        return None
    return Reason(
        Cause.ROBOT_UNREACHABLE,
        type_ii_pct,
        t.min_type_ii_pct,
        f"the robot cannot reach this pose: held at limits ({', '.join(saturated)}), accuracy type II "
        f"{type_ii_pct:.1f} % is below {t.min_type_ii_pct:.0f} %",
        tuple(saturated),
    )


def box_rule(
    box: Sequence[float] | None, keypoints_px: np.ndarray, t: Thresholds = DEFAULT_THRESHOLDS
) -> Reason | None:
    """``box`` (x0, y0, x1, y1) px as given; ``keypoints_px`` (15, 2) the estimate's 2D joints."""
    if box is None:
        return None
    x0, y0, x1, y1 = (float(v) for v in box)
    kp = np.asarray(keypoints_px, dtype=float)[list(MAPPED_JOINTS)]
    inside = (kp[:, 0] >= x0) & (kp[:, 0] <= x1) & (kp[:, 1] >= y0) & (kp[:, 1] <= y1)
    share = float(inside.mean())
    if share >= t.min_box_inside:
        return None
    outside = tuple(JOINT_NAMES[j] for j, i in zip(MAPPED_JOINTS, inside, strict=True) if not i)
    return Reason(
        Cause.BOX_BARELY_OVERLAPS,
        share,
        t.min_box_inside,
        f"only {share:.0%} of the estimated upper body lies inside the given box (at least "
        f"{t.min_box_inside:.0%} expected): the box barely overlaps the person found",
        outside,
    )


# ---- a whole transfer ------------------------------------------------------------------------------
def judge(
    *,
    p_m: np.ndarray,
    saturated: Sequence[str],
    type_ii_pct: float,
    person_score: float | None = None,
    confidence: np.ndarray | None = None,
    keypoints_px: np.ndarray | None = None,
    box: Sequence[float] | None = None,
    candidates: Sequence[PersonCandidate] | None = None,
    thresholds: Thresholds = DEFAULT_THRESHOLDS,
) -> Verdict:
    """The verdict of one transfer. ``p_m`` (15, 3): the skeleton mapped; ``saturated``, ``type_ii_pct``:
    the mapping's. The estimate's parts (``person_score``, ``confidence`` (15,), ``keypoints_px`` (15, 2),
    the given ``box``, the detector's ``candidates``) where the skeleton came from an image; without them (a skeleton
    given as such) only the skeleton and the robot are judged."""
    t = thresholds
    found = [skeleton_rule(p_m, t), robot_rule(saturated, type_ii_pct, t)]
    if person_score is not None:
        found.insert(0, person_score_rule(person_score, t))
    if confidence is not None:
        found.insert(1, confidence_rule(confidence, t))
    found.insert(2, candidates_rule(candidates, box is not None, t, keypoints_px))
    if keypoints_px is not None:
        found.append(box_rule(box, keypoints_px, t))
    basis = "estimate" if person_score is not None or confidence is not None else "skeleton"
    return Verdict(tuple(r for r in found if r is not None), basis=basis)
