"""What the service remembers between requests: recent transfers and the semi-automatic twin.

One robot cell has one operator twin: ``twin`` is the pose the semi-automatic mode edits (it starts
neutral and becomes the recognised twin after every image transfer); ``last_recognised`` is the twin of
the latest image transfer, the starting point of ``POST /api/twin/reset {"from": "last"}``. Both are the
person's pose: an image transfer mapped mirrored keeps its twin reflected back (``mirror_twin``), so the
sliders move the person's own joints and the mapping reflects them again. ``robot`` is the robot the page
chose (``robots.ROBOTS``): image uploads and the twin are mapped onto it. Transfers are kept in arrival
order, at most ``max_transfers`` (oldest dropped). Every read-modify-write holds the lock.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable

import numpy as np

from pose2robot.pipeline import Transfer
from pose2robot.service.errors import ServiceError
from pose2robot.twins.human.model import HumanTwin, TwinPose, mirror_twin

STARTS = ("current", "last", "neutral")
#: Decoded input images kept for reports, newest first, at most this many pixels in all (~150 MB).
MAX_KEPT_PIXELS = 50_000_000


class Session:
    def __init__(self, max_transfers: int = 256, max_kept_pixels: int = MAX_KEPT_PIXELS, robot: str = "yumi") -> None:
        self.max_transfers = max_transfers
        self._robot = robot
        self.max_kept_pixels = max_kept_pixels
        self._images: OrderedDict[str, np.ndarray] = OrderedDict()  # transfer id -> (H, W, 3) uint8 RGB
        self._lock = threading.Lock()
        self._transfers: OrderedDict[str, Transfer] = OrderedDict()
        self._mirrored: set[str] = set()  # transfers mapped with MappingConfig(mirror=True)
        self._twin = HumanTwin.default().rest_pose()
        self._last_recognised: TwinPose | None = None

    # ---- transfers -------------------------------------------------------------------------------
    def add(self, transfer: Transfer, mirror: bool | None = None) -> None:
        """Store (or replace, after delivery) a transfer; an image transfer also becomes the twin.
        ``mirror``: whether it was mapped mirrored (None: keep what is known)."""
        with self._lock:
            self._transfers[transfer.id] = transfer
            self._transfers.move_to_end(transfer.id)
            if mirror is not None:
                (self._mirrored.add if mirror else self._mirrored.discard)(transfer.id)
            while len(self._transfers) > self.max_transfers:
                old, _ = self._transfers.popitem(last=False)
                self._mirrored.discard(old)
                self._images.pop(old, None)
            if transfer.source == "image":  # the person's pose (the mapped twin reflected back when mirrored)
                twin = transfer.mapping.twin
                self._last_recognised = self._twin = mirror_twin(twin) if transfer.id in self._mirrored else twin

    def get(self, transfer_id: str) -> Transfer:
        with self._lock:
            transfer = self._transfers.get(transfer_id)
            kept = len(self._transfers)
        if transfer is None:
            raise ServiceError(
                404,
                "NotFound",
                f"no transfer {transfer_id!r}; the service keeps the last "
                f"{self.max_transfers} transfers ({kept} now) until it restarts",
            )
        return transfer

    def keep_image(self, transfer_id: str, rgb: np.ndarray) -> None:
        """Keep an image transfer's input for its report, dropping the oldest beyond the pixel budget."""
        with self._lock:
            self._images[transfer_id] = rgb
            while (
                len(self._images) > 1
                and sum(im.shape[0] * im.shape[1] for im in self._images.values()) > self.max_kept_pixels
            ):
                self._images.popitem(last=False)

    def image(self, transfer_id: str) -> np.ndarray | None:
        with self._lock:
            return self._images.get(transfer_id)

    def is_mirrored(self, transfer_id: str) -> bool:
        with self._lock:
            return transfer_id in self._mirrored

    def latest(self, delivered: bool = False) -> Transfer | None:
        with self._lock:
            for transfer in reversed(self._transfers.values()):
                if not delivered or transfer.delivery is not None:
                    return transfer
        return None

    # ---- the chosen robot ---------------------------------------------------------------------------
    @property
    def robot(self) -> str:
        with self._lock:
            return self._robot

    def choose_robot(self, robot: str) -> str:
        from pose2robot.robots import ROBOTS

        if robot not in ROBOTS:
            raise ServiceError(400, "InvalidInput", f"unknown robot {robot!r}; valid: {', '.join(ROBOTS)}")
        with self._lock:
            self._robot = robot
        return robot

    # ---- the semi-automatic twin -----------------------------------------------------------------
    @property
    def twin(self) -> TwinPose:
        with self._lock:
            return self._twin

    @property
    def has_recognised(self) -> bool:
        with self._lock:
            return self._last_recognised is not None

    def _start(self, start: str) -> TwinPose:
        if start == "current":
            return self._twin
        if start == "neutral":
            return HumanTwin.default().rest_pose()
        if start == "last":
            if self._last_recognised is None:
                raise ServiceError(
                    409,
                    "NoRecognisedPose",
                    "no image has been recognised yet, so there is no "
                    '"last" pose; upload a photo first or use "neutral"',
                )
            return self._last_recognised
        raise ServiceError(400, "InvalidInput", f"unknown start {start!r}; valid: {', '.join(STARTS)}")

    def update_twin(self, start: str, edit: Callable[[TwinPose], TwinPose] | None = None) -> TwinPose:
        """Atomically: take the ``start`` pose ("current", "last", "neutral"), apply ``edit`` (which may
        raise; then nothing changes) and make the result the twin."""
        with self._lock:
            pose = self._start(start)
            if edit is not None:
                pose = edit(pose)
            self._twin = pose
            return pose
