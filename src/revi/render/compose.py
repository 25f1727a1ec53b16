"""Compositing the server's and the client's layers (the split itself, by distance, is
revi.control.split.mode_split).

By depth (the default): the client holds every asset, so it draws the server's assets it
knows the poses of as depth-only holdouts. Where one of its own assets is the nearest
surface it shows its pixel, where a holdout is, the decoded video's; elsewhere the side
that draws the background fills in. Exact in both modes, whatever passes in front of what.

Through a coded mask (the paper's client-background): the server also streams its
foreground's coverage, and the client lays the decoded video over its own frame through it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.control.split import MODES
from revi.render.layer import Layer, RenderSession


def mask_alpha(mask: np.ndarray, low: int = 64, high: int = 192) -> np.ndarray:
    """Coverage in [0, 1] from a decoded (lossy) 8-bit mask: values near 0 or 255 snap to
    0 or 1, codec ringing in between becomes a soft ramp instead of speckle."""
    m = np.asarray(mask, dtype=np.float32)
    return np.clip((m - low) / float(high - low), 0.0, 1.0)


def over(top_rgb: np.ndarray, alpha: np.ndarray, bottom_rgb: np.ndarray) -> np.ndarray:
    """`top` over `bottom` with straight alpha (H, W) in [0, 1]."""
    a = alpha[..., None]
    out = top_rgb.astype(np.float32) * a + bottom_rgb.astype(np.float32) * (1 - a)
    return np.round(out).astype(np.uint8)


def client_foreground(server_rgb: np.ndarray, client: Layer) -> np.ndarray:
    """The decoded server video with the client's near assets drawn over it."""
    return over(client.rgb, client.mask.astype(np.float32), server_rgb)


def client_background(
    client_rgb: np.ndarray, server_rgb: np.ndarray, server_mask: np.ndarray
) -> np.ndarray:
    """The client's background with the server's foreground laid over it through the
    (decoded, 8-bit) mask."""
    return over(server_rgb, mask_alpha(server_mask), client_rgb)


def composite(
    server_rgb: np.ndarray | None,
    client: Layer | None,
    background_on_client: bool,
    server_mask: np.ndarray | None = None,
) -> np.ndarray:
    """What the viewer sees: one side's frame when the other has nothing; else, with the
    server's decoded mask, the server's foreground over the client's frame through it;
    else by depth: the client's pixels where its assets are nearest, the server's where a
    holdout is, and the background's side everywhere else."""
    if client is None:
        return server_rgb.copy()
    if server_rgb is None:
        return client.rgb.copy()
    if server_mask is not None:
        return client_background(client.rgb, server_rgb, server_mask)
    if background_on_client:
        out = client.rgb.copy()
        out[client.holdout] = server_rgb[client.holdout]
        return out
    return client_foreground(server_rgb, client)


@dataclass
class Composite:
    frame: np.ndarray  # (H, W, 3) what the client shows
    server: Layer
    client: Layer


def compose(
    session: RenderSession,
    frame: int,
    client: tuple[str, ...],
    server: tuple[str, ...],
    mode: str,
) -> Composite:
    """Render both sides of a split (uncompressed) and compose them as `mode` does.

    Geometry is on both sides: every asset casts its shadows on each side's render."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    on_server = mode == "client-foreground"  # which side draws the scene's background
    server_layer = session.render(frame, visible=server, background="scene" if on_server else None)
    client_layer = session.render(
        frame, visible=client, background=None if on_server else "scene", holdouts=server
    )
    frame_rgb = composite(server_layer.rgb, client_layer, not on_server)
    return Composite(frame_rgb, server_layer, client_layer)
