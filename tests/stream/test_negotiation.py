"""The pure half of a session: manifests from state and prices, requests checked. No
renderer and no encoder run here."""

import pytest

from revi.stream.manifest import Request, VideoRepresentation
from revi.stream.negotiation import Estimates, RequestError, build_manifest, validate_request

VIDEO = VideoRepresentation(
    codec="libx265", width=96, height=54, fps=30, preset="ultrafast", crf=28, gop=8, target_vmaf=95
)


@pytest.fixture()
def priced(stream_host):
    ids = stream_host.ids
    return Estimates(
        c_ms={a: 2.0 + i for i, a in enumerate(ids)},
        b_vid={a: 100.0 * (i + 1) for i, a in enumerate(ids)},
        full_ms=10.0,
        full_kbps=700.0,
        source="previous-interval",
    )


def test_the_manifest_carries_state_and_prices(stream_host, priced):
    m = build_manifest("s", 1, stream_host, priced, VIDEO, refresh=1)
    assert (m.interval, m.frame_start, m.frame_end) == (1, 8, 16)
    frames = stream_host.interval_frames(1)
    by_distance = sorted(m.assets, key=lambda a: (a.distance, a.id))
    assert [a.order for a in by_distance] == list(range(len(m.assets)))
    for a in m.assets:
        track = stream_host.state.assets[a.id]
        assert a.distance == pytest.approx(track.distance[frames].mean())
        assert a.box == track.box_over(frames)
        assert a.c == pytest.approx(priced.c_ms[a.id] / 10.0) and a.b_vid == priced.b_vid[a.id]
        cb = stream_host.codebooks.get(a.id)
        assert (a.d, a.b_enc > 0) == ((cb.d, True) if cb else (0, False))
    assert (m.full_cloud_kbps, m.full_render_ms, m.estimator) == (700.0, 10.0, "previous-interval")


def _request(m, client, server=None, **kw):
    ids = [a.id for a in m.assets]
    server = [a for a in ids if a not in client] if server is None else server
    return Request(
        interval=kw.pop("interval", m.interval),
        client=client,
        server=server,
        order="nearest-first",
        **kw,
    )


def test_a_valid_request_becomes_the_split(stream_host, priced):
    m = build_manifest("s", 0, stream_host, priced, VIDEO, refresh=1)
    hero = next(a for a in m.assets if a.d_max)
    split = validate_request(m, _request(m, [hero.id], d={hero.id: 2}))
    assert split.client == (hero.id,) and hero.id not in split.server
    assert split.d == {hero.id: 2}
    assert validate_request(m, _request(m, [hero.id])).d == {hero.id: hero.d}


def test_requests_that_do_not_fit_are_named(stream_host, priced):
    m = build_manifest("s", 0, stream_host, priced, VIDEO, refresh=1)
    hero = next(a.id for a in m.assets if a.d_max)
    cases = [
        (None, _request(m, [hero]), "wrong-interval"),
        (m, _request(m, [hero], interval=3), "wrong-interval"),
        (m, _request(m, ["nobody"]), "unknown-asset"),
        (m, _request(m, [hero], server=[]), "bad-split"),
        (m, _request(m, [hero, hero]), "bad-split"),
        (m, _request(m, [hero], d={hero: 10_000}), "bad-d"),
        (m, _request(m, [], d={hero: 2}), "bad-d"),
    ]
    for manifest, request, code in cases:
        with pytest.raises(RequestError) as err:
            validate_request(manifest, request)
        assert err.value.code == code, request


def test_a_huge_repeated_request_is_refused_before_it_is_counted(stream_host, priced):
    """150,000 copies of one name: refused by their number alone (the check was
    quadratic, then linear but 674 ms of the event loop: counting and sorting); a few
    repeats are still counted and named."""
    m = build_manifest("s", 0, stream_host, priced, VIDEO, refresh=1)
    hero = next(a.id for a in m.assets if a.d_max)
    with pytest.raises(RequestError, match="names 150003 assets; the manifest offers 4") as err:
        validate_request(m, _request(m, [hero] * 150_000))
    assert err.value.code == "bad-split"
    with pytest.raises(RequestError, match=rf"repeated \['{hero}'\]"):
        validate_request(m, _request(m, [hero] * 2))


def test_errors_quote_a_few_short_peer_names_only(stream_host, priced):
    """A megabyte name, or thousands of U+0085 names, come back as a few dozen characters
    each (they came back whole, 2.5x larger as JSON escapes)."""
    m = build_manifest("s", 0, stream_host, priced, VIDEO, refresh=1)
    hero = next(a.id for a in m.assets if a.d_max)
    for names in (["x" * (1 << 20)], ["\u0085" * 50 + str(i) for i in range(5000)]):
        with pytest.raises(RequestError) as err:
            validate_request(m, _request(m, [hero, *names]))
        assert err.value.code in ("unknown-asset", "bad-split") and len(str(err.value)) < 450
    assert "(1,048,576 characters)" in str(
        pytest.raises(RequestError, validate_request, m, _request(m, ["y" * (1 << 20)])).value
    )


def test_a_d_for_a_static_asset_is_refused(stream_host, priced):
    m = build_manifest("s", 0, stream_host, priced, VIDEO, refresh=1)
    static = next(a.id for a in m.assets if not a.d_max)
    with pytest.raises(RequestError, match="is static: it takes no d") as err:
        validate_request(m, _request(m, [static], d={static: 3}))
    assert err.value.code == "bad-d"
