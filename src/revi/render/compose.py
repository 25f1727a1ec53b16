"""Compositing the server's and the client's layers, split by distance (the paper's rule).

client-foreground: the server renders the background and the farther assets as an opaque
frame; the client renders the nearest assets with alpha and draws them over the decoded
video. client-background: the server renders the nearest assets and their segmentation
mask; the client renders the background and the farther assets and lays the server's
foreground over them through the decoded mask.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from revi.render.layer import Layer, RenderSession

Mode = Literal["client-foreground", "client-background"]
MODES: tuple[Mode, ...] = ("client-foreground", "client-background")


@dataclass(frozen=True)
class Split:
    client: tuple[str, ...]
    server: tuple[str, ...]
    mode: Mode


def split_by_distance(
    nearest_first: Sequence[str], background: Sequence[str], k: int, mode: Mode
) -> Split:
    """The k nearest non-background assets go to the client (client-foreground) or to the
    server (client-background); everything else, the background included, to the other."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    movable = [a for a in nearest_first if a not in background]
    if not 0 <= k <= len(movable):
        raise ValueError(f"k={k} outside 0..{len(movable)}")
    near, far = tuple(movable[:k]), tuple(movable[k:]) + tuple(background)
    if mode == "client-foreground":
        return Split(client=near, server=far, mode=mode)
    return Split(client=far, server=near, mode=mode)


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


@dataclass
class Composite:
    frame: np.ndarray  # (H, W, 3) what the client shows
    server: Layer
    client: Layer


def compose(session: RenderSession, frame: int, split: Split) -> Composite:
    """Render both sides of `split` (uncompressed) and compose them.

    Geometry is on both sides: every asset casts its shadows on each side's render."""
    if split.mode == "client-foreground":
        server = session.render(frame, visible=split.server)
        client = session.render(frame, visible=split.client, background=None)
        out = client_foreground(server.rgb, client)
    else:
        server = session.render(frame, visible=split.server, background=None)
        client = session.render(frame, visible=split.client)
        out = client_background(client.rgb, server.rgb, server.mask.astype(np.uint8) * 255)
    return Composite(out, server, client)
