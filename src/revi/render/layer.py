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
        sky ("scene"), or None for a transparent layer. weights: control vectors to pose
        assets with instead of the scene's own (e.g. decoded, lossy ones).
        """
        ...

    def close(self) -> None: ...
