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


# ---- issue 13 item 10: Pillow decodes, exactly as OpenCV's IMREAD_COLOR did, and libjpeg stays quiet ----


def _cv2_rgb(data: bytes) -> np.ndarray:
    return cv2.cvtColor(cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def _encodings() -> dict[str, bytes]:
    import io

    from PIL import Image

    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), (5, 5), 2)
    out = {ext: cv2.imencode(ext, img)[1].tobytes() for ext in (".png", ".jpg", ".bmp", ".tiff", ".webp")}
    out["grey16.png"] = cv2.imencode(".png", rng.integers(0, 65535, (40, 50), dtype=np.uint16))[1].tobytes()
    out["rgb16.png"] = cv2.imencode(".png", rng.integers(0, 65535, (40, 50, 3), dtype=np.uint16))[1].tobytes()
    out["rgba.png"] = cv2.imencode(".png", np.dstack([img, np.full(img.shape[:2], 100, np.uint8)]))[1].tobytes()
    out["grey.jpg"] = cv2.imencode(".jpg", img[..., 0])[1].tobytes()
    buf = io.BytesIO()
    Image.fromarray(img).convert("P").save(buf, "PNG")
    out["palette.png"] = buf.getvalue()
    buf = io.BytesIO()
    exif = Image.Exif()
    exif[0x0112] = 6  # orientation: rotate 90° clockwise to display
    Image.fromarray(img).save(buf, "JPEG", exif=exif.tobytes())
    out["exif_rotated.jpg"] = buf.getvalue()
    return out


ENCODINGS = _encodings()


@pytest.mark.parametrize("name", sorted(ENCODINGS))
def test_pillow_decodes_as_opencv_did(name: str) -> None:
    """The decoder changed from OpenCV to Pillow; the pixels did not (EXIF turn, 16-bit, alpha, palette)."""
    np.testing.assert_array_equal(decode_image(ENCODINGS[name]), _cv2_rgb(ENCODINGS[name]))


def _damaged_jpeg() -> bytes:
    """A JPEG with a run of bytes overwritten mid-scan: OpenCV printed "Corrupt JPEG data: premature end of
    data segment" on stderr and returned a half-grey image."""
    data = bytearray(ENCODINGS[".jpg"])
    for i in range(len(data) // 2, len(data) // 2 + 50, 7):
        data[i] = 0xFF
    return bytes(data)


def test_a_damaged_jpeg_is_one_error_and_nothing_on_stderr(capfd: pytest.CaptureFixture) -> None:
    with pytest.raises(InvalidImage, match="not an image or corrupt"):
        decode_image(_damaged_jpeg())
    out, err = capfd.readouterr()  # file descriptors 1 and 2: what libjpeg would write
    assert (out, err) == ("", "")


def test_the_cli_prints_only_its_own_line_for_a_damaged_jpeg(tmp_path: Path) -> None:
    import subprocess
    import sys

    path = tmp_path / "damaged.jpg"
    path.write_bytes(_damaged_jpeg())
    proc = subprocess.run(
        [sys.executable, "-m", "pose2robot", "estimate", str(path)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2 and proc.stdout == ""
    [line] = proc.stderr.splitlines()
    assert line.startswith("pose2robot estimate: error: ") and "Corrupt JPEG" not in line
