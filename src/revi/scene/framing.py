"""Framing an imported cast: where it stands in its background, and a camera path that
keeps it in view without leaving the set.

The set is the background's geometry. A camera may stand only where the straight line
from the cast's centre to it crosses no background triangle (no wall, no crate between
them) and inside the background's bounding box (an open side, as the stage's front, is
bounded by the floor's edge), with `WALL_MARGIN` to spare. Rays are cast against the
background's triangles (Möller-Trumbore, vectorised), so any shape of set works: the
kit's walled stage and room, the round arena, a user's glTF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.scene.asset import Asset

WALL_MARGIN = 0.5  # metres a camera keeps from walls and from the set's edge
ELEVATION = 0.18  # the camera looks down on the cast: height = ELEVATION x radius
PATH_SAMPLES = 48  # camera angles checked along an orbit
RAY_CHUNK = 4096  # triangles per vectorised block


def world_triangles(asset: Asset) -> np.ndarray:
    """The asset's triangles (T, 3, 3) in its rest pose, in its own (= world) space."""
    tris = [pos[prim.indices.reshape(-1, 3)] for prim, pos, _ in asset.deform(asset.rest_weights)]
    return np.concatenate(tris) if tris else np.zeros((0, 3, 3))


def first_hits(triangles: np.ndarray, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Distance along each unit direction (R, 3) from `origin` to the first triangle it
    meets (inf: none)."""
    best = np.full(len(directions), np.inf)
    for start in range(0, len(triangles), RAY_CHUNK):
        t = triangles[start : start + RAY_CHUNK]
        e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
        p = np.cross(directions[:, None], e2[None])  # (R, T, 3)
        det = np.einsum("rtk,tk->rt", p, e1)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = origin - t[:, 0]  # (T, 3)
        u = np.einsum("rtk,tk->rt", p, s) * inv
        q = np.cross(s, e1)  # (T, 3)
        v = np.einsum("rk,tk->rt", directions, q) * inv
        dist = np.einsum("tk,tk->t", e2, q)[None] * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (dist > 1e-6)
        best = np.minimum(best, np.where(hit, dist, np.inf).min(axis=1, initial=np.inf))
    return best


@dataclass(frozen=True)
class Stage:
    """The background's room for a camera: its triangles and bounding box."""

    triangles: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def of(cls, background: Asset | None) -> Stage | None:
        if background is None:
            return None
        box = background.rest_bounds()
        return cls(world_triangles(background), box[0], box[1])

    @property
    def centre(self) -> np.ndarray:
        return (self.lo + self.hi) / 2

    def floor(self, x: float, z: float) -> float:
        """The height of the first surface below the box's top at (x, z) (its bottom: none)."""
        top = np.array([x, self.hi[1] + 1.0, z])
        down = first_hits(self.triangles, top, np.array([[0.0, -1.0, 0.0]]))[0]
        return float(top[1] - down) if np.isfinite(down) else float(self.lo[1])

    def reach(self, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """How far a camera may stand from `origin` along each unit direction: the first
        wall or the box's side, less the margin."""
        wall = first_hits(self.triangles, origin, directions)
        with np.errstate(divide="ignore", invalid="ignore"):
            to_side = np.where(
                directions > 0,
                (self.hi - origin) / directions,
                np.where(directions < 0, (self.lo - origin) / directions, np.inf),
            ).min(axis=1)
        return np.maximum(np.minimum(wall, to_side) - WALL_MARGIN, 0.0)


def path_angles(kind: str, start: float, sweep: float) -> np.ndarray:
    """The camera's angles (radians) over its clip: one for a still camera."""
    if kind == "still":
        return np.radians([start])
    return np.radians(start + sweep * np.linspace(0, 1, PATH_SAMPLES))


def eye_directions(angles: np.ndarray) -> np.ndarray:
    """Unit directions from the target to the camera at each angle."""
    d = np.stack([np.sin(angles), np.full_like(angles, ELEVATION), np.cos(angles)], axis=1)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def fit_radius(corners: np.ndarray, target: np.ndarray, angles, fov: float, aspect: float):
    """The horizontal radius at which every corner of the cast's boxes (C, 3) is in view
    from each angle, with a tenth of the view to spare: its largest over the path."""
    half_h = np.tan(np.radians(fov) / 2)
    half_w = half_h * aspect
    rel = corners - target
    need = 0.0
    for a in angles:
        toward = np.array([np.sin(a), 0.0, np.cos(a)])  # target -> camera, horizontal
        right = np.array([np.cos(a), 0.0, -np.sin(a)])
        front = rel @ toward  # how far a corner stands out towards the camera
        across = np.abs(rel @ right)
        up = np.abs(rel[:, 1])
        # A corner at depth r - front must fit: across <= half_w (r - front) / 1.1.
        r = np.max(np.maximum(1.1 * across / half_w, 1.1 * up / half_h) + front)
        need = max(need, float(r))
    return need
