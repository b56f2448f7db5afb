"""The names of the pose estimator backends, the default one and the deprecated aliases (no heavy imports:
the command line's ``--help`` reads them before torch loads).

BlazePose (the fine-tuned BlazePose GHUM network behind MediaPipe's person detector) is the default: it
measures 67.0 % PCK@0.2 on the LSPET validation split against PoseNet's 45.0 % (docs/vision.md). PoseNet
(``posenet``; ``ours``, its former name, still works) stays selectable: its finder is the detector's
fallback and its lifter gives BlazePose's 3D joints."""

from __future__ import annotations

#: The estimator backends a user can pick; the first, BlazePose, is the default.
BACKENDS: tuple[str, ...] = ("blazepose", "posenet", "mediapipe")
#: The default backend of ``make_estimator`` and of every command that takes ``--backend``.
DEFAULT_BACKEND = "blazepose"
#: Deprecated backend names that still work: ``ours`` is PoseNet's name from before BlazePose was the default.
DEPRECATED_BACKENDS: dict[str, str] = {"ours": "posenet"}


def canonical_backend(backend: str) -> str:
    """``backend`` with a deprecated alias (``ours``) replaced by its name (``posenet``); others unchanged."""
    return DEPRECATED_BACKENDS.get(backend, backend)
