"""A caller's person box (``--box``, ``?box=``): clipped to the image, refused when it cannot be used.

Issue 13 item 4: ``0,0,1e308,1e308`` reached the crop unclipped, its scale underflowed to 0 and
``warp_downscale`` divided by it (ZeroDivisionError, a 500 in the service, a traceback in the CLI).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.vision.geometry import MIN_BOX_PX, clip_box, crop_transform, given_box, warp_downscale

H, W = 120, 200


@pytest.mark.parametrize(
    ("box", "clipped"),
    [
        ((10, 20, 50, 100), (10, 20, 50, 100)),  # inside: unchanged
        ((-30, -5, 50, 100), (0, 0, 50, 100)),  # partly outside: cut at the border
        ((0, 0, 1e308, 1e308), (0, 0, W, H)),  # absurdly large: the whole image
        ((-1e308, -1e308, 1e308, 1e308), (0, 0, W, H)),
    ],
)
def test_a_box_is_clipped_to_the_image(box, clipped) -> None:
    assert clip_box(box, H, W) == clipped
    b = given_box(box, H, W)
    assert b.size_px == max(clipped[2] - clipped[0], clipped[3] - clipped[1])
    np.testing.assert_allclose(b.centre_px, [(clipped[0] + clipped[2]) / 2, (clipped[1] + clipped[3]) / 2])


def test_the_crop_of_a_huge_box_is_finite() -> None:
    """The path that crashed: the crop around the (now clipped) box renders."""
    b = given_box((0, 0, 1e308, 1e308), H, W)
    affine = crop_transform(b.centre_px, 1.25 * b.size_px, 64)
    assert np.all(np.isfinite(affine))
    crop = warp_downscale(np.zeros((H, W, 3), np.uint8), affine, 64)
    assert crop.shape == (64, 64, 3)


@pytest.mark.parametrize(
    ("box", "why"),
    [
        ((0, 0, float("nan"), 10), "not finite"),
        ((0, 0, float("inf"), 10), "not finite"),
        ((50, 0, 10, 50), "wrong order"),
        ((10, 10, 10, 50), "wrong order"),
        ((W, 0, W + 50, 50), "outside the image"),
        ((-50, -50, 0, 0), "outside the image"),
        ((W - 4, H - 4, 1e308, 1e308), "inside the image"),  # 4 x 4 px left after clipping
        ((0, 0, 3, 7.5), "inside the image"),  # smaller than MIN_BOX_PX
        ((1, 2, 3), "got (1, 2, 3)"),
        ("box", "got 'box'"),
        ((True, 0, 50, 50), None),  # bool is a number to numpy: accepted as 1.0 (it comes parsed from text)
    ],
)
def test_a_bad_box_names_the_image_and_what_is_valid(box, why) -> None:
    if why is None:
        assert clip_box(box, H, W) == (1.0, 0.0, 50.0, 50.0)
        return
    with pytest.raises(InvalidInput) as exc:
        clip_box(box, H, W)
    message = str(exc.value)
    assert why in message and f"{W}x{H}" in message and f"{MIN_BOX_PX:g} px" in message


DATA = Path(__file__).resolve().parents[1] / "data" / "vision"


def test_estimate_cli_with_a_huge_box_answers_and_a_box_outside_is_exit_2(capsys) -> None:
    """``pose2robot estimate --box 0,0,1e308,1e308`` gave a traceback (ZeroDivisionError); now the box is
    the whole image, and a box outside the image is exit 2 with a message that names it."""
    import cv2

    from pose2robot.cli.main import main

    golden = json.loads((DATA / "golden.json").read_text())
    person = next(n for n, g in golden["people"].items() if not g.get("no_person"))
    image = DATA / f"{person}.png"
    h, w = cv2.imread(str(image)).shape[:2]
    assert main(["estimate", str(image), "--json", "--box", "0,0,1e308,1e308", "--threads", "1"]) in (0, 3)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert main(["estimate", str(image), "--box", f"{w + 10},0,{w + 50},50", "--threads", "1"]) == 2
    err = capsys.readouterr().err
    assert "outside the image" in err and f"{w}x{h}" in err and "Traceback" not in err
