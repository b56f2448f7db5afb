"""Domain randomisation of how a rendered body looks: clothing, skin, backgrounds, occluders, image noise.

Everything is drawn from an explicit ``numpy.random.Generator`` so a seed reproduces an image. Textures
are image-space patterns (stripes, checks, blotches) modulated by the rasteriser's Lambert shade.
Background patches from real photographs (LSPET) are cut *away from the labelled person*: outside the
box of the 14 keypoints grown by 25 % of its size on every side.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pose2robot.errors import InvalidInput

log = logging.getLogger(__name__)

#: RGB skin tones (light to dark), jittered per sample.
SKIN_TONES = np.array(
    [
        [255, 224, 196],
        [234, 192, 160],
        [214, 170, 135],
        [190, 140, 100],
        [160, 110, 75],
        [120, 80, 55],
        [90, 60, 40],
    ],
    dtype=float,
)


def random_colour(rng: np.random.Generator) -> np.ndarray:
    """An RGB colour (3,) in 0..255, uniform hue, varied saturation and value."""
    hsv = np.array([[[rng.uniform(0, 180), rng.uniform(0, 255), rng.uniform(30, 255)]]], dtype=np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0].astype(float)


def skin_colour(rng: np.random.Generator) -> np.ndarray:
    return np.clip(SKIN_TONES[rng.integers(len(SKIN_TONES))] * rng.uniform(0.85, 1.1, 3), 0, 255)


def pattern(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """(h, w, 3) float RGB texture: plain, stripes, checks or blotches in one or two random colours."""
    c0, c1 = random_colour(rng), random_colour(rng)
    kind = rng.choice(["plain", "plain", "stripes", "checks", "blotches"])
    if kind == "plain":
        return np.broadcast_to(c0, (h, w, 3)).copy()
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    if kind in ("stripes", "checks"):
        period = rng.uniform(3, 16)
        t = rng.uniform(0, np.pi)
        s = np.sin(2 * np.pi * (xx * np.cos(t) + yy * np.sin(t)) / period) > 0
        if kind == "checks":
            s ^= np.sin(2 * np.pi * (-xx * np.sin(t) + yy * np.cos(t)) / period) > 0
        m = s.astype(float)
    else:
        low = rng.uniform(0, 1, (rng.integers(3, 9), rng.integers(3, 9)))
        m = cv2.resize(low, (w, h), interpolation=cv2.INTER_CUBIC) > 0.5
        m = m.astype(float)
    return m[..., None] * c0 + (1 - m[..., None]) * c1


def procedural_background(rng: np.random.Generator, size: int) -> np.ndarray:
    """(size, size, 3) uint8: a gradient, smooth noise, a pattern or random clutter (boxes and lines)."""
    kind = rng.choice(["gradient", "noise", "pattern", "clutter"])
    if kind == "gradient":
        t = np.linspace(0, 1, size)
        g = t[None, :] if rng.uniform() < 0.5 else t[:, None]
        img = (1 - g)[..., None] * random_colour(rng) + g[..., None] * random_colour(rng)
        img = np.broadcast_to(img, (size, size, 3))
    elif kind == "noise":
        n = rng.integers(2, 16)
        img = cv2.resize(rng.uniform(0, 255, (n, n, 3)), (size, size), interpolation=cv2.INTER_CUBIC)
    elif kind == "pattern":
        img = pattern(rng, size, size) * rng.uniform(0.5, 1.0)
    else:
        img = np.broadcast_to(random_colour(rng), (size, size, 3)).copy()
        for _ in range(rng.integers(3, 12)):
            p0 = rng.integers(0, size, 2)
            p1 = p0 + rng.integers(-size // 2, size // 2, 2)
            colour = tuple(float(c) for c in random_colour(rng))
            if rng.uniform() < 0.5:
                cv2.rectangle(img, tuple(int(v) for v in p0), tuple(int(v) for v in p1), colour, -1)
            else:
                cv2.line(img, tuple(int(v) for v in p0), tuple(int(v) for v in p1), colour, int(rng.integers(1, 5)))
    return np.clip(img, 0, 255).astype(np.uint8)


def person_free_patches(
    image: np.ndarray, keypoints_px: np.ndarray, min_side: int = 32, margin: float = 0.25
) -> list[tuple[int, int, int]]:
    """Largest squares ``(x0, y0, side)`` of ``image`` in each of the four strips (left, right, above,
    below) outside the person's keypoint box grown by ``margin`` x its size; only those >= ``min_side``."""
    h, w = image.shape[:2]
    pts = keypoints_px[np.all(np.isfinite(keypoints_px), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    grow = margin * (hi - lo) + 4
    x0, y0 = np.floor(lo - grow).astype(int)
    x1, y1 = np.ceil(hi + grow).astype(int)
    strips = [(0, 0, x0, h), (x1, 0, w, h), (0, 0, w, y0), (0, y1, w, h)]  # (xa, ya, xb, yb)
    out = []
    for xa, ya, xb, yb in strips:
        xa, ya, xb, yb = max(xa, 0), max(ya, 0), min(xb, w), min(yb, h)
        side = min(xb - xa, yb - ya)
        if side >= min_side:
            out.append((xa + (xb - xa - side) // 2, ya + (yb - ya - side) // 2, side))
    return out


@dataclass(frozen=True, eq=False)
class BackgroundBank:
    """Real background patches ``patches`` (N, S, S, 3) uint8 RGB."""

    patches: np.ndarray

    def __len__(self) -> int:
        return len(self.patches)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        patch = self.patches[rng.integers(len(self.patches))]
        return patch[:, ::-1].copy() if rng.uniform() < 0.5 else patch.copy()

    @classmethod
    def from_lspet(
        cls, lspet_dir: str | Path, split: str, size: int, max_images: int = 2000, seed: int = 0
    ) -> BackgroundBank:
        """Patches cut away from the labelled person in up to ``max_images`` LSPET images of ``split``
        ("train": the LSPET training images, "val": the validation 10 %, see ``pose2robot.vision.training.lspet``),
        resized to ``size``."""
        from pose2robot.vision.training.lspet import load_lspet, split_indices

        data = load_lspet(lspet_dir)
        train, val = split_indices(len(data))
        index = {"train": train, "val": val}.get(split)
        if index is None:
            raise InvalidInput(f"split must be 'train' or 'val', got {split!r}")
        rng = np.random.default_rng(seed)
        chosen = rng.permutation(index)[:max_images]
        patches = []
        for i in chosen:
            bgr = cv2.imread(str(data.files[i]), cv2.IMREAD_COLOR)
            if bgr is None:
                continue
            for x0, y0, side in person_free_patches(bgr, data.keypoints_px[i]):
                crop = bgr[y0 : y0 + side, x0 : x0 + side]
                patches.append(
                    cv2.cvtColor(
                        cv2.resize(
                            crop,
                            (size, size),
                            interpolation=cv2.INTER_AREA if side > size else cv2.INTER_LINEAR,
                        ),
                        cv2.COLOR_BGR2RGB,
                    )
                )
        if not patches:
            raise InvalidInput(f"no person-free background patch found in {len(chosen)} LSPET images")
        log.info("LSPET background bank: %d patches from %d images (%s)", len(patches), len(chosen), split)
        return cls(np.stack(patches))


def add_occluders(rng: np.random.Generator, image: np.ndarray, n: int, max_frac: float = 0.35) -> np.ndarray:
    """Draw ``n`` random textured boxes on ``image`` (in place); returns the (H, W) bool occluder mask."""
    h, w = image.shape[:2]
    mask = np.zeros((h, w), dtype=bool)
    for _ in range(n):
        bw, bh = (rng.uniform(0.08, max_frac, 2) * (w, h)).astype(int) + 1
        x0, y0 = rng.integers(-bw // 2, w - bw // 2), rng.integers(-bh // 2, h - bh // 2)
        xs, ys = slice(max(x0, 0), min(x0 + bw, w)), slice(max(y0, 0), min(y0 + bh, h))
        tex = pattern(rng, h, w) * rng.uniform(0.4, 1.0)
        image[ys, xs] = np.clip(tex[ys, xs], 0, 255).astype(np.uint8)
        mask[ys, xs] = True
    return mask


def degrade(rng: np.random.Generator, image: np.ndarray) -> np.ndarray:
    """Camera effects: colour/brightness/contrast jitter, Gaussian blur, sensor noise, JPEG compression."""
    img: np.ndarray = image.astype(np.float32)
    img = (img - 128) * rng.uniform(0.7, 1.3) + 128 + rng.uniform(-30, 30)
    img *= rng.uniform(0.85, 1.15, 3)
    if rng.uniform() < 0.5:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.3, 1.5))
    if rng.uniform() < 0.6:
        img += rng.normal(0, rng.uniform(1, 10), img.shape)
    out: np.ndarray = np.clip(img, 0, 255).astype(np.uint8)
    if rng.uniform() < 0.3:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(30, 95))])
        decoded = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if ok else None
        if decoded is not None:
            out = decoded
    return out
