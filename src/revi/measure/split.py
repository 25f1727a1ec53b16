"""One split measured: what the client of a split draws (its set, the server's assets it
draws as depth-only holdouts from the poses it receives, the shadow casters it knows),
the server set rendered and encoded at the CRF its rule picks, the client set rendered
and timed, and the composite the viewer sees, scored against the full render.

Rules for the server layer's rate: "composite" (ours) searches the CRF at which the
composite is visually lossless; "paper" encodes the layer alone at its own visually
lossless CRF and adds the coded mask stream when the background is on the client.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.mask import mask_stream
from revi.codec.quality import VMAF_TARGET, visually_lossless, vmaf
from revi.codec.video import HevcDecoder, HevcEncoder, Recipe
from revi.codec.weights import frame_packets_kbps
from revi.control.split import poses_needed
from revi.measure.rate import composite_quality, search_crf
from revi.render.compose import composite
from revi.render.layer import Layer, RenderSession
from revi.scene.host import SceneHost

RATE_RULES = ("composite", "paper")
PROFILE_START_CRF = 28
PROFILE_ENCODES = 10  # enough for the search to converge from any start


@dataclass(frozen=True)
class SplitOutcome:
    server_kbps: float  # the server set's video at its rule's CRF (+ the coded mask)
    client_ms: float  # mean client render ms per frame (0: no client set)
    composite_vmaf: float


@dataclass(frozen=True)
class ClientView:
    """What the client of a split draws, and what it is sent to draw it."""

    client: tuple[str, ...]
    server: tuple[str, ...]
    posed: tuple[str, ...]  # server assets whose poses are sent
    holdouts: tuple[str, ...]  # server assets drawn into depth only
    casters: tuple[str, ...]  # assets whose shadows the client casts (poses it knows)
    background_on_client: bool


def client_view(
    host: SceneHost, client, server, frames: np.ndarray, coded_mask: bool = False
) -> ClientView:
    """The client's view of a split over `frames`, as the live client forms it from
    what the server sends: poses of the server assets that can meet its own on screen
    (all of them when it draws the background), static assets always known. With the
    coded mask (the paper's way) no holdouts: poses only for the shadows on the client's
    background."""
    background = host.background()
    on_client = bool(background & set(client))
    if coded_mask:
        posed = tuple(a for a in server if on_client and a not in background)
    else:
        posed = poses_needed(client, server, host.boxes(frames), background)
    posed = tuple(a for a in posed if a in host.codebooks)
    known = set(client) | set(posed) | {a for a in host.ids if a not in host.codebooks}
    holdouts = () if coded_mask else tuple(a for a in server if a in known and a not in background)
    return ClientView(
        tuple(client),
        tuple(server),
        posed,
        holdouts,
        tuple(a for a in host.ids if a in known),
        on_client,
    )


def render_client(session: RenderSession, frame: int, view: ClientView) -> Layer | None:
    """The client's layer of `view` (None: the client draws nothing)."""
    if not view.client:
        return None
    return session.render(
        frame,
        visible=view.client,
        shadow_casters=view.casters,
        background="scene" if view.background_on_client else None,
        holdouts=view.holdouts,
    )


def render_server(session: RenderSession, frame: int, view: ClientView) -> Layer:
    background = None if view.background_on_client else "scene"
    return session.render(frame, visible=view.server, background=background)


def measure_split(
    session: RenderSession,
    frames: Sequence[int],
    view: ClientView,
    reference: Sequence[np.ndarray],
    fps: int,
    recipe: Recipe,
    rule: str = "composite",
) -> SplitOutcome:
    """The split's measured costs and its composite's VMAF against `reference`."""
    if rule not in RATE_RULES:
        raise ValueError(f"rate rule must be one of {RATE_RULES}, got {rule!r}")
    paper = rule == "paper"
    client = [render_client(session, f, view) for f in frames]
    client_ms = [1000 * layer.seconds for layer in client if layer is not None]
    server_kbps, decoded, masks = 0.0, [None] * len(frames), [None] * len(frames)
    if view.server:
        layers = [render_server(session, f, view) for f in frames]
        rgb = [layer.rgb for layer in layers]
        if paper:
            crf = visually_lossless(rgb, fps, VMAF_TARGET, recipe).crf
        else:
            bg = view.background_on_client
            crf = search_crf(
                lambda c: composite_quality(rgb, client, bg, reference, fps, recipe.with_crf(c)),
                VMAF_TARGET,
                PROFILE_START_CRF,
                PROFILE_ENCODES,
            ).crf
        units = HevcEncoder(*session.size, fps, recipe.with_crf(crf)).encode_all(rgb)
        decoded = HevcDecoder().decode_all(units)
        server_kbps = kbps(sum(u.size for u in units), len(units), fps)
        if view.background_on_client and paper:
            report = mask_stream([layer.mask for layer in layers], fps)
            server_kbps += report.kbps
            masks = list(report.decoded)
    shown = [
        composite(d if view.server else None, layer, view.background_on_client, m)
        for d, layer, m in zip(decoded, client, masks, strict=True)
    ]
    return SplitOutcome(
        server_kbps,
        float(np.mean(client_ms)) if client_ms else 0.0,
        vmaf(shown, list(reference), fps).mean,
    )


def weights_kbps(host: SceneHost, ids: Sequence[str], frames: np.ndarray) -> float:
    """kbps of the pose packets that carry the dynamic assets among `ids` over `frames`,
    each at its codebook's offered d (one packet per frame for all of them)."""
    latents, steps = {}, {}
    for a in ids:
        if a in host.codebooks:
            cb, i = host.codebooks[a], host.ids.index(a)
            latents[i] = cb.latents(
                host.scene.assets[a], host.state.assets[a].weights[frames], cb.d
            )
            steps[i] = cb.step
    return frame_packets_kbps(latents, steps, host.scene.fps)
