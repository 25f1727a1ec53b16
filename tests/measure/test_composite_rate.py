"""Rate control on the composite: the CRF search, and the composite it scores."""

import numpy as np
import pytest

from revi import render
from revi.codec.video import Recipe
from revi.measure.rate import CompositeFrames, search_crf


def _falling(threshold: int):
    """A score that passes (100) up to `threshold` and fails (0) above it, counting calls."""
    calls = []

    def score(crf: int) -> tuple[float, float]:
        calls.append(crf)
        return (100.0 if crf <= threshold else 0.0), 1000.0 / (crf + 1)

    return score, calls


@pytest.mark.parametrize("threshold", [0, 5, 17, 23, 24, 30, 50, 51])
@pytest.mark.parametrize("start", [0, 12, 23, 40, 51])
def test_the_search_finds_the_last_passing_crf(threshold, start):
    score, calls = _falling(threshold)
    choice = search_crf(score, 95.0, start, max_encodes=12)
    assert choice.crf == threshold and not choice.hit_limit
    assert choice.encodes == len(set(calls)) <= 12


def test_a_near_start_converges_in_a_few_encodes():
    score, calls = _falling(24)
    assert search_crf(score, 95.0, 23).crf == 24
    assert len(calls) <= 4  # from the last interval's CRF: 23, 25, then 24


def test_an_unreachable_target_reports_its_limit():
    score, _ = _falling(-1)
    choice = search_crf(score, 95.0, 10, max_encodes=12)
    assert choice.hit_limit and choice.crf == 0


def test_composite_quality_falls_with_crf_and_the_exact_layer_is_lossless(_tiny_scene):
    """Client-background on the tiny scene: the client's exact background and one
    character, the server's other character through the codec."""
    chars = [a.id for a in _tiny_scene.spec.assets if a.kind == "character"]
    frames = range(4)
    with render.open(_tiny_scene, (64, 36)) as session:
        reference = [session.render(f).rgb for f in frames]
        client = [session.render(f, visible=["stage", chars[0]]) for f in frames]
        layers = [
            session.render(f, visible=chars[1:], background=None, holdouts=["stage", chars[0]])
            for f in frames
        ]
    server, alphas = [x.rgb for x in layers], [x.mask.astype(np.float32) for x in layers]
    recipe = Recipe(gop=4)
    frames = CompositeFrames(server, client, alphas, reference, 30)
    good, good_kbps = frames.quality(recipe.with_crf(10))
    bad, bad_kbps = frames.quality(recipe.with_crf(45))
    assert good > bad and good_kbps > bad_kbps
    assert good >= 97  # 99.38 at CRF 10, 80.92 at 45 (99.37, 81.04 under GALLIUM_NOSSE=1)


def test_the_target_comes_down_only_where_the_clients_part_cannot_reach_it(_tiny_scene):
    """With the client's exact render the target stands; with a client layer drawn a frame
    late (a stand-in for poses a little off), the composite cannot reach 99 whatever the
    server's CRF, and the target becomes the uncompressed composite's VMAF less a margin."""
    from revi.codec.quality import vmaf
    from revi.measure.rate import CEILING_MARGIN, MIN_HEADROOM, reachable_target
    from revi.render.compose import composite

    chars = [a.id for a in _tiny_scene.spec.assets if a.kind == "character"]
    frames = range(1, 6)
    with render.open(_tiny_scene, (64, 36)) as session:
        reference = [session.render(f).rgb for f in frames]
        layers = [
            session.render(f, visible=chars[1:], background=None, holdouts=["stage", chars[0]])
            for f in frames
        ]
        exact = [session.render(f, visible=["stage", chars[0]]) for f in frames]
        late = [session.render(f - 1, visible=["stage", chars[0]]) for f in frames]
    server, alphas = [x.rgb for x in layers], [x.mask.astype(np.float32) for x in layers]
    assert reachable_target(95.0, CompositeFrames(server, exact, alphas, reference, 30)) == 95.0
    late_frames = CompositeFrames(server, late, alphas, reference, 30)
    # The best the late client allows: the server layer composed uncompressed.
    shown = [composite(s, c, a) for s, c, a in zip(server, late, alphas, strict=True)]
    best = vmaf(shown, reference, 30).mean
    assert best < 99.0  # the client's part alone keeps the composite from the target
    lowered = reachable_target(99.0, late_frames)  # 10.60 (10.96 under GALLIUM_NOSSE=1)
    assert lowered == pytest.approx(best - CEILING_MARGIN)
    # With a floor (the nominal target under a margin), not below it while it can be
    # reached; where it cannot, just under what can.
    floor = best - 1.0
    assert reachable_target(99.0, late_frames, floor) == pytest.approx(floor)
    beyond = reachable_target(99.0, late_frames, floor=best + 1)
    assert beyond == pytest.approx(best - MIN_HEADROOM)
