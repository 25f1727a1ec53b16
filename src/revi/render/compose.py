"""Compositing the server's and the client's layers: the pixel rules (the split itself, by
distance, is revi.control.split.mode_split; who draws what in it, and which of these
rules applies, is `revi.render.view`).

By depth (the default): the server draws the client's assets into its depth as holdouts,
so it knows per pixel whose surface is nearest, and sends an exact map (`server_map`).
With the background on the client, the map is where a server asset is nearest: the
viewer sees the video there and the client's render elsewhere. With the background on
the server, the map is only where a server asset hides a client asset (a table's edge in
front of a leg, a character passing in front): the client's render shows wherever it
covers, except there. Its coverage is its own, from the poses it decoded, so a silhouette
half a pixel off shows the server's background, not a hole, and the map carries no
silhouettes (146 kbps on the still camera's client-foreground run, now a few bytes).
Exact in both modes, whatever passes in front of what, walls included.

Through a coded mask (the paper's client-background): the server also streams its
foreground's coverage, and the client lays the decoded video over its own frame through it.
"""

from __future__ import annotations

import numpy as np

from revi.render.layer import Layer

# Pixels a server layer's colours are carried out past its edge (see `pad_empty`).
# Measured on a 320x180 room orbit, 5 characters, client-background prefixes k = 1..5,
# at the CRF the composite search picks: black 309/272/226/158/113 kbps; padded to 3 px
# 228/207/181/144/115 (VMAF 95.2-99.4, all at least black's but one at 95.2 vs 95.5);
# padded to the whole frame 268/237/202/165/135 (past a few pixels the padding is
# content the encoder pays for).
PAD_RADIUS = 3


def pad_empty(rgb: np.ndarray, drawn: np.ndarray) -> np.ndarray:
    """`rgb` with the pixels within `PAD_RADIUS` of `drawn` given their nearest drawn
    pixel's colour, the rest black: the frame a server video carries when the client
    draws the background. The viewer never sees those pixels, but the encoder does: a
    hard edge to black costs bits, and 4:2:0 chroma blends the black into a thin
    character's own pixels (a robot of 2-pixel tubes came out grey at 320x180)."""
    if drawn.all() or not drawn.any():
        return rgb
    from scipy.ndimage import distance_transform_edt

    dist, (rows, cols) = distance_transform_edt(~drawn, return_indices=True)
    out = rgb[rows, cols]
    out[dist > PAD_RADIUS] = 0
    return out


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
    server_alpha: np.ndarray | None = None,
) -> np.ndarray:
    """What the viewer sees: one side's frame when the other has nothing; else the
    server's video over the client's frame where `server_alpha` (H, W) in [0, 1] says the
    video shows (the exact depth map, or a decoded mask's soft alpha); without it, the
    client's assets over the server's opaque frame (the paper's client-foreground)."""
    if client is None:
        return server_rgb.copy()
    if server_rgb is None:
        return client.rgb.copy()
    if server_alpha is not None:
        return over(server_rgb, server_alpha, client.rgb)
    return client_foreground(server_rgb, client)


def server_map(server: Layer, client_coverage: np.ndarray, background_on_client: bool):
    """The exact map the server sends, from its layer drawn with the client's assets as
    holdouts: where a server asset is the nearest surface (the client draws the
    background), or where one hides a client asset, whose `client_coverage` the server
    draws without its own (the server draws the background)."""
    if background_on_client:
        return server.mask
    return client_coverage & ~server.holdout


def video_alpha(sent: np.ndarray, client_mask: np.ndarray, background_on_client: bool):
    """Where the composite shows the server's video (float alpha) from the map it sent
    and the client's own coverage: the map itself (the client draws the background), or
    everywhere but where the client covers and the map says nothing hides it."""
    if background_on_client:
        return sent.astype(np.float32)
    return (~client_mask | sent).astype(np.float32)
