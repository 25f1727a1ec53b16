"""What a renderer returns, and the protocol every backend follows."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

# `background=` takes this to mean "the scene's own sky colour" (the default).
SCENE_BACKGROUND = "scene"


@dataclass
class Layer:
    """One rendered layer of a frame."""

    rgba: np.ndarray  # (H, W, 4) uint8, straight (not premultiplied) alpha
    mask: np.ndarray  # (H, W) bool: pixels the drawn assets cover
    seconds: float  # posing + draw + read-back of this frame, warm-up excluded

    @property
    def rgb(self) -> np.ndarray:
        return self.rgba[..., :3]


class RenderSession(Protocol):
    """A renderer bound to one scene at one size (pygfx, Blender, ...)."""

    size: tuple[int, int]

    def render(
        self,
        frame: int,
        visible: Iterable[str] | None = None,
        shadow_casters: Iterable[str] | None = None,
        background: tuple | str | None = SCENE_BACKGROUND,
        weights: dict[str, np.ndarray] | None = None,
    ) -> Layer:
        """Draw `visible` assets (default: all) at `frame`.

        shadow_casters: assets whose shadows are cast, visible or not (default: all, since
        geometry lives on both sides). background: an RGB(A) colour in 0..1, the scene's
        sky ("scene"), or None for a transparent layer. weights: vectors to pose assets
        with instead of the scene's own (e.g. decoded, lossy ones), in either layout:
        control weights (n = layout.dims) or per-vertex positions (n = 3 x vertices).
        """
        ...

    def close(self) -> None: ...


def resolve_request(
    ids: Iterable[str],
    frames: int,
    frame: int,
    visible: Iterable[str] | None,
    shadow_casters: Iterable[str] | None,
    weights: dict | None,
) -> tuple[set[str], set[str]]:
    """The drawn and shadow-casting sets of a render call (default: all), checked."""
    ids = set(ids)
    drawn = ids if visible is None else set(visible)
    casters = ids if shadow_casters is None else set(shadow_casters)
    unknown = (drawn | casters | set(weights or {})) - ids
    if unknown:
        raise ValueError(f"no such assets in the scene: {sorted(unknown)}")
    if not 0 <= frame < frames:
        raise ValueError(f"frame {frame} outside the clip (0..{frames - 1})")
    return drawn, casters


def over_background(rgba: np.ndarray, background: tuple | str | None, sky: tuple) -> np.ndarray:
    """A transparent render laid over `background` ("scene": the sky; None: kept as is)."""
    if background is None:
        return rgba
    colour = sky if background == SCENE_BACKGROUND else tuple(background)
    alpha = rgba[..., 3:4] / 255.0
    fill = np.asarray(colour[:3], float) * 255
    out = rgba.copy()
    out[..., :3] = np.round(rgba[..., :3] * alpha + fill * (1 - alpha)).astype(np.uint8)
    out[..., 3] = 255
    return out
