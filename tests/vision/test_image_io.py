"""Image decoding: good files decode, every bad file is an InvalidImage naming the problem."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from pose2robot.errors import InvalidImage
from pose2robot.vision.image_io import check_rgb, decode_image, read_image


def png_header_only(width: int, height: int) -> bytes:
    """A PNG signature + IHDR chunk claiming width x height, with one tiny (valid) IDAT and IEND."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


@pytest.mark.parametrize("ext", [".png", ".jpg", ".bmp"])
def test_decodes_rgb(tmp_path: Path, ext: str) -> None:
    rgb = np.zeros((40, 60, 3), np.uint8)
    rgb[..., 0] = 200  # red
    path = tmp_path / f"img{ext}"
    cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    out = read_image(path)
    assert out.shape == (40, 60, 3) and out.dtype == np.uint8
    assert out[..., 0].mean() > 190 and out[..., 2].mean() < 10


def test_grey_and_alpha_become_rgb() -> None:
    ok, grey = cv2.imencode(".png", np.full((20, 30), 77, np.uint8))
    assert decode_image(grey.tobytes()).shape == (20, 30, 3)
    ok, rgba = cv2.imencode(".png", np.full((20, 30, 4), 77, np.uint8))
    assert decode_image(rgba.tobytes()).shape == (20, 30, 3)


@pytest.mark.parametrize(
    "data,match",
    [
        (b"", "empty"),
        (b"hello, this is not an image at all" * 10, "not an image"),
        (png_header_only(10000, 5000), "megapixels is too large"),
        (png_header_only(8, 8), "too small"),
    ],
)
def test_bad_bytes(data: bytes, match: str) -> None:
    with pytest.raises(InvalidImage, match=match):
        decode_image(data)


def test_truncated_jpeg_is_rejected_or_decoded_safely() -> None:
    ok, jpg = cv2.imencode(".jpg", np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8))
    with pytest.raises(InvalidImage):
        decode_image(jpg.tobytes()[:100])


def test_missing_file_and_folder(tmp_path: Path) -> None:
    with pytest.raises(InvalidImage, match="no such file"):
        read_image(tmp_path / "nope.jpg")
    with pytest.raises(InvalidImage, match="folder"):
        read_image(tmp_path)


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((10, 10), np.uint8),
        np.zeros((32, 32, 3), np.float32),
        np.zeros((32, 32, 4), np.uint8),
        [[1, 2, 3]],
    ],
)
def test_check_rgb_rejects_non_rgb_arrays(bad: object) -> None:
    with pytest.raises(InvalidImage, match="uint8 RGB"):
        check_rgb(bad)  # type: ignore[arg-type]


def _png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height but carries almost no data (a decompression bomb)."""

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


@pytest.mark.parametrize(
    ("width", "height", "match"),
    [
        (50_000, 50_000, r"claims 2500 megapixels"),  # beyond Pillow's own bomb limit
        (8_000, 8_000, r"8000x8000 = 64.0 megapixels is too large"),  # beyond ours only
    ],
)
def test_decompression_bomb_headers_are_refused_with_their_size(width: int, height: int, match: str) -> None:
    with pytest.raises(InvalidImage, match=match):
        decode_image(_png_header_only(width, height))
