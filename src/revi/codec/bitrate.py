"""Bitrate from bytes: the one formula every stage uses for its kbps."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def kbps(nbytes: float, frames: int, fps: float) -> float:
    """kbit/s of `nbytes` that carry `frames` frames at `fps` (0 for no frames)."""
    return nbytes * 8 / 1000 / (frames / fps) if frames else 0.0


def steady_kbps(sizes: Sequence[int], fps: float, gop: int) -> float:
    """kbit/s of a stream of one keyframe per `gop` frames, from a short run that starts
    on a keyframe: (I + (gop - 1) * mean P) / gop bytes per frame, so a probe of a few
    frames does not overstate the rate by its keyframe."""
    p_mean = float(np.mean(sizes[1:])) if len(sizes) > 1 else float(sizes[0])
    return kbps((sizes[0] + (gop - 1) * p_mean) / gop, 1, fps)
