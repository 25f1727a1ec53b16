"""The live probe (`revi.stream.rolling`): a few renders an interval, every asset priced,
the book refreshed in turn. Cheapness is counted in renders, not timed."""

from __future__ import annotations

import pytest

from revi import render
from revi.measure.split import calibration_sets
from revi.stream.probe import LIVE_PROBE_FRAMES, probe, probe_frames
from revi.stream.rolling import KBPS_FRAMES, STEPS, TIMED_FRAMES, box_pixels


class CountingRenderer:
    """The real render session, counting the frames it draws."""

    def __init__(self, session):
        self.session, self.renders = session, 0

    def render(self, *args, **kwargs):
        self.renders += 1
        return self.session.render(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self.session, name)


@pytest.fixture(scope="module")
def renderer(stream_host):
    with render.open(stream_host.scene) as session:
        yield CountingRenderer(session)


@pytest.fixture(scope="module")
def recipe(stream_host):
    from revi.codec.video import Recipe

    return Recipe(crf=28, gop=stream_host.scene.spec.interval)


def test_a_live_probe_prices_every_asset_in_a_few_renders(stream_host, renderer, recipe):
    host, n = stream_host, len(stream_host.ids)
    first = probe_frames(*host.intervals()[0])
    renderer.renders = 0
    seeded = probe(renderer, host, first, recipe, "live")
    full_renders = renderer.renders
    assert seeded.book is not None and len(seeded.book.saved) == n

    frames = probe_frames(*host.intervals()[1], LIVE_PROBE_FRAMES)
    renderer.renders = 0
    live = probe(renderer, host, frames, recipe, "live", book=seeded.book)
    # The whole scene, the layer without the chain's first asset, and per refreshed slot
    # its client set and at most two server sets.
    most = LIVE_PROBE_FRAMES + KBPS_FRAMES + STEPS * (TIMED_FRAMES + 2 * KBPS_FRAMES)
    assert renderer.renders <= most
    assert renderer.renders < full_renders / 2
    assert set(live.c_ms) == set(live.kbps_at_crf) == set(host.ids)
    assert min(live.c_ms.values()) >= 0 and min(live.kbps_at_crf.values()) >= 0
    # Normalised as the full probe is: the whole scene costs the client its full render,
    # at the seeding probe's scale (a live probe, timed beside the frames, measures ratios).
    assert sum(live.c_ms.values()) == pytest.approx(live.full_ms)
    assert live.full_ms == seeded.full_ms == seeded.book.full_ms == live.book.full_ms
    assert live.book.turn == STEPS % (n + len(calibration_sets(host, host.ids)))


def test_the_book_goes_round_every_slot(stream_host, renderer, recipe):
    """Refreshed in turn, every slot's timed set is replaced within one round."""
    host = stream_host
    book = probe(renderer, host, probe_frames(0, host.scene.spec.interval), recipe, "live").book
    slots = len(book.points)
    before = dict(book.points)
    frames = probe_frames(*host.intervals()[1], LIVE_PROBE_FRAMES)
    for _ in range(-(-slots // STEPS)):
        book = probe(renderer, host, frames, recipe, "live", book=book).book
    assert all(book.points[s] is not before[s] for s in before)


def test_box_pixels_is_the_union_of_the_screen_boxes(stream_host):
    host = stream_host
    w, h = host.scene.size
    everything = box_pixels(host, host.ids, [0])
    assert 0 < everything <= w * h
    one = next(a for a in host.ids if host.state.assets[a].in_view[0])
    assert box_pixels(host, [one], [0]) <= everything


def test_a_live_probe_poses_a_frame_once_for_all_its_server_sets(
    stream_host, renderer, recipe, monkeypatch
):
    """The whole scene and the anchors' layers are drawn frame by frame, so they share
    each frame's poses (set by set, every render posed every asset again: a fifth of
    the probe's time on the demo scene)."""
    host = stream_host
    seeded = probe(renderer, host, probe_frames(*host.intervals()[0]), recipe, "live")
    frames = probe_frames(*host.intervals()[1], LIVE_PROBE_FRAMES)
    posed = []
    for a in host.ids:
        asset = host.scene.assets[a]
        monkeypatch.setattr(
            asset, "pose", lambda w, a=a, pose=asset.pose: posed.append(a) or pose(w)
        )
    probe(renderer, host, frames, recipe, "live", book=seeded.book)
    dynamic = [a for a in host.ids if host.scene.assets[a].layout.dims]
    # Each frame's scene poses once, and the timed client set's decoded poses.
    assert 0 < len(posed) <= (LIVE_PROBE_FRAMES + STEPS * TIMED_FRAMES) * len(dynamic)
