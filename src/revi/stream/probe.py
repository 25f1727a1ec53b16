"""The server's estimates of b_vid and c without a trained estimator: measurements of the
previous interval (the paper's "REVI w/o RF").

A probe renders a few consecutive frames of an interval through the measurement core:
each asset alone (its own shadows only, on the neutral grey, as the paper measures
assets) and the whole scene, and prices each at the session's CRF in steady state (one
keyframe per GOP). That is `kbps_at_crf`; the profiler's `kbps_alone` is another
quantity, each asset's own visually-lossless kbps over the whole interval.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.video import Recipe
from revi.measure.layers import kbps_at_crf, render_alone, render_frames
from revi.render.layer import RenderSession

PROBE_FRAMES = 8


@dataclass(frozen=True)
class Probe:
    c_ms: dict[str, float]  # per asset alone, median ms per frame
    kbps_at_crf: dict[str, float]  # per asset alone, at the session's CRF
    full_ms: float  # the whole scene, median ms per frame
    full_kbps: float  # the whole scene at the session's CRF
    full_frames: tuple[np.ndarray, ...]  # the whole scene's renders (for the CRF search)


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
    c_ms, kbps = {}, {}
    for a in assets if alone else ():
        measured = render_alone(session, a, frames)
        c_ms[a], kbps[a] = measured.ms, kbps_at_crf(measured.rgb, fps, recipe)
    full = render_frames(session, frames, list(assets), list(assets))
    return Probe(c_ms, kbps, full.ms, kbps_at_crf(full.rgb, fps, recipe), full.rgb)
