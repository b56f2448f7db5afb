"""Image-plane geometry shared by training and inference: square crops, letterboxing, person boxes.

Pixel convention (OpenCV's): pixel ``i`` is centred on integer coordinate ``i``, spanning
``[i - 0.5, i + 0.5]``.
A *crop transform* is a 2x3 affine matrix ``A`` taking source pixel coordinates to crop pixel coordinates,
``p_crop = A[:, :2] @ p_src + A[:, 2]``; ``cv2.warpAffine(src, A, (S, S))`` renders the crop. Network outputs
are in *normalised crop units* ``u = (p_crop + 0.5) / S`` (0 and 1 are the crop edges).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pose2robot.errors import InvalidInput

#: Grey used for every area outside the source image (letterbox bars, crops past the border).
PAD_VALUE = 114


@dataclass(frozen=True)
class PersonBox:
    """Square-ish person extent in source pixels: ``centre_px`` (2,) and ``size_px`` = max(width, height)."""

    centre_px: np.ndarray
    size_px: float


def person_box(keypoints_px: np.ndarray, weights: np.ndarray | None = None) -> PersonBox:
    """Box of the keypoints (J, 2) with weight > 0.5 (all when ``weights`` is None or none qualify)."""
    pts = keypoints_px if weights is None else keypoints_px[np.asarray(weights) > 0.5]
    if len(pts) == 0:
        pts = keypoints_px
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return PersonBox(0.5 * (lo + hi), float(max(hi[0] - lo[0], hi[1] - lo[1], 1.0)))


#: A person box smaller than this on its longer side (pixels, after clipping to the image) is refused.
MIN_BOX_PX = 8.0


def clip_box(box: object, height: int, width: int) -> tuple[float, float, float, float]:
    """A caller's person box ``(x0, y0, x1, y1)`` (source pixels) clipped to the ``width x height`` image.

    The box must be 4 finite numbers with ``x0 < x1`` and ``y0 < y1`` that overlap the image; the part
    outside the image is cut off (the image spans ``[0, width] x [0, height]``), and what is left must be at
    least :data:`MIN_BOX_PX` on its longer side. Anything else is an :class:`InvalidInput` naming the box and
    the image size. Clipping keeps every later crop finite: a box of ``1e308`` pixels becomes the image.
    """
    valid = (
        f"a person box is (x0, y0, x1, y1) in pixels with x0 < x1, y0 < y1, finite, overlapping the "
        f"{width}x{height} image (the part outside it is cut off) and at least {MIN_BOX_PX:g} px on its longer "
        "side inside it"
    )
    try:
        b = np.asarray(box, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInput(f"{valid}; got {box!r}") from None
    if b.shape != (4,):
        raise InvalidInput(f"{valid}; got {box!r}")
    if not np.all(np.isfinite(b)):
        raise InvalidInput(f"{valid}; got {tuple(b.tolist())}, not finite")
    x0, y0, x1, y1 = (float(v) for v in b)
    if not (x0 < x1 and y0 < y1):
        raise InvalidInput(f"{valid}; got {(x0, y0, x1, y1)}, corners in the wrong order or equal")
    if x1 <= 0 or y1 <= 0 or x0 >= width or y0 >= height:
        raise InvalidInput(f"{valid}; got {(x0, y0, x1, y1)}, outside the image")
    clipped = (max(x0, 0.0), max(y0, 0.0), min(x1, float(width)), min(y1, float(height)))
    if max(clipped[2] - clipped[0], clipped[3] - clipped[1]) < MIN_BOX_PX:
        raise InvalidInput(f"{valid}; got {(x0, y0, x1, y1)}, {clipped} inside the image")
    return clipped


def given_box(box: object, height: int, width: int) -> PersonBox:
    """A caller's person box ``(x0, y0, x1, y1)`` (source pixels, the person's full extent) as a PersonBox,
    after :func:`clip_box` (InvalidInput unless it is a valid box overlapping the image)."""
    x0, y0, x1, y1 = clip_box(box, height, width)
    return PersonBox(np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)]), float(max(x1 - x0, y1 - y0)))


def parse_box(text: str) -> tuple[float, float, float, float]:
    """``"x0,y0,x1,y1"`` (pixels, as the CLI and the HTTP API take a person box) -> 4 floats; InvalidInput
    otherwise. The box itself is checked against the image by :func:`clip_box`."""
    try:
        values = tuple(float(v) for v in str(text).split(","))
    except ValueError:
        values = ()
    if len(values) != 4:
        raise InvalidInput(f"a person box is X0,Y0,X1,Y1 in pixels like 100,40,380,620; got {text!r}")
    return values


def crop_transform(
    centre_px: np.ndarray, side_px: float, out_size: int, rotation_deg: float = 0.0, flip: bool = False
) -> np.ndarray:
    """2x3 affine: the square of side ``side_px`` centred on ``centre_px`` (rotated by ``rotation_deg``
    counter-clockwise in the image, mirrored horizontally when ``flip``) onto an ``out_size`` square.

    ``p_crop = k R (p - c) + (S - 1) / 2`` with ``k = S / side``, then ``x -> S - 1 - x`` when flipped.
    """
    k = out_size / float(side_px)
    t = np.deg2rad(rotation_deg)
    rot = np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
    lin = k * rot
    half = (out_size - 1) / 2.0
    offset = np.array([half, half]) - lin @ np.asarray(centre_px, dtype=np.float64)
    affine = np.hstack([lin, offset[:, None]])
    if flip:
        affine = np.array([[-1.0, 0.0, out_size - 1.0], [0.0, 1.0, 0.0]]) @ np.vstack([affine, [0, 0, 1]])
    return affine


def letterbox_transform(height: int, width: int, out_size: int) -> np.ndarray:
    """2x3 affine fitting a whole ``height x width`` image, centred, into an ``out_size`` square."""
    side = float(max(height, width))
    return crop_transform(np.array([(width - 1) / 2.0, (height - 1) / 2.0]), side, out_size)


def apply_affine(affine: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map (..., 2) points with a 2x3 affine."""
    return points @ affine[:, :2].T + affine[:, 2]


def invert_affine(affine: np.ndarray) -> np.ndarray:
    """Inverse of a 2x3 affine (crop -> source)."""
    return cv2.invertAffineTransform(np.asarray(affine, dtype=np.float64))


def warp(image: np.ndarray, affine: np.ndarray, out_size: int, pad_value: int = PAD_VALUE) -> np.ndarray:
    """Render the crop (out_size, out_size, 3) uint8, bilinear, ``pad_value`` (grey) outside the image."""
    return cv2.warpAffine(
        image,
        affine,
        (out_size, out_size),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=(pad_value, pad_value, pad_value),
    )


def warp_downscale(image: np.ndarray, affine: np.ndarray, out_size: int, pad_value: int = PAD_VALUE) -> np.ndarray:
    """Like :func:`warp` but area-averaged first when shrinking by more than 2x (avoids aliasing)."""
    scale = float(np.sqrt(abs(np.linalg.det(affine[:, :2]))))
    if scale < 0.5:
        factor = int(1.0 / scale) // 2 * 2 or 1
        if factor > 1:
            h, w = image.shape[:2]
            small = cv2.resize(image, (max(1, w // factor), max(1, h // factor)), interpolation=cv2.INTER_AREA)
            pre = np.diag([w / max(1, w // factor), h / max(1, h // factor)])
            # small pixel centres: src = f (p + 0.5) - 0.5 -> p = (src + 0.5) / f - 0.5
            to_small = np.hstack([np.linalg.inv(pre), ((np.diag(np.linalg.inv(pre)) * 0.5) - 0.5)[:, None]])
            affine = affine @ np.vstack([invert_affine(to_small), [0, 0, 1]])
            image = small
    return warp(image, affine, out_size, pad_value)


def to_normalised(points_crop_px: np.ndarray, out_size: int) -> np.ndarray:
    """Crop pixels -> normalised crop units ``(p + 0.5) / S``."""
    return (points_crop_px + 0.5) / out_size


def from_normalised(points_norm: np.ndarray, out_size: int) -> np.ndarray:
    """Normalised crop units -> crop pixels."""
    return points_norm * out_size - 0.5
