"""The 15 joints of the human skeleton and digital twin: names, tree, segments.

Names are the keys of every skeleton JSON (``{"joints": {name: [x, y, z]}}``). ``head`` is the top of
the head (vertex), ``neck`` the base of the neck between the shoulders, ``pelvis`` the midpoint between the
hip joints. Left/right are the person's own.

The tree is rooted at the pelvis. Every non-root joint ``j`` closes exactly one *segment*
``PARENT[j] -> j``; the twin's quaternion stored under ``j`` orients that segment (docs/conventions.md).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class HumanJoint(IntEnum):
    PELVIS = 0
    NECK = 1
    HEAD = 2
    LEFT_SHOULDER = 3
    LEFT_ELBOW = 4
    LEFT_WRIST = 5
    RIGHT_SHOULDER = 6
    RIGHT_ELBOW = 7
    RIGHT_WRIST = 8
    LEFT_HIP = 9
    LEFT_KNEE = 10
    LEFT_ANKLE = 11
    RIGHT_HIP = 12
    RIGHT_KNEE = 13
    RIGHT_ANKLE = 14

    @property
    def key(self) -> str:
        """Name used in JSON files and APIs, e.g. ``"left_elbow"``."""
        return self.name.lower()


J = HumanJoint
JOINT_NAMES: tuple[str, ...] = tuple(j.key for j in HumanJoint)
NAME_TO_JOINT = {j.key: j for j in HumanJoint}

#: Parent of every joint (the root's parent is None).
PARENT: dict[HumanJoint, HumanJoint | None] = {
    J.PELVIS: None,
    J.NECK: J.PELVIS,
    J.HEAD: J.NECK,
    J.LEFT_SHOULDER: J.NECK,
    J.LEFT_ELBOW: J.LEFT_SHOULDER,
    J.LEFT_WRIST: J.LEFT_ELBOW,
    J.RIGHT_SHOULDER: J.NECK,
    J.RIGHT_ELBOW: J.RIGHT_SHOULDER,
    J.RIGHT_WRIST: J.RIGHT_ELBOW,
    J.LEFT_HIP: J.PELVIS,
    J.LEFT_KNEE: J.LEFT_HIP,
    J.LEFT_ANKLE: J.LEFT_KNEE,
    J.RIGHT_HIP: J.PELVIS,
    J.RIGHT_KNEE: J.RIGHT_HIP,
    J.RIGHT_ANKLE: J.RIGHT_KNEE,
}
#: (15,) parent index per joint, -1 for the root; joints are ordered so that parents come first.
PARENT_INDEX: tuple[int, ...] = tuple(-1 if (p := PARENT[j]) is None else int(p) for j in HumanJoint)

#: Segment name of the segment that ends at each non-root joint.
SEGMENT_OF: dict[HumanJoint, str] = {
    J.NECK: "spine",
    J.HEAD: "head",
    J.LEFT_SHOULDER: "left_clavicle",
    J.LEFT_ELBOW: "left_upper_arm",
    J.LEFT_WRIST: "left_forearm",
    J.RIGHT_SHOULDER: "right_clavicle",
    J.RIGHT_ELBOW: "right_upper_arm",
    J.RIGHT_WRIST: "right_forearm",
    J.LEFT_HIP: "left_pelvis",
    J.LEFT_KNEE: "left_thigh",
    J.LEFT_ANKLE: "left_shank",
    J.RIGHT_HIP: "right_pelvis",
    J.RIGHT_KNEE: "right_thigh",
    J.RIGHT_ANKLE: "right_shank",
}

#: The sides of a body, its own left then right (the person's for the human twin, the robot's for its arms).
SIDES: tuple[str, str] = ("left", "right")

#: The three joints of each arm, proximal to distal.
ARM_JOINTS: dict[str, tuple[HumanJoint, HumanJoint, HumanJoint]] = {
    "left": (J.LEFT_SHOULDER, J.LEFT_ELBOW, J.LEFT_WRIST),
    "right": (J.RIGHT_SHOULDER, J.RIGHT_ELBOW, J.RIGHT_WRIST),
}

#: Joint swapped with each joint when a skeleton is mirrored left <-> right.
MIRROR_OF: dict[HumanJoint, HumanJoint] = {
    j: HumanJoint[j.name.replace("LEFT", "TMP").replace("RIGHT", "LEFT").replace("TMP", "RIGHT")] for j in HumanJoint
}
#: The same as an index array: row ``j`` of a mirrored (15, ...) array is row ``MIRROR_INDEX[j]`` of the
#: original (``twins.human.skeleton.mirror_skeleton``, BlazePose fine-tuning's flipped crops).
MIRROR_INDEX: np.ndarray = np.array([int(MIRROR_OF[j]) for j in HumanJoint])
MIRROR_INDEX.setflags(write=False)
