"""Reading images safely: size checked from the header before decoding, then Pillow decodes.

``decode_image(data)`` returns an (H, W, 3) uint8 RGB array or raises :class:`InvalidImage` naming the
problem: empty input, not an image (or corrupt), more than :data:`MAX_PIXELS` pixels (a decompression bomb:
the pixel count is read from the header, before anything is decoded), too small, or too many bytes.

Pillow rather than OpenCV decodes: libjpeg inside OpenCV writes its warnings ("Corrupt JPEG data: ...")
straight to the process's stderr, ahead of our own error, and decodes a damaged JPEG to a half-grey image;
Pillow turns the same damage into an exception, which becomes the one :class:`InvalidImage` line. The
result matches OpenCV's ``IMREAD_COLOR``: the EXIF orientation is applied, alpha is dropped, grey and
palette images are expanded to RGB, 16-bit images are scaled to 8 bits.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

from pose2robot.errors import InvalidImage

MAX_PIXELS = 40_000_000
MAX_BYTES = 200 * 1024 * 1024
MIN_SIDE = 16
_VALID = "a JPEG, PNG, BMP, TIFF or WebP image of at least 16x16 and at most 40 megapixels"


def _header_size(data: bytes, where: str) -> tuple[int, int] | None:
    """(width, height) from the header, None when Pillow does not know the format.

    Pillow itself refuses headers above twice its own pixel limit (DecompressionBombError) before we can
    read the size; that is reported here with the pixel count it names.
    """
    try:
        with Image.open(io.BytesIO(data)) as im:
            return int(im.size[0]), int(im.size[1])
    except Image.DecompressionBombError as exc:
        claimed = re.search(r"\((\d+) pixels\)", str(exc))
        what = f"{int(claimed.group(1)) / 1e6:.0f} megapixels" if claimed else "too many pixels"
        raise InvalidImage(f"{where}: the header claims {what} (a decompression bomb?); expected {_VALID}") from None
    except (UnidentifiedImageError, OSError, ValueError):
        return None


def _check_size(width: int, height: int, where: str) -> None:
    if width * height > MAX_PIXELS:
        raise InvalidImage(
            f"{where}: {width}x{height} = {width * height / 1e6:.1f} megapixels is too large; expected {_VALID}"
        )
    if min(width, height) < MIN_SIDE:
        raise InvalidImage(f"{where}: {width}x{height} is too small; expected {_VALID}")


def decode_image(data: bytes, where: str = "image") -> np.ndarray:
    """Encoded image bytes -> (H, W, 3) uint8 RGB (alpha dropped, grey expanded, 16-bit scaled)."""
    if len(data) == 0:
        raise InvalidImage(f"{where}: the file is empty; expected {_VALID}")
    if len(data) > MAX_BYTES:
        raise InvalidImage(f"{where}: {len(data) / 2**20:.0f} MiB is too large; expected {_VALID}")
    size = _header_size(data, where)
    if size is not None:
        _check_size(*size, where)
    rgb = _decode_rgb(data, where)
    _check_size(rgb.shape[1], rgb.shape[0], where)
    return rgb


#: Pillow's names of the formats in :data:`_VALID` (MPO: the multi-picture JPEG of many cameras).
_FORMATS = frozenset({"JPEG", "MPO", "PNG", "BMP", "DIB", "TIFF", "WEBP"})


def _decode_rgb(data: bytes, where: str) -> np.ndarray:
    try:
        with Image.open(io.BytesIO(data)) as im:
            if im.format not in _FORMATS:
                raise InvalidImage(f"{where}: a {im.format} image is not supported; expected {_VALID}")
            im.load()
            upright = ImageOps.exif_transpose(im)
            return _to_rgb8(upright)
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        detail = str(exc).split("\n")[0][:120]
        raise InvalidImage(f"{where}: not an image or corrupt ({detail}); expected {_VALID}") from None


def _to_rgb8(im: Image.Image) -> np.ndarray:
    """(H, W, 3) uint8 RGB of a decoded Pillow image of any mode."""
    if im.mode in ("I;16", "I;16L", "I;16B", "I;16N", "I"):  # 16-bit (or 32-bit) grey: the high byte
        grey = np.asarray(im).astype(np.int64)
        shift = 8 if im.mode.startswith("I;16") or int(grey.max(initial=0)) < 65536 else 24
        grey8 = np.clip(grey >> shift, 0, 255).astype(np.uint8)
        return np.ascontiguousarray(np.repeat(grey8[..., None], 3, axis=2))
    if im.mode == "F":
        grey8 = np.clip(np.nan_to_num(np.asarray(im)), 0, 255).astype(np.uint8)
        return np.ascontiguousarray(np.repeat(grey8[..., None], 3, axis=2))
    return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()


def read_image(path: str | Path) -> np.ndarray:
    """Decode an image file (see :func:`decode_image`); a missing or unreadable file is InvalidImage."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise InvalidImage(f"{path}: {size / 2**20:.0f} MiB is too large; expected {_VALID}")
        data = path.read_bytes()
    except FileNotFoundError:
        raise InvalidImage(f"{path}: no such file; expected {_VALID}") from None
    except IsADirectoryError:
        raise InvalidImage(f"{path}: is a folder, not an image file; expected {_VALID}") from None
    except OSError as exc:
        raise InvalidImage(f"{path}: cannot read ({exc.strerror}); expected {_VALID}") from None
    return decode_image(data, str(path))


def check_rgb(image: np.ndarray, where: str = "image") -> np.ndarray:
    """Validate an in-memory (H, W, 3) uint8 RGB array (the Python API's input)."""
    if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        shape = getattr(image, "shape", None)
        dtype = getattr(image, "dtype", type(image).__name__)
        raise InvalidImage(f"{where}: expected an (H, W, 3) uint8 RGB array, got shape {shape} dtype {dtype}")
    _check_size(image.shape[1], image.shape[0], where)
    return image
