"""A set of assets rendered over frames: the pixels, the coverage and the render time;
and its price as video."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.bitrate import steady_kbps
from revi.codec.video import HevcEncoder, Recipe
from revi.render.layer import SCENE_BACKGROUND, RenderSession
from revi.scene.alone import NEUTRAL_GREY


@dataclass(frozen=True)
class Rendered:
    rgb: tuple[np.ndarray, ...]
    masks: tuple[np.ndarray, ...]
    ms: float  # median render time per frame

    @property
    def frames(self) -> int:
        return len(self.rgb)


def render_frames(
    session: RenderSession,
    frames: Iterable[int],
    visible: Sequence[str] | None = None,
    shadow_casters: Sequence[str] | None = None,
    background: tuple | str | None = SCENE_BACKGROUND,
) -> Rendered:
    """`visible` (default: all) at each frame, timed by the renderer."""
    layers = [
        session.render(f, visible=visible, shadow_casters=shadow_casters, background=background)
        for f in frames
    ]
    ms = 1000 * float(np.median([layer.seconds for layer in layers]))
    return Rendered(tuple(layer.rgb for layer in layers), tuple(layer.mask for layer in layers), ms)


def render_alone(session: RenderSession, asset_id: str, frames: Iterable[int]) -> Rendered:
    """The paper's measure of an asset: alone on a neutral grey, its own shadows only."""
    return render_frames(session, frames, [asset_id], [asset_id], NEUTRAL_GREY)


def kbps_at_crf(rgb: Sequence[np.ndarray], fps: int, recipe: Recipe) -> float:
    """Steady-state kbps of `rgb` through `recipe` at its own CRF (one keyframe per GOP,
    so a short run starting on a keyframe does not overstate the rate)."""
    h, w = rgb[0].shape[:2]
    units = HevcEncoder(w, h, fps, recipe).encode_all(list(rgb))
    return steady_kbps([u.size for u in units], fps, recipe.gop)
