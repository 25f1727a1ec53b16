"""What a renderer returns, and the base every backend derives from."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from revi.scene.scene import Scene
from revi.scene.state import camera_and_lights

# `background=` takes this to mean "the scene's own sky colour" (the default).
SCENE_BACKGROUND = "scene"


@dataclass
class Layer:
    """One rendered layer of a frame."""

    rgba: np.ndarray  # (H, W, 4) uint8, straight (not premultiplied) alpha
    mask: np.ndarray  # (H, W) bool: pixels where a drawn asset is the nearest surface
    seconds: float  # posing + draw + read-back of this frame, warm-up excluded
    holdout: np.ndarray  # (H, W) bool: pixels where a holdout is the nearest surface
    depth: np.ndarray | None = None  # (H, W) float32 in [0, 1] (1: nothing), when asked

    @property
    def rgb(self) -> np.ndarray:
        return self.rgba[..., :3]


@dataclass(frozen=True)
class FrameView:
    """The camera and lights of one frame."""

    camera: np.ndarray  # (4, 4) camera-to-world
    lights: dict[str, np.ndarray]  # per light id (4,): position x, y, z and intensity


@dataclass(frozen=True)
class DrawRequest:
    """One render call, checked: what the backend draws."""

    frame: int
    visible: frozenset[str]
    casters: frozenset[str]
    holdouts: frozenset[str]
    background: tuple | str | None
    weights: dict[str, np.ndarray]
    view: FrameView
    depth: bool = False  # read the depth buffer back too


class RenderSession(ABC):
    """A renderer bound to one scene at one size (pygfx, Blender, ...). `render` checks a
    call and fills in the defaults; a backend implements `_draw`."""

    def __init__(self, scene: Scene, size: tuple[int, int] | None = None):
        self.scene = scene
        self.size = size or scene.size
        self._view = camera_and_lights(scene, np.arange(scene.frames))

    def render(
        self,
        frame: int,
        visible: Iterable[str] | None = None,
        shadow_casters: Iterable[str] | None = None,
        background: tuple | str | None = SCENE_BACKGROUND,
        weights: dict[str, np.ndarray] | None = None,
        camera: np.ndarray | None = None,
        lights: dict[str, np.ndarray] | None = None,
        holdouts: Iterable[str] | None = None,
        depth: bool = False,
    ) -> Layer:
        """Draw `visible` assets (default: all) at `frame`.

        shadow_casters: assets whose shadows are cast, visible or not (default: all, since
        geometry lives on both sides). background: an RGB(A) colour in 0..1, the scene's
        sky ("scene"), or None for a transparent layer. weights: vectors to pose assets
        with instead of the scene's own (e.g. decoded, lossy ones), in either layout:
        control weights (n = layout.dims) or per-vertex positions (n = 3 x vertices).
        camera (4x4 camera-to-world) and lights ({id: (x, y, z, intensity)}): the frame's
        view as received (a client's decoded state), default the scene's own.
        holdouts: assets drawn into depth only: they hide what is behind them, and the
        pixels where one is the nearest surface are `Layer.holdout` (transparent in the
        layer) - the client's coverage and depth order against the other side's assets.
        depth: also read back the depth buffer (`Layer.depth`; measurement only, outside
        the timed draw).
        """
        ids = {a.id for a in self.scene.spec.assets}
        drawn = ids if visible is None else set(visible)
        casters = ids if shadow_casters is None else set(shadow_casters)
        held = set(holdouts or ()) - drawn
        unknown = (drawn | casters | held | set(weights or {})) - ids
        if unknown:
            raise ValueError(f"no such assets in the scene: {sorted(unknown)}")
        if not 0 <= frame < self.scene.frames:
            raise ValueError(f"frame {frame} outside the clip (0..{self.scene.frames - 1})")
        own = {k: v[frame] for k, v in self._view.lights.items()}
        if lights is not None and set(lights) != set(own):
            raise ValueError(f"lights must be given for {sorted(own)}, got {sorted(lights)}")
        view = FrameView(
            self._view.camera[frame] if camera is None else np.asarray(camera),
            own if lights is None else {k: np.asarray(v) for k, v in lights.items()},
        )
        request = DrawRequest(
            frame,
            frozenset(drawn),
            frozenset(casters),
            frozenset(held),
            background,
            weights or {},
            view,
            depth,
        )
        return self._draw(request)

    @abstractmethod
    def _draw(self, request: DrawRequest) -> Layer: ...

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> RenderSession:
        return self

    def __exit__(self, *exc) -> None:
        """`with render.open(scene) as session:` closes the session however the block
        ends (an exception included), where a manual `close()` leaked it."""
        self.close()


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
