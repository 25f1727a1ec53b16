"""Procedural PNG textures, deterministic for a seed."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image as PILImage

from revi.scene.model import Image


def png_bytes(rgb: np.ndarray) -> bytes:
    buf = io.BytesIO()
    PILImage.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8)).save(buf, "PNG", optimize=False)
    return buf.getvalue()


def checker(
    rng: np.random.Generator, size: int, tiles: int, a: tuple, b: tuple, noise: float = 12.0
) -> Image:
    """A two-colour checkerboard with per-pixel noise (so video encoding has detail)."""
    y, x = np.mgrid[0:size, 0:size]
    cell = ((x * tiles // size) + (y * tiles // size)) % 2
    rgb = np.where(cell[..., None] == 0, np.array(a), np.array(b)).astype(float)
    rgb += rng.normal(0.0, noise, rgb.shape)
    return Image("checker", png_bytes(np.clip(rgb, 0, 255)), "image/png")


def cloth(rng: np.random.Generator, size: int, colour: tuple, stripes: int) -> Image:
    """A striped fabric-like texture in `colour`."""
    y, x = np.mgrid[0:size, 0:size]
    stripe = 0.85 + 0.15 * np.sin(2 * np.pi * stripes * y / size)
    weave = 0.95 + 0.05 * np.sin(2 * np.pi * size / 4 * x / size)
    rgb = np.array(colour, float) * (stripe * weave)[..., None]
    rgb += rng.normal(0.0, 6.0, rgb.shape)
    return Image("cloth", png_bytes(np.clip(rgb, 0, 255)), "image/png")
