"""The pure half of a server session: the manifest of an interval, built from the scene
state and the interval's estimates, and a client's request checked against it. No
renderer, no encoder: unit-tested on arrays."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from revi.control.split import order_ids
from revi.scene.host import SceneHost
from revi.stream.manifest import AssetOffer, Manifest, Request, VideoRepresentation


class RequestError(ValueError):
    """A request that does not fit its manifest; `code` names the kind of mistake."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class Estimates:
    """An interval's prices per asset, and the whole scene's."""

    c_ms: dict[str, float]  # client render ms per frame
    b_vid: dict[str, float]  # kbps as server video
    full_ms: float
    full_kbps: float
    source: str  # "previous-interval" (the probe) or an estimator's kind
    fixed_ms: float = 0.0  # of the first asset's c_ms in the mode's order, what any set pays


@dataclass(frozen=True)
class RequestedSplit:
    """What a request asks for, checked: the client and server sets and each client
    asset's latent size."""

    client: tuple[str, ...]
    server: tuple[str, ...]
    d: dict[str, int]


def build_manifest(
    session_id: str,
    index: int,
    host: SceneHost,
    estimates: Estimates,
    video: VideoRepresentation,
    refresh: int,
) -> Manifest:
    """The manifest of interval `index`: every asset with its distance, rank, prices,
    screen box and offered d."""
    frames = host.interval_frames(index)
    distances = host.distances(frames)
    rank = order_ids(distances, "nearest-first")
    offers = []
    for a in host.ids:
        track = host.state.assets[a]
        cb = host.codebooks.get(a)
        offers.append(
            AssetOffer(
                id=a,
                kind=track.kind,
                distance=distances[a],
                order=rank.index(a),
                b_vid=float(estimates.b_vid[a]),
                b_enc=cb.kbps(host.scene.assets[a], track.weights[frames], host.scene.fps)
                if cb
                else 0.0,
                c=float(estimates.c_ms[a]) / estimates.full_ms,
                c_ms=float(estimates.c_ms[a]),
                box=track.box_over(frames),
                d=cb.d if cb else 0,
                d_max=cb.d_max if cb else 0,
            )
        )
    return Manifest(
        session=session_id,
        interval=index,
        frame_start=int(frames[0]),
        frame_end=int(frames[-1]) + 1,
        fps=host.scene.fps,
        video=video,
        assets=offers,
        full_cloud_kbps=estimates.full_kbps,
        full_render_ms=estimates.full_ms,
        c_fixed=estimates.fixed_ms / estimates.full_ms,
        estimator=estimates.source,
        refresh=refresh,
    )


PEER_NAME_CHARS = 40  # of a name the peer sent, at most, in an error sent back
PEER_NAMES = 5  # names the peer sent, at most, in an error sent back


def peer_names(names) -> str:
    """Names a peer sent, as an error quotes them: a few, each cut short, never the
    megabytes a hostile request can carry (a 16 MiB name came back whole)."""
    names = sorted(names)
    shown = []
    for name in names[:PEER_NAMES]:
        quoted = ascii(name)  # escapes count: U+0085 is 4 characters quoted
        if len(quoted) > PEER_NAME_CHARS:
            quoted = f"{quoted[:PEER_NAME_CHARS]}... ({len(name):,} characters)"
        shown.append(quoted)
    more = f" and {len(names) - PEER_NAMES:,} more" if len(names) > PEER_NAMES else ""
    return "[" + ", ".join(shown) + "]" + more


def validate_request(m: Manifest | None, request: Request) -> RequestedSplit:
    """The request as a checked split; RequestError if it does not fit manifest `m`. A
    move (the rest of the interval streaming now) is checked against the latest offer,
    whichever interval it priced: every manifest of a session offers the same assets."""
    if m is None or (request.interval != m.interval and not request.move):
        raise RequestError(
            "wrong-interval",
            f"request for interval {request.interval}, "
            f"the current manifest is {None if m is None else m.interval}",
        )
    offered = {a.id: a for a in m.assets}
    count = len(request.client) + len(request.server) + len(request.d)
    if count > 2 * len(offered):  # O(1), before any counting: a request names each once
        raise RequestError(
            "bad-split", f"the request names {count} assets; the manifest offers {len(offered)}"
        )
    named = Counter(request.client) + Counter(request.server)
    unknown = sorted(set(named) - set(offered))
    if unknown:
        raise RequestError("unknown-asset", f"assets not in the manifest: {peer_names(unknown)}")
    twice = sorted(a for a, n in named.items() if n > 1)
    missing = sorted(set(offered) - set(named))
    if twice or missing:
        raise RequestError(
            "bad-split",
            f"every asset once: repeated {peer_names(twice)}, missing {peer_names(missing)}",
        )
    d = {}
    for a in request.client:
        offer = offered[a]
        if not offer.d_max and a in request.d:
            raise RequestError("bad-d", f"{a} is static: it takes no d")
        want = request.d.get(a, offer.d)
        if offer.d_max and not 1 <= want <= offer.d_max:
            raise RequestError("bad-d", f"{a}: d must be within 1..{offer.d_max}, got {want}")
        if offer.d_max:
            d[a] = want
    if set(request.d) - set(request.client):
        raise RequestError(
            "bad-d",
            "d given for assets the client does not render: "
            f"{peer_names(set(request.d) - set(request.client))}",
        )
    return RequestedSplit(tuple(request.client), tuple(request.server), d)
