"""A set of assets rendered over frames: the pixels, the coverage and the render time;
and its price as video."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.bitrate import steady_kbps
from revi.codec.video import LowLatencyEncoder, Recipe
from revi.render.layer import SCENE_BACKGROUND, Layer, RenderSession
from revi.scene.alone import NEUTRAL_GREY


@dataclass(frozen=True)
class Rendered:
    rgb: tuple[np.ndarray, ...]
    masks: tuple[np.ndarray, ...]
    ms: float  # median render time per frame

    @property
    def frames(self) -> int:
        return len(self.rgb)

    @classmethod
    def of(cls, layers: Sequence[Layer]) -> Rendered:
        """The layers of one set, frame by frame; its time the median frame's."""
        ms = 1000 * float(np.median([layer.seconds for layer in layers]))
        return cls(tuple(layer.rgb for layer in layers), tuple(layer.mask for layer in layers), ms)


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
    return Rendered.of(layers)


def render_alone(session: RenderSession, asset_id: str, frames: Iterable[int]) -> Rendered:
    """The paper's measure of an asset: alone on a neutral grey, its own shadows only."""
    return render_frames(session, frames, [asset_id], [asset_id], NEUTRAL_GREY)


def kbps_at_crf(rgb: Sequence[np.ndarray], fps: int, recipe: Recipe) -> float:
    """Steady-state kbps of `rgb` through `recipe` at its own CRF (one keyframe per GOP,
    so a short run starting on a keyframe does not overstate the rate)."""
    h, w = rgb[0].shape[:2]
    units = LowLatencyEncoder(w, h, fps, recipe).encode_all(list(rgb))
    return steady_kbps([u.size for u in units], fps, recipe.gop)


@dataclass(frozen=True)
class AssetLayers:
    """One frame's assets, each drawn alone with every shadow caster present: its colour
    and its depth (1 where it is absent). Any set's layer is their depth composite, exact
    for this renderer (binary coverage, no transparency, lighting local to each surface),
    so a profiler renders each asset once per frame instead of every set."""

    ids: tuple[str, ...]
    rgb: np.ndarray  # (N, H, W, 3) uint8
    depth: np.ndarray  # (N, H, W) float32
    sky: tuple  # the scene's background colour, RGB in 0..1

    def layer(
        self, visible, background: tuple | str | None = SCENE_BACKGROUND, holdouts=()
    ) -> Layer:
        """`visible` as the renderer draws it: over the sky ("scene"), a colour, or
        transparent black (None); `holdouts` hide what lies behind them and leave their
        own pixels transparent (`Layer.holdout`). Its `seconds` are 0: nothing was
        timed."""
        drawn = [self.ids.index(a) for a in visible]
        held = [self.ids.index(a) for a in holdouts if a not in set(visible)]
        h, w = self.depth.shape[1:]
        rgb = np.zeros((h, w, 3), np.uint8)
        mask = np.zeros((h, w), bool)
        holdout = np.zeros((h, w), bool)
        both = drawn + held
        if both:
            nearest = np.argmin(self.depth[both], axis=0)
            present = np.take_along_axis(self.depth[both], nearest[None], 0)[0] < 1.0
            mask = present & (nearest < len(drawn))
            holdout = present & (nearest >= len(drawn))
        if drawn:
            chosen = np.asarray(drawn)[np.minimum(nearest, len(drawn) - 1)]
            picked = np.take_along_axis(self.rgb, chosen[None, ..., None], 0)[0]
            rgb[mask] = picked[mask]
        alpha = mask
        if background is not None:
            colour = self.sky if background == SCENE_BACKGROUND else tuple(background)
            rgb[~mask] = np.round(np.asarray(colour[:3], float) * 255).astype(np.uint8)
            alpha = np.ones_like(mask)
        rgba = np.concatenate([rgb, (alpha.astype(np.uint8) * 255)[..., None]], axis=2)
        return Layer(rgba, mask, 0.0, holdout)


def render_assets(
    session: RenderSession,
    frame: int,
    weights: dict[str, np.ndarray] | None = None,
    view: tuple[np.ndarray, dict[str, np.ndarray]] | None = None,
) -> AssetLayers:
    """Every asset of the scene drawn alone at `frame`, every shadow caster present,
    posed by `weights` where given and seen from `view` (camera, lights) where given:
    the decoded poses and state, the client's view; default the scene's own."""
    ids = tuple(a.id for a in session.scene.spec.assets)
    camera, lights = view if view is not None else (None, None)
    rgb, depth = [], []
    for a in ids:
        x = session.render(
            frame,
            visible=[a],
            background=None,
            weights=weights,
            camera=camera,
            lights=lights,
            depth=True,
        )
        rgb.append(x.rgb)
        depth.append(x.depth)
    sky = tuple(session.scene.spec.environment.sky_color)
    return AssetLayers(ids, np.stack(rgb), np.stack(depth), sky)
