"""Price accuracy and cost: the full probe (every prefix set of the chain, rendered for
the client and the server) against the live probe (`revi.stream.rolling`: a few sets
an interval, the rest from its book), on one scene, in one run.

For each interval i after the first, both probes price from interval i-1's first frames
(as a server does); then every prefix split of interval i's order (the mode's) is
measured on interval i's first `--frames` frames: the client set's render time over the
whole scene's (as c), and the server layer's kbps at the session's CRF. Printed: the
median |predicted - measured| / measured of client time and of kbps for each probe, and
each probe's seconds (median), with the live over the full probe's ratio.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

from _timing import print_figures, scene_or_demo  # noqa: E402

from revi.compaction.codebook import default_cache, load_host  # noqa: E402
from revi.control.split import MODE_ORDER, order_ids  # noqa: E402
from revi.measure.layers import render_frames  # noqa: E402
from revi.measure.split import host_view, render_client, server_set_kbps  # noqa: E402
from revi.stream.probe import LIVE_PROBE_FRAMES, PROBE_FRAMES, probe, probe_frames  # noqa: E402
from revi.stream.session import ServerSession, StreamOptions  # noqa: E402


def measured_splits(session: ServerSession, interval: int, frames: int, mode: str) -> list:
    """Every prefix split of `interval`'s order: (client set, c, server kbps)."""
    host, renderer = session.host, session.renderer
    start, end = host.intervals()[interval]
    shown = list(range(start, min(end, start + frames)))
    order = order_ids(host.distances(host.interval_frames(interval)), MODE_ORDER[mode])
    full = render_frames(renderer, shown, host.ids, host.ids)
    recipe = session.recipe.with_crf(session.layer_crf)
    out = []
    for k in range(len(order) + 1):
        client, server = order[:k], order[k:]
        view = host_view(host, client, server, static_shadows=session.static_shadows)
        times = [render_client(renderer, f, view, host).seconds for f in shown] if client else [0]
        c = 1000 * statistics.median(times) / full.ms
        kbps = server_set_kbps(host, renderer, shown, server, recipe)
        out.append((client, c, kbps))
    return out


def errors(prices, splits) -> tuple[list[float], list[float]]:
    """Relative errors of the probe's c and kbps on each measured split (where the
    measured value is not 0)."""
    c_err, kbps_err = [], []
    for client, c, kbps in splits:
        predicted_c = sum(prices.c_ms[a] for a in client) / prices.full_ms
        predicted_kbps = sum(v for a, v in prices.kbps_at_crf.items() if a not in client)
        if c > 0:
            c_err.append(abs(predicted_c - c) / c)
        if kbps > 0:
            kbps_err.append(abs(predicted_kbps - kbps) / kbps)
    return c_err, kbps_err


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", type=Path, help="a scene folder (default: the demo's)")
    parser.add_argument("--mode", default="client-background")
    parser.add_argument("--frames", type=int, default=8, help="frames each split is measured on")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        host = load_host(scene_or_demo(args.scene, Path(tmp)), default_cache())
        session = ServerSession(host, "prices", args.mode, StreamOptions(prices="live"))
        try:
            figures = run(session, args.mode, args.frames)
        finally:
            session.close()
    print_figures(figures)


def run(session: ServerSession, mode: str, frames: int) -> dict:
    host = session.host
    book = session.probe.book  # the setup's probe: the whole chain, seeded
    found = {"full": ([], [], []), "live": ([], [], [])}
    for interval in range(1, len(host.intervals())):
        span = host.intervals()[interval - 1]
        splits = measured_splits(session, interval, frames, mode)
        for name in ("full", "live"):
            count = PROBE_FRAMES if name == "full" else LIVE_PROBE_FRAMES
            started = time.perf_counter()
            prices = probe(
                session.renderer,
                host,
                probe_frames(*span, count),
                session.recipe,
                "marginal" if name == "full" else "live",
                mode,
                session.layer_crf,
                session.static_shadows,
                book if name == "live" else None,
            )
            seconds = time.perf_counter() - started
            if name == "live":
                book = prices.book
            c_err, kbps_err = errors(prices, splits)
            found[name][0].extend(c_err)
            found[name][1].extend(kbps_err)
            found[name][2].append(seconds)
    table = {
        name: {
            "c_error_median": round(statistics.median(c), 3),
            "kbps_error_median": round(statistics.median(k), 3),
            "probe_s_median": round(statistics.median(s), 2),
        }
        for name, (c, k, s) in found.items()
    }
    table["live_over_full"] = {
        "probe_s": round(table["live"]["probe_s_median"] / table["full"]["probe_s_median"], 3),
        "c_error_change": round(
            table["live"]["c_error_median"] - table["full"]["c_error_median"], 3
        ),
        "kbps_error_change": round(
            table["live"]["kbps_error_median"] - table["full"]["kbps_error_median"], 3
        ),
    }
    return table


if __name__ == "__main__":
    main()
