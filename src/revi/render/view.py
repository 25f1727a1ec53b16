"""What a split looks like on screen, as data: who draws what, which shadows fall where,
what the server's video carries and which map goes with it, and how the composite's
alpha is made.

A `SplitView` is built from plain ids (`split_view`: the scene's assets, which are
backgrounds, which are dynamic, the two sets, the mask method and the welcome's
static-shadows flag), so the server's measurement core, its frame producer, the live
client and a browser client (from the welcome and accepted messages alone) build the
same one. Nothing else decides who draws what: the renderer is told by `client_draw` and
`server_frame`, the viewer's frame is `compose`.

The one rule for the background: it is drawn by the side whose set holds it (the
client's in client-background, the server's in client-foreground until the client takes
everything); the mode only orders the assets.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass

import numpy as np

from revi.render.compose import composite, mask_alpha, pad_empty, server_map, video_alpha
from revi.render.layer import SCENE_BACKGROUND, Layer, RenderSession


@dataclass(frozen=True)
class ServerFrame:
    """The server's part of a frame: its layer, the frame its video carries (the layer,
    padded where it is empty when the client draws the background: `pad_empty`) and,
    with the exact map, the map it sends (`revi.render.compose.server_map`; None: no
    exact map)."""

    layer: Layer
    sent: np.ndarray | None
    video: np.ndarray


@dataclass(frozen=True)
class SplitView:
    """Who draws what in a split, and what the client is sent to draw its part."""

    client: tuple[str, ...]
    server: tuple[str, ...]
    posed: tuple[str, ...]  # server assets whose poses are sent (their shadows)
    casters: tuple[str, ...]  # assets whose shadows the client casts (poses it knows)
    background_on_client: bool
    exact_mask: bool  # the server sends the exact map of what its video shows (ours)

    @property
    def server_holdouts(self) -> tuple[str, ...]:
        """The client's assets the server draws into its depth, to know what it shows."""
        return self.client if self.exact_mask else ()

    @property
    def masked(self) -> bool:
        """Whether a map goes out: ours whenever both sides draw, the paper's coded mask
        when the client draws the background."""
        both = bool(self.client) and bool(self.server)
        return both and (self.exact_mask or self.background_on_client)

    @property
    def client_background(self) -> str | None:
        return SCENE_BACKGROUND if self.background_on_client else None

    @property
    def server_background(self) -> str | None:
        return None if self.background_on_client else SCENE_BACKGROUND

    def client_draw(self) -> dict:
        """What the client's renderer is asked to draw (`RenderSession.render`'s
        arguments, less the frame, poses and view)."""
        return {
            "visible": self.client,
            "shadow_casters": self.casters,
            "background": self.client_background,
        }

    def server_frame(
        self,
        draw: Callable[..., Layer],
        cover: Callable[[Sequence[str]], np.ndarray],
    ) -> ServerFrame:
        """The server's layer and the map it sends with it, however they are drawn:
        `draw(visible, background, holdouts=())` gives a layer, `cover(visible)` the
        coverage mask of `visible` alone (no background, shadows not needed)."""
        layer = draw(self.server, self.server_background, self.server_holdouts)
        exact = self.masked and self.exact_mask
        if self.background_on_client:
            sent = server_map(layer, layer.mask, True) if exact else None
            return ServerFrame(layer, sent, pad_empty(layer.rgb, layer.mask))
        if not exact:
            return ServerFrame(layer, None, layer.rgb)
        # Client-foreground: the video keeps what lies behind the client's assets (holes
        # would cost the encoder their edges); the map needs where they are, drawn alone.
        drawn = draw(self.server, self.server_background)
        return ServerFrame(drawn, server_map(layer, cover(self.client), False), drawn.rgb)

    def map_sent(self, server: ServerFrame) -> np.ndarray | None:
        """What the map stream carries for `server`: the exact map (ours), the server's
        coverage for the coded mask (the paper's), or None (no map this split)."""
        if not self.masked:
            return None
        return server.sent if self.exact_mask else server.layer.mask

    def alpha(self, received: np.ndarray | None, client_mask: np.ndarray | None):
        """Where the composite shows the server's video, as alpha (H, W) in [0, 1], from
        the map as the client received it (the exact map, or the coded mask's decoded
        luma) and the client's own coverage; None: the client's assets over the server's
        opaque frame."""
        if not self.masked or client_mask is None:
            return None
        if self.exact_mask:
            return video_alpha(received, client_mask, self.background_on_client)
        return mask_alpha(received)

    def compose(
        self, server_rgb: np.ndarray | None, client: Layer | None, received: np.ndarray | None
    ) -> np.ndarray:
        """The frame the viewer sees, from the server's (decoded) video, the client's own
        layer and the map as received."""
        mask = client.mask if client is not None else None
        shown = self.alpha(received, mask)
        return composite(server_rgb if self.server else None, client, shown)


def shadow_casters(
    ids: Sequence[str],
    dynamic: Collection[str],
    drawn: Collection[str],
    posed: Collection[str],
    static_shadows: bool = True,
) -> tuple[str, ...]:
    """Who casts shadows on a side that draws `drawn` and has the poses of `posed` too:
    those, and the static assets (their geometry is on both sides), unless it draws only
    dynamic ones and `static_shadows` is False: no static shadow falls on those, and the
    static shadow pass was about a third of what the nearest character costs."""
    static = {a for a in ids if a not in dynamic}
    needed = static_shadows or bool(static & set(drawn))
    known = set(drawn) | set(posed) | (static if needed else set())
    return tuple(a for a in ids if a in known)


def split_view(
    ids: Sequence[str],
    background: Collection[str],
    dynamic: Collection[str],
    client: Sequence[str],
    server: Sequence[str],
    coded_mask: bool = False,
    static_shadows: bool = True,
) -> SplitView:
    """The view of the split `client` / `server` of a scene whose assets are `ids`
    (`background`: the background ones; `dynamic`: those with control weights, whose
    poses can be sent). The server's dynamic assets' poses go to the client, whose
    assets and floor their shadows fall on (cheap to cast: shadow proxies)."""
    if set(client) & set(server):
        raise ValueError(f"assets on both sides: {sorted(set(client) & set(server))}")
    posed = tuple(a for a in server if client and a in dynamic)
    casters = shadow_casters(ids, dynamic, client, posed, static_shadows)
    on_client = bool(set(background) & set(client))
    return SplitView(tuple(client), tuple(server), posed, casters, on_client, not coded_mask)


@dataclass
class Composite:
    frame: np.ndarray  # (H, W, 3) what the client shows
    server: Layer
    client: Layer | None


def draw_server(
    session: RenderSession, frame: int, view: SplitView, camera: np.ndarray | None = None
) -> ServerFrame:
    """`SplitView.server_frame` drawn by the renderer at `frame` (the live server's
    path), from `camera` (camera-to-world; default the clip's)."""

    def draw(visible, background, holdouts=()):
        return session.render(
            frame, visible=visible, background=background, holdouts=holdouts, camera=camera
        )

    def cover(visible):  # only the coverage counts: no shadow pass
        layer = session.render(
            frame, visible=visible, shadow_casters=(), background=None, camera=camera
        )
        return layer.mask

    return view.server_frame(draw, cover)


def compose_uncompressed(session: RenderSession, frame: int, view: SplitView) -> Composite:
    """Both sides of `view` rendered by one session at `frame`, exact poses and no
    codec, composed as the client composes them."""
    server = draw_server(session, frame, view)
    client = session.render(frame, **view.client_draw()) if view.client else None
    sent = view.map_sent(server)
    received = sent if sent is None or view.exact_mask else np.where(sent, 255, 0)
    return Composite(view.compose(server.video, client, received), server.layer, client)
