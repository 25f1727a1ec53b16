"""Mesh pieces for procedural assets: tubes along bones, spheres, boxes, grids.

Each returns a `Piece`: positions, normals, uvs and a triangle list (counter-clockwise
seen from outside), plus for tubes the fraction along the bone of every vertex (used to
blend skin weights near the joints).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Piece:
    positions: np.ndarray  # (V, 3)
    normals: np.ndarray  # (V, 3)
    uvs: np.ndarray  # (V, 2)
    indices: np.ndarray  # (T*3,)
    along: np.ndarray  # (V,) 0 at the start of the bone, 1 at its end


def _grid_indices(rows: int, cols: int, wrap: bool) -> np.ndarray:
    """Two triangles per cell of a rows x cols vertex grid (cols wrap around if `wrap`)."""
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols if wrap else cols - 1), indexing="ij")
    a = r * cols + c
    b = r * cols + (c + 1) % cols
    d = (r + 1) * cols + c
    e = (r + 1) * cols + (c + 1) % cols
    return np.stack([a, d, b, b, d, e], axis=-1).reshape(-1).astype(np.uint32)


def _frame(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to `direction` and to each other."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(direction, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(direction, u)


def tube(
    start: np.ndarray,
    end: np.ndarray,
    radius: tuple[float, float],
    rings: int,
    sides: int,
    aspect: tuple[float, float] = (1.0, 1.0),
) -> Piece:
    """A closed-ish tube from `start` to `end`, radius tapering, with rounded ends.

    `aspect` stretches the cross-section along its two axes (an elliptic torso)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    axis = end - start
    length = float(np.linalg.norm(axis))
    d = axis / length
    u, v = _frame(d)
    s = np.linspace(0.0, 1.0, rings)
    # Round the ends by shrinking the first and last rings towards the axis.
    bulge = np.sqrt(np.clip(1 - (2 * s - 1) ** 8, 0.3, 1.0))
    r = (radius[0] + (radius[1] - radius[0]) * s) * bulge
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = aspect[0] * np.cos(ang)[:, None] * u + aspect[1] * np.sin(ang)[:, None] * v
    ring_normal = aspect[1] * np.cos(ang)[:, None] * u + aspect[0] * np.sin(ang)[:, None] * v
    ring_normal /= np.linalg.norm(ring_normal, axis=1, keepdims=True)
    # Extend a little past both joints so neighbouring tubes overlap at the joint.
    centre = start + axis * (s * 1.16 - 0.08)[:, None]
    pos = centre[:, None, :] + r[:, None, None] * ring[None]
    nrm = np.broadcast_to(ring_normal[None], pos.shape)
    uv = np.stack(np.meshgrid(s, ang / (2 * np.pi), indexing="ij"), axis=-1)
    return Piece(
        pos.reshape(-1, 3),
        nrm.reshape(-1, 3).copy(),
        uv.reshape(-1, 2)[:, ::-1].copy(),
        _grid_indices(rings, sides, wrap=True),
        np.repeat(s, sides),
    )


def sphere(centre: np.ndarray, radii: np.ndarray, rings: int, sides: int) -> Piece:
    """An ellipsoid (a UV sphere scaled by `radii`)."""
    theta = np.linspace(0, np.pi, rings)
    phi = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    unit = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1)
    pos = np.asarray(centre) + unit * np.asarray(radii)
    nrm = unit / np.asarray(radii)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    uv = np.stack([p / (2 * np.pi), t / np.pi], axis=-1)
    idx = _grid_indices(rings, sides, wrap=True)
    # Flip winding: rows run from the top pole down, so the grid faces inwards otherwise.
    idx = idx.reshape(-1, 3)[:, ::-1].reshape(-1)
    return Piece(
        pos.reshape(-1, 3), nrm.reshape(-1, 3), uv.reshape(-1, 2), idx, np.zeros(rings * sides)
    )


def box(lo: np.ndarray, hi: np.ndarray, uv_scale: float = 1.0) -> Piece:
    """An axis-aligned box with flat-shaded faces (4 vertices each)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pieces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            normal = np.zeros(3)
            normal[axis] = sign
            a, b = [k for k in range(3) if k != axis]
            if sign < 0:
                a, b = b, a
            corners = np.zeros((4, 3))
            corners[:, axis] = hi[axis] if sign > 0 else lo[axis]
            for i, (ua, ub) in enumerate(((0, 0), (1, 0), (1, 1), (0, 1))):
                corners[i, a] = hi[a] if ua else lo[a]
                corners[i, b] = hi[b] if ub else lo[b]
            size = np.array([hi[a] - lo[a], hi[b] - lo[b]]) * uv_scale
            uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * size
            pieces.append((corners, np.tile(normal, (4, 1)), uv))
    pos = np.concatenate([p[0] for p in pieces])
    nrm = np.concatenate([p[1] for p in pieces])
    uv = np.concatenate([p[2] for p in pieces])
    quad = np.array([0, 1, 2, 0, 2, 3])
    idx = np.concatenate([quad + 4 * k for k in range(6)]).astype(np.uint32)
    return Piece(pos, nrm, uv, idx, np.zeros(len(pos)))


def merge(pieces: list[Piece]) -> Piece:
    offsets = np.cumsum([0] + [len(p.positions) for p in pieces[:-1]])
    return Piece(
        np.concatenate([p.positions for p in pieces]).astype(np.float32),
        np.concatenate([p.normals for p in pieces]).astype(np.float32),
        np.concatenate([p.uvs for p in pieces]).astype(np.float32),
        np.concatenate([p.indices + o for p, o in zip(pieces, offsets, strict=True)]).astype(
            np.uint32
        ),
        np.concatenate([p.along for p in pieces]),
    )


def cylinder(
    base: np.ndarray,
    radius: float,
    height: float,
    sides: int,
    inward: bool = False,
    uv_scale: float = 1.0,
) -> Piece:
    """An open vertical cylinder (walls only); `inward` faces its inside (an arena wall)."""
    ang = np.linspace(0, 2 * np.pi, sides + 1)  # the seam repeats for clean uvs
    ring = np.stack([np.cos(ang), np.zeros_like(ang), np.sin(ang)], axis=-1)
    bottom = np.asarray(base, float) + radius * ring
    top = bottom + np.array([0.0, height, 0.0])
    pos = np.concatenate([bottom, top])
    nrm = np.concatenate([ring, ring]) * (-1.0 if inward else 1.0)
    u = ang / (2 * np.pi) * 2 * np.pi * radius * uv_scale
    uv = np.concatenate(
        [np.stack([u, np.zeros_like(u)], 1), np.stack([u, np.full_like(u, height * uv_scale)], 1)]
    )
    n = sides + 1
    k = np.arange(sides)
    quads = np.stack([k, k + n, k + 1, k + 1, k + n, k + n + 1], axis=1)
    if not inward:
        quads = quads[:, [0, 2, 1, 3, 5, 4]]
    return Piece(pos, nrm, uv, quads.reshape(-1).astype(np.uint32), np.zeros(len(pos)))


def disc(centre: np.ndarray, radius: float, sides: int, uv_scale: float = 1.0) -> Piece:
    """A horizontal disc facing up."""
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    rim = np.asarray(centre, float) + radius * np.stack(
        [np.cos(ang), np.zeros_like(ang), np.sin(ang)], axis=-1
    )
    pos = np.concatenate([np.asarray(centre, float)[None], rim])
    nrm = np.tile([0.0, 1.0, 0.0], (len(pos), 1))
    uv = (pos[:, [0, 2]] - np.asarray(centre, float)[[0, 2]]) * uv_scale
    k = np.arange(sides)
    tris = np.stack([np.zeros(sides, int), (k + 1) % sides + 1, k + 1], axis=1)
    return Piece(pos, nrm, uv, tris.reshape(-1).astype(np.uint32), np.zeros(len(pos)))
