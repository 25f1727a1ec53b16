"""The mask stream (client-background): the server's foreground coverage as luma-only
HEVC, with the same low-latency recipe as the colour. Its bits count in the server's
bitrate."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from revi.codec.video import HevcDecoder, HevcEncoder, Recipe, kbps_per_interval

MASK_CRF = 26  # chosen: kit masks decode with no flipped pixel at 160x90 (tests: < 1%)
THRESHOLD = 128


def mask_recipe(recipe: Recipe | None = None, crf: int = MASK_CRF) -> Recipe:
    """The colour stream's recipe, luma-only, at the mask's CRF."""
    return replace((recipe or Recipe()).with_crf(crf), pix_fmt="gray")


def to_luma(mask: np.ndarray) -> np.ndarray:
    return np.where(np.asarray(mask, bool), 255, 0).astype(np.uint8)


@dataclass(frozen=True)
class MaskStreamReport:
    kbps: float
    pixel_error: float  # fraction of pixels whose thresholded value flipped
    decoded: tuple[np.ndarray, ...]  # the 8-bit luma, for soft compositing


def mask_stream(
    masks: Sequence[np.ndarray], fps: int = 60, crf: int = MASK_CRF
) -> MaskStreamReport:
    """Encode boolean masks, decode them, and measure bits and pixel error."""
    h, w = masks[0].shape
    units = HevcEncoder(w, h, fps, mask_recipe(crf=crf)).encode_all([to_luma(m) for m in masks])
    decoded = HevcDecoder(gray=True).decode_all(units)
    errors = [
        np.mean((d >= THRESHOLD) != np.asarray(m, bool))
        for d, m in zip(decoded, masks, strict=True)
    ]
    kbps = float(np.mean(kbps_per_interval(units, fps, len(masks))))
    return MaskStreamReport(kbps, float(np.mean(errors)), tuple(decoded))
