"""The server's estimates of b_vid and c without a trained estimator: measurements of the
previous interval (the paper's "REVI w/o RF").

A probe renders a few consecutive frames of an interval: each asset alone (its own
shadows only, on a neutral background, as the paper measures assets) and the whole scene,
and encodes each sequence with the session's recipe. Kbps are steady-state figures of one
keyframe per GOP, (I + (gop - 1) * mean P) / gop bytes per frame, so a short probe that
starts on a keyframe does not overstate the rate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.video import AccessUnit, HevcEncoder, Recipe
from revi.render.layer import RenderSession

NEUTRAL = (0.5, 0.5, 0.5)
PROBE_FRAMES = 8


@dataclass(frozen=True)
class Probe:
    c_ms: dict[str, float]  # per asset alone, median ms per frame
    b_vid: dict[str, float]  # per asset alone, kbps
    full_ms: float  # the whole scene, median ms per frame
    full_kbps: float
    full_frames: tuple[np.ndarray, ...]  # the whole scene's renders (for the CRF search)


def steady_kbps(units: Sequence[AccessUnit], fps: int, gop: int) -> float:
    sizes = [u.size for u in units]
    p_mean = float(np.mean(sizes[1:])) if len(sizes) > 1 else float(sizes[0])
    per_frame = (sizes[0] + (gop - 1) * p_mean) / gop
    return per_frame * 8 * fps / 1000


def probe_frames(start: int, end: int, count: int = PROBE_FRAMES) -> list[int]:
    return list(range(start, min(end, start + count)))


def probe(
    session: RenderSession,
    assets: Sequence[str],
    frames: Sequence[int],
    recipe: Recipe,
    fps: int,
    alone: bool = True,
) -> Probe:
    """alone=False measures the whole scene only (a trained estimator gives the rest)."""
    w, h = session.size

    def measure(visible: list[str], background) -> tuple[float, float, list[np.ndarray]]:
        layers = [
            session.render(f, visible=visible, shadow_casters=visible, background=background)
            for f in frames
        ]
        rgb = [layer.rgb for layer in layers]
        units = HevcEncoder(w, h, fps, recipe).encode_all(rgb)
        ms = 1000 * float(np.median([layer.seconds for layer in layers]))
        return ms, steady_kbps(units, fps, recipe.gop), rgb

    c_ms, b_vid = {}, {}
    for a in assets if alone else ():
        c_ms[a], b_vid[a], _ = measure([a], NEUTRAL)
    full_ms, full_kbps, full = measure(list(assets), "scene")
    return Probe(c_ms, b_vid, full_ms, full_kbps, tuple(full))
