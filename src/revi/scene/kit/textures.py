"""Procedural PBR textures, deterministic for a seed.

Each surface gets a texture set: base colour (sRGB PNG), a tangent-space normal map made
from a height field, and a glTF metallic-roughness map (G = roughness, B = metallic).
Fine detail and noise are deliberate: they give video encoding something real to spend
bits on, so assets differ in bitrate as real ones do.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
from PIL import Image as PILImage

from revi.scene.model import Image


def png(name: str, pixels: np.ndarray) -> Image:
    """An RGB(A) uint8 array as an embedded PNG image (deterministic bytes)."""
    buf = io.BytesIO()
    PILImage.fromarray(np.ascontiguousarray(np.clip(pixels, 0, 255), dtype=np.uint8)).save(
        buf, "PNG", optimize=False, compress_level=6
    )
    return Image(name, buf.getvalue(), "image/png")


def value_noise(rng: np.random.Generator, size: int, cells: int, octaves: int = 3) -> np.ndarray:
    """Smooth fractal noise in [0, 1], (size, size), tileable-ish, from random grids."""
    out = np.zeros((size, size))
    amp, total = 1.0, 0.0
    for o in range(octaves):
        n = max(2, cells * 2**o)
        grid = rng.random((n, n))
        img = PILImage.fromarray((grid * 255).astype(np.uint8)).resize(
            (size, size), PILImage.Resampling.BICUBIC
        )
        out += amp * np.asarray(img, dtype=float) / 255
        total += amp
        amp *= 0.5
    return out / total


def normal_map(height: np.ndarray, strength: float = 2.0) -> np.ndarray:
    """Tangent-space normals (RGB uint8) from a height field in [0, 1]."""
    gy, gx = np.gradient(height * strength)
    n = np.stack([-gx, gy, np.ones_like(height)], axis=-1)  # +Y up in glTF tangent space
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return ((n * 0.5 + 0.5) * 255).round()


@dataclass
class TextureSet:
    """The three images of one PBR surface."""

    base: Image
    normal: Image
    metallic_roughness: Image
    roughness: float  # the mean, for reports
    size: int


def texture_set(
    name: str,
    base_rgb: np.ndarray,
    height: np.ndarray,
    roughness: np.ndarray,
    metallic: float = 0.0,
) -> TextureSet:
    size = base_rgb.shape[0]
    mr = np.zeros((size, size, 3))
    mr[..., 1] = np.clip(roughness, 0, 1) * 255
    mr[..., 2] = metallic * 255
    return TextureSet(
        png(f"{name}_base", base_rgb),
        png(f"{name}_normal", normal_map(height)),
        png(f"{name}_mr", mr),
        float(np.mean(roughness)),
        size,
    )


def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    y, x = np.mgrid[0:size, 0:size] / size
    return x, y


def fabric(rng: np.random.Generator, size: int, colour: tuple, pattern: str) -> TextureSet:
    """Clothing: plain, stripes, checks or dots over a fine weave."""
    x, y = _grid(size)
    k = int(rng.integers(3, 9))
    if pattern == "stripes":
        motif = (np.sin(2 * np.pi * k * y) > 0.3).astype(float)
    elif pattern == "checks":
        motif = ((np.floor(x * k) + np.floor(y * k)) % 2).astype(float)
    elif pattern == "dots":
        motif = ((((x * k) % 1 - 0.5) ** 2 + ((y * k) % 1 - 0.5) ** 2) < 0.06).astype(float)
    else:
        motif = np.zeros_like(x)
    accent = np.array(colour, float) * rng.uniform(0.4, 0.75)
    rgb = np.where(motif[..., None] > 0.5, accent, np.array(colour, float))
    weave = 0.5 + 0.25 * np.sin(2 * np.pi * size / 4 * x) * np.sin(2 * np.pi * size / 4 * y)
    noise = value_noise(rng, size, 4)
    rgb = rgb * (0.85 + 0.15 * noise[..., None]) * (0.92 + 0.08 * weave[..., None])
    return texture_set("fabric", rgb, 0.6 * weave + 0.4 * noise, 0.7 + 0.2 * noise)


def skin(rng: np.random.Generator, size: int, tone: tuple) -> TextureSet:
    """Skin: a tone with blotches and pores."""
    blotch = value_noise(rng, size, 6)
    pores = rng.random((size, size))
    rgb = np.array(tone, float) * (0.88 + 0.18 * blotch[..., None])
    rgb[..., 0] += 10 * (blotch - 0.5)
    return texture_set("skin", rgb, 0.7 * blotch + 0.3 * pores, 0.45 + 0.2 * blotch)


def surface(rng: np.random.Generator, size: int, kind: str, colour: tuple) -> TextureSet:
    """Environment materials: wood, bricks, tiles, asphalt, plaster, sand, leaves, metal."""
    x, y = _grid(size)
    noise = value_noise(rng, size, 8, octaves=4)
    fine = rng.random((size, size))
    base = np.array(colour, float)
    height = noise
    rough = 0.6 + 0.3 * noise
    metallic = 0.0
    if kind == "wood":
        planks = np.floor(y * 6)
        grain = np.sin(2 * np.pi * (x * 3 + 5 * noise + planks * 0.37) * 4) * 0.5 + 0.5
        seam = ((y * 6) % 1 < 0.03).astype(float)
        shade = 0.75 + 0.2 * grain - 0.5 * seam + 0.08 * np.sin(planks * 12.9)
        rgb, height = base * shade[..., None], grain * 0.5 - seam
    elif kind in ("bricks", "tiles"):
        rows = 8 if kind == "bricks" else 6
        shift = (np.floor(y * rows) % 2) * 0.5 if kind == "bricks" else 0.0
        cols = rows // 2 if kind == "bricks" else rows
        u, v = (x * cols + shift) % 1, (y * rows) % 1
        mortar = ((u < 0.05) | (v < 0.08)).astype(float)
        tint = 0.8 + 0.35 * value_noise(rng, size, rows)[..., None]
        rgb = np.where(mortar[..., None] > 0, np.array((190, 185, 175.0)), base * tint)
        height, rough = 1 - mortar, 0.8 - 0.3 * mortar * (kind == "tiles")
    elif kind == "metal":
        rgb = base * (0.85 + 0.15 * noise[..., None])
        rough, metallic = 0.3 + 0.2 * noise, 1.0
    else:  # asphalt, plaster, sand, leaves: noise at different scales
        grit = {"asphalt": 0.35, "plaster": 0.1, "sand": 0.25, "leaves": 0.5}.get(kind, 0.2)
        rgb = base * (1 - grit + grit * (0.6 * noise + 0.4 * fine))[..., None]
        height = 0.6 * noise + 0.4 * fine
    return texture_set(kind, rgb, height, rough, metallic)


def facade(rng: np.random.Generator, size: int, colour: tuple, floors: int) -> TextureSet:
    """A building front: wall with a grid of lit and dark windows."""
    x, y = _grid(size)
    cols = int(rng.integers(3, 6))
    u, v = (x * cols) % 1, (y * floors) % 1
    window = (u > 0.2) & (u < 0.8) & (v > 0.25) & (v < 0.8)
    lit = rng.random((floors, cols)) > 0.6
    lit_px = lit[
        np.minimum((y * floors).astype(int), floors - 1),
        np.minimum((x * cols).astype(int), cols - 1),
    ]
    glass = np.where(lit_px[..., None], np.array((230, 210, 150.0)), np.array((50, 60, 80.0)))
    wall = np.array(colour, float) * (0.85 + 0.15 * value_noise(rng, size, 16)[..., None])
    rgb = np.where(window[..., None], glass, wall)
    return texture_set("facade", rgb, 1.0 - window, np.where(window, 0.1, 0.85))


def crowd(rng: np.random.Generator, size: int) -> TextureSet:
    """Rows of spectators as coloured blobs: a very busy texture, expensive to encode."""
    x, y = _grid(size)
    rows, cols = 12, 24
    u, v = (x * cols) % 1, (y * rows) % 1
    colours = rng.integers(30, 230, size=(rows, cols, 3)).astype(float)
    idx_r = np.minimum((y * rows).astype(int), rows - 1)
    idx_c = np.minimum((x * cols).astype(int), cols - 1)
    body = ((u - 0.5) ** 2 * 4 + (v - 0.6) ** 2 * 2.5) < 0.35
    head = ((u - 0.5) ** 2 + (v - 0.2) ** 2) < 0.03
    rgb = np.where(body[..., None], colours[idx_r, idx_c], np.array((40, 40, 45.0)))
    rgb = np.where(head[..., None], np.array((210, 170, 140.0)), rgb)
    return texture_set("crowd", rgb, body.astype(float), np.full(x.shape, 0.8))
