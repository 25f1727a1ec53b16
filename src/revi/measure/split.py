"""One split measured: drawn as its view says (`revi.render.view`: the client its set
with the shadows it knows the casters of, posed and seen as its streams deliver them; the
server its set with the client's assets as depth-only holdouts, so that it knows per
pixel what its video shows), the server set encoded at the CRF its rule picks through the
same stream codecs the producer uses, the client set rendered and timed, and the
composite the viewer sees, scored against the full render.

Rules for the server layer's rate: "composite" (ours) searches the CRF at which the
composite is visually lossless; "layer" (the paper's profiling) encodes the layer alone
at its own visually-lossless CRF.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.mask import MASK_CRF
from revi.codec.quality import VMAF_TARGET, vmaf
from revi.codec.state import received
from revi.codec.streams import (
    CodedMaskEncoder,
    ExactMapDecoder,
    ExactMapEncoder,
    VideoDecoder,
)
from revi.codec.video import Recipe
from revi.codec.weights import frame_packets_kbps, round_trip
from revi.control.split import MODE_ORDER, order_ids
from revi.measure.layers import AssetLayers, kbps_at_crf
from revi.measure.rate import CompositeFrames, layer_crf, visually_lossless
from revi.render.layer import Layer, RenderSession
from revi.render.view import ServerFrame, SplitView, draw_server, split_view
from revi.scene.host import SceneHost

RATE_RULES = ("composite", "layer")
CALIBRATION_SETS = 3  # the lightest assets' first prefixes, timed beside the chain
PROFILE_START_CRF = 28
PROFILE_ENCODES = 10  # enough for the search to converge from any start


@dataclass(frozen=True)
class SplitOutcome:
    server_kbps: float  # the server set's video at its rule's CRF (+ the coded mask)
    client_ms: float  # mean client render ms per frame (0: no client set)
    composite_vmaf: float
    crf: int | None = None  # the server layer's CRF (None: nothing on the server)


def host_view(
    host: SceneHost, client, server, coded_mask: bool = False, static_shadows: bool = True
) -> SplitView:
    """The split's view (`revi.render.view.split_view`) of a scene the server holds:
    its dynamic assets are those it has codebooks of (whose poses it can send)."""
    return split_view(
        host.ids, host.background(), host.codebooks, client, server, coded_mask, static_shadows
    )


STATIC_SHADOW_SAMPLES = 12  # frames the check looks at, spread over the clip
STATIC_SHADOW_LEVEL = 2  # 8-bit levels: a change above this is a shadow, not rounding


def static_shadows_reach(host: SceneHost, session: RenderSession) -> bool:
    """Whether a static asset's shadow falls on a dynamic one anywhere in the clip: the
    dynamic assets drawn with and without the static casters, on frames spread over the
    clip, compared on their own pixels."""
    dynamic = [a for a in host.ids if a in host.codebooks]
    if not dynamic:
        return False
    frames = np.unique(np.linspace(0, host.scene.frames - 1, STATIC_SHADOW_SAMPLES).astype(int))
    for f in frames:
        lit = session.render(int(f), visible=dynamic, background=None)
        alone = session.render(int(f), visible=dynamic, shadow_casters=dynamic, background=None)
        diff = np.abs(lit.rgb.astype(np.int16) - alone.rgb.astype(np.int16)).max(axis=2)
        if (diff[lit.mask > 0] > STATIC_SHADOW_LEVEL).any():
            return True
    return False


def render_client(
    session: RenderSession, frame: int, view: SplitView, host: SceneHost | None = None, d=None
) -> Layer | None:
    """The client's layer of `view` (None: the client draws nothing); with `host`, drawn
    as the client draws it: posed from the decoded weights of its packets (at `d`, asset
    -> latent size, default the offered d) and seen from the camera and lights as the
    state stream delivers them, not the scene's exact ones."""
    if not view.client:
        return None
    if host is None:
        return session.render(frame, **view.client_draw())
    camera, lights = received_state(host, frame)
    return session.render(
        frame,
        **view.client_draw(),
        weights=decoded_poses(host, (*view.client, *view.posed), frame, d),
        camera=camera,
        lights=lights,
    )


def received_state(host: SceneHost, frame: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The camera and lights of `frame` as the client decodes them from the state
    stream (`revi.codec.state`)."""
    ids = [light.id for light in host.scene.spec.lights]
    camera, lights = received(host.state.camera[frame], [host.state.lights[i][frame] for i in ids])
    return camera, dict(zip(ids, lights, strict=True))


def latents(host: SceneHost, asset: str, frames, d: int | None = None) -> np.ndarray:
    """A dynamic asset's latents at `frames` (F, d), at `d` (default: the offered d)."""
    cb = host.codebooks[asset]
    w = host.state.assets[asset].weights[frames]
    return cb.latents(host.scene.assets[asset], w, d or cb.d)


def decoded_poses(host: SceneHost, assets, frame: int, d=None) -> dict[str, np.ndarray]:
    """The control weights the client poses the dynamic ones among `assets` with at
    `frame`: the latents at their d, quantised as a packet carries them, decoded."""
    poses = {}
    for a in assets:
        if a in host.codebooks:
            cb = host.codebooks[a]
            y = latents(host, a, frame, (d or {}).get(a))
            poses[a] = cb.weights(round_trip(y, cb.step))[0]
    return poses


def compose_client(assets: AssetLayers, view: SplitView) -> Layer | None:
    """`render_client`'s layer, composed from the frame's per-asset layers in the
    client's view (posed from decoded weights: `revi.measure.layers.render_assets`)."""
    if not view.client:
        return None
    return assets.layer(view.client, view.client_background)


def compose_server(assets: AssetLayers, view: SplitView) -> ServerFrame:
    """`draw_server`'s frame composed from the frame's per-asset layers (exact poses):
    the same layer and map, by depth instead of by drawing."""
    return view.server_frame(assets.layer, lambda visible: assets.layer(visible, None).mask)


def measure_split(
    session: RenderSession,
    frames: Sequence[int],
    view: SplitView,
    reference: Sequence[np.ndarray],
    fps: int,
    recipe: Recipe,
    rule: str = "composite",
    host: SceneHost | None = None,
    start_crf: int = PROFILE_START_CRF,
) -> SplitOutcome:
    """The split rendered directly and scored (`score_split`). With `host`, the
    client's layer is posed from decoded weights, as the client's is."""
    client = [render_client(session, f, view, host) for f in frames]
    server = [draw_server(session, f, view) for f in frames] if view.server else None
    timed = [1000 * layer.seconds for layer in client if layer is not None]
    client_ms = float(np.mean(timed)) if timed else 0.0
    return score_split(client, server, view, reference, fps, recipe, rule, start_crf, client_ms)


def score_split(
    client: Sequence[Layer | None],
    server: Sequence[ServerFrame] | None,
    view: SplitView,
    reference: Sequence[np.ndarray],
    fps: int,
    recipe: Recipe,
    rule: str = "composite",
    start_crf: int = PROFILE_START_CRF,
    client_ms: float = 0.0,
) -> SplitOutcome:
    """A split's costs from its frames, however they were drawn (rendered, or composed
    from per-asset layers): the server layer encoded at its rule's CRF, the exact map's
    bits (ours) or the coded mask's (the paper's) counted in the server's, and the
    composite's VMAF against `reference`. `start_crf` is where the composite rule's
    search starts (a neighbouring split's CRF makes it short); `client_ms` is passed
    through (the client's frames' time, measured by the caller)."""
    if rule not in RATE_RULES:
        raise ValueError(f"rate rule must be one of {RATE_RULES}, got {rule!r}")
    if not view.server:
        shown = [view.compose(None, layer, None) for layer in client]
        return SplitOutcome(0.0, client_ms, vmaf(shown, list(reference), fps).mean)
    frames, map_kbps = composite_frames(server, client, view, reference, fps, recipe)
    if rule == "layer":
        crf = visually_lossless(frames.server, fps, VMAF_TARGET, recipe).crf
    else:
        crf = layer_crf(frames, recipe, VMAF_TARGET, start_crf, max_encodes=PROFILE_ENCODES).crf
    score, layer_kbps = frames.quality(recipe.with_crf(crf))
    return SplitOutcome(map_kbps + layer_kbps, client_ms, score, crf)


def received_maps(
    server: Sequence[ServerFrame], view: SplitView, fps: int, recipe: Recipe
) -> tuple[list, float]:
    """The map of each frame as the client receives it (the exact map, the coded mask's
    decoded luma, or None: no map this split) and the map stream's kbps, through the
    stream codecs the producer sends them with."""
    sent = [view.map_sent(part) for part in server]
    if not view.masked:
        return sent, 0.0
    h, w = server[0].video.shape[:2]
    if view.exact_mask:
        encoder, decoder = ExactMapEncoder(), ExactMapDecoder((h, w))
    else:
        encoder = CodedMaskEncoder(w, h, fps, recipe, MASK_CRF)
        decoder = VideoDecoder(gray=True, codec=recipe.decoder)
    packets = [encoder.encode(m, i) for i, m in enumerate(sent)]
    received = [decoder.decode(p, i) for i, p in enumerate(packets)]
    return received, kbps(sum(len(p) for p in packets), len(packets), fps)


def composite_frames(
    server: Sequence[ServerFrame],
    client: Sequence[Layer | None],
    view: SplitView,
    reference: Sequence[np.ndarray],
    fps: int,
    recipe: Recipe,
) -> tuple[CompositeFrames, float]:
    """A split's frames as the measurement core scores them (the maps as the client
    receives them, and the alpha its view makes of them), and the map stream's kbps."""
    maps, map_kbps = received_maps(server, view, fps, recipe)
    masks = [layer.mask if layer is not None else None for layer in client]
    alphas = [view.alpha(m, c) for m, c in zip(maps, masks, strict=True)]
    videos = [part.video for part in server]
    return CompositeFrames(videos, client, alphas, reference, fps), map_kbps


def weights_kbps(host: SceneHost, ids: Sequence[str], frames: np.ndarray) -> float:
    """kbps of the pose packets that carry the dynamic assets among `ids` over `frames`,
    each at its codebook's offered d (one packet per frame for all of them)."""
    dynamic = [a for a in ids if a in host.codebooks]
    tracks = {host.ids.index(a): latents(host, a, frames) for a in dynamic}
    steps = {host.ids.index(a): host.codebooks[a].step for a in dynamic}
    return frame_packets_kbps(tracks, steps, host.scene.fps)


@dataclass(frozen=True)
class MarginalPrices:
    """Each asset's price where the mode's order hands it to the client."""

    c_ms: dict[str, float]  # client render ms per frame it adds
    kbps: dict[str, float]  # kbps its pixels add to a layer (what the server's saves)
    order: tuple[str, ...]  # the order the chain added them in
    fixed_ms: float = 0.0  # the part of the first asset's c_ms any client set pays
    # What the chain measured, for a live probe to keep (`revi.stream.rolling`): each
    # timed client set with its median ms and mean covered pixels, and the whole
    # scene's layer kbps at the chain's CRF (its first step's "before").
    timed: tuple[tuple[tuple[str, ...], float, float], ...] = ()
    layer_kbps: float = 0.0


def marginal_prices(
    host: SceneHost,
    session: RenderSession,
    frames: Sequence[int],
    mode: str,
    recipe: Recipe,
    static_shadows: bool = True,
    full_rgb: Sequence[np.ndarray] | None = None,
) -> MarginalPrices:
    """Prices along the chain of the client's prefix sets P1 < P2 < ... of `mode`'s
    order, each drawn as the client would (its shadow casters, the scene's sky with the
    background): asset k saves the server's layer kbps(Sk-1) - kbps(Sk) at `recipe`'s
    CRF, Sk being all but Pk (`server_chain_kbps`), and takes the time the chain's fitted
    cost model gives it (`chain_costs`). Shared costs (the shadow pass, occlusion, the
    room's shadows) are then counted once, where an asset alone on grey counts them all
    again; the prices of the first k add up to what the client's set of k costs and what
    the server's layer saves. `full_rgb`: the whole scene's renders of `frames`, when
    the caller has them (the probe does)."""
    frames = list(frames)
    sequence = order_ids(host.distances(np.asarray(frames)), MODE_ORDER[mode])
    views = [
        host_view(host, sequence[:k], sequence[k:], static_shadows=static_shadows)
        for k in range(1, len(sequence) + 1)
    ]
    # More sets for the fit only, the lightest assets' first CALIBRATION_SETS prefixes:
    # they pin the fixed cost, which a chain that starts with its heaviest asset (the
    # still camera's nearest) leaves to extrapolation (fitted at 17 ms, where small sets
    # measured 3-6 ms under their prices).
    triangles = [host.scene.assets[a].triangle_count for a in sequence]
    calibration = calibration_sets(host, sequence)
    views += [
        host_view(host, s, [a for a in sequence if a not in s], static_shadows=static_shadows)
        for s in calibration
    ]
    # Frame by frame, every set in turn: a slow spell of the machine (the client still
    # drawing the last interval beside the server) then slows every set alike, where set
    # after set it had priced the background, first in the chain, at 0.50-0.55 of the
    # full render in one interval and 0.20 in the next. Posed from the decoded weights, as
    # the client poses them: every set pays for posing all of its assets.
    drawn = [[render_client(session, f, view, host) for view in views] for f in frames]
    ms = [1000 * float(np.median([row[k].seconds for row in drawn])) for k in range(len(views))]
    covered = [float(np.mean([row[k].mask.sum() for row in drawn])) for k in range(len(views))]
    if full_rgb is None:
        full_rgb = [session.render(f).rgb for f in frames]
    layer_kbps = kbps_at_crf(list(full_rgb), host.scene.fps, recipe)
    rate = server_chain_kbps(host, session, frames, sequence, recipe, full_rgb, layer_kbps)
    n = len(sequence)
    calibration = [
        (ms[n + k], sum(host.scene.assets[a].triangle_count for a in s), covered[n + k])
        for k, s in enumerate(calibration)
    ]
    steps, fixed = chain_costs(ms[:n], triangles, covered[:n], calibration)
    c_ms = dict(zip(sequence, steps, strict=True))
    sets = [tuple(v.client) for v in views]
    timed = tuple(zip(sets, ms, covered, strict=True))
    return MarginalPrices(c_ms, rate, tuple(sequence), fixed, timed, layer_kbps)


def calibration_sets(host: SceneHost, sequence: Sequence[str]) -> list[list[str]]:
    """The lightest assets' first CALIBRATION_SETS prefixes (by triangles), timed
    beside a chain for its cost model's fit only."""
    triangles = [host.scene.assets[a].triangle_count for a in sequence]
    lightest = [sequence[i] for i in np.argsort(triangles, kind="stable")]
    return [lightest[:k] for k in range(1, min(CALIBRATION_SETS, len(sequence) - 1) + 1)]


def server_chain_kbps(
    host: SceneHost,
    session: RenderSession,
    frames: Sequence[int],
    sequence,
    recipe: Recipe,
    full_rgb: Sequence[np.ndarray] | None = None,
    layer_kbps: float | None = None,
) -> dict[str, float]:
    """What each asset of the chain saves the server's layer at `recipe`'s CRF when it
    moves to the client after the ones before it: kbps(Sk-1) - kbps(Sk), Sk all but the
    first k, drawn as the server draws its layer. What an asset adds to the client's
    layer is not what the server's saves: on the still camera the nearest character,
    half out of the frame, cost a black layer its whole bits, where the server's layer,
    which draws the room behind it instead, saved 7%. `full_rgb`: the whole scene's
    renders of `frames`, when the caller has them; `layer_kbps`: their kbps at
    `recipe`'s CRF, when the caller has it."""
    if layer_kbps is None:
        if full_rgb is None:
            full_rgb = [session.render(f).rgb for f in frames]
        layer_kbps = kbps_at_crf(list(full_rgb), host.scene.fps, recipe)
    before = layer_kbps  # S0: the whole scene
    saved = {}
    for k, asset in enumerate(sequence, start=1):
        now = server_set_kbps(host, session, frames, sequence[k:], recipe)
        # Codec noise can make a step negative; an asset never saves less than nothing.
        saved[asset] = max(before - now, 0.0)
        before = min(before, now)
    return saved


def server_set_kbps(
    host: SceneHost, session: RenderSession, frames: Sequence[int], server, recipe: Recipe
) -> float:
    """kbps at `recipe`'s CRF of the server's layer of `server` (the rest on the client),
    drawn as the server draws it; 0 for an empty set."""
    if not server:
        return 0.0
    rgb = [server_set_layer(host, session, f, server).rgb for f in frames]
    return kbps_at_crf(rgb, host.scene.fps, recipe)


def server_set_layer(host: SceneHost, session: RenderSession, frame: int, server) -> Layer:
    """The server's layer of `server` (the rest on the client) at `frame`, as the
    server's video carries it (what `server_set_kbps` encodes)."""
    view = host_view(host, [a for a in host.ids if a not in set(server)], list(server))
    return session.render(frame, visible=view.server, background=view.server_background)


def chain_costs(
    ms: Sequence[float],
    triangles: Sequence[int],
    covered: Sequence[float],
    calibration: Sequence[tuple[float, float, float]] = (),
):
    """Each chain step's time, from a cost model fitted to the whole chain: a set's time
    = a fixed cost + b per triangle + c per covered pixel (a GPU is bound by one or the
    other; lavapipe by triangles), non-negative least squares over the chain's sets.
    Time differences alone priced the still camera's 8 characters behind the nearest at
    0.40 where they took 0.59: a step's noise (this machine's timings swing 20%) is its
    asset's whole price, and a client free to pick any set picks the underpriced. The
    first step also carries the fixed cost. (steps, the fixed cost); ms: each prefix
    set's median time, `triangles` each step's asset's, `covered` each set's covered
    pixels; `calibration`: more sets' (ms, triangles, covered pixels), for the fit
    only."""
    tris = np.cumsum(np.asarray(triangles, float))
    pixels = np.maximum.accumulate(np.asarray(covered, float))
    points = [(t, p, m) for t, p, m in zip(tris, pixels, ms, strict=True)]
    points += [(t, p, m) for m, t, p in calibration]
    model = fit_cost_model(points)
    return chain_steps(model, triangles, covered), model[0]


def fit_cost_model(points: Sequence[tuple[float, float, float]]) -> tuple[float, float, float]:
    """(fixed, per triangle, per covered pixel), non-negative least squares, from the
    sets' (triangles, covered pixels, time)."""
    from scipy.optimize import nnls

    x = np.array([[1.0, t, p] for t, p, _ in points])
    y = np.array([m for _, _, m in points])
    scale = np.maximum(np.abs(x).max(axis=0), 1.0)  # conditioning
    fixed, per_triangle, per_pixel = nnls(x / scale, y)[0] / scale
    return float(fixed), float(per_triangle), float(per_pixel)


def chain_steps(model: tuple[float, float, float], triangles, covered) -> list[float]:
    """Each step's time of a chain whose steps add `triangles` and whose sets cover
    `covered` pixels, by the cost `model`; the first step carries the fixed cost."""
    fixed, per_triangle, per_pixel = model
    tris = np.cumsum(np.asarray(triangles, float))
    pixels = np.maximum.accumulate(np.asarray(covered, float))
    steps = per_triangle * np.diff(tris, prepend=0.0) + per_pixel * np.diff(pixels, prepend=0.0)
    steps[0] += fixed
    return [float(x) for x in steps]
