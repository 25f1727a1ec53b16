import numpy as np

from revi.control import AssetEstimate
from revi.control.extras import Dither, occlusion_aware_split
from revi.experiments.simulate import simulate, synthetic_trace


def _row(n=6):
    return [AssetEstimate(f"a{i}", 1.0 + i, 0.15, 800.0, 20.0) for i in range(n)]


def test_dither_meets_a_target_between_splits_on_average():
    es, theta = _row(), 0.4  # splits give 0.3 or 0.45: neither is 0.4
    d = Dither()
    times = [d.choose(es, theta, "nearest-first").predicted_c for _ in range(60)]
    assert set(np.round(times, 6)) == {0.3, 0.45}
    assert abs(np.mean(times) - theta) < 0.01


def test_dither_in_the_simulator_meets_the_target_closer_on_average_under_the_ceiling():
    """With theta held under the target (the ceiling), water-filling alone stays under it
    (mean 0.479 against 0.5 on this trace) where dithering meets it (0.497), and so saves
    more bits (0.409 against 0.392). Without the ceiling AIMD meets the mean by itself, and
    dithering did not track closer: tracking error 0.096 against 0.087 here."""
    trace = synthetic_trace(seed=2, clips=2, intervals=24, characters=6)
    plain = simulate(trace, "revi-norf", 0.5, ceiling=True)
    dithered = simulate(trace, "revi-norf", 0.5, dither=True, ceiling=True)
    assert abs(dithered.mean_client_c - 0.5) < 0.5 * abs(plain.mean_client_c - 0.5)
    assert dithered.bitrate_saving > plain.bitrate_saving


def test_occlusion_aware_takes_a_far_asset_that_overlaps_nothing():
    es = [
        AssetEstimate("near", 1.0, 0.5, 500.0, 10.0),
        AssetEstimate("mid", 2.0, 0.2, 900.0, 10.0),
        AssetEstimate("far", 3.0, 0.2, 700.0, 10.0),
    ]
    boxes = {"near": (0, 0, 10, 10), "mid": (50, 0, 60, 10), "far": (100, 0, 110, 10)}
    r = occlusion_aware_split(es, boxes, 0.45, "nearest-first")
    assert set(r.client_ids) == {"mid", "far"}  # prefixes could only take nothing
    assert r.prefix_kbps == 2100.0 and r.predicted_kbps == 520.0
    assert r.saving_over_prefixes > 0.7 and r.exact
    overlapping = {k: (0, 0, 10, 10) for k in boxes}
    r2 = occlusion_aware_split(es, overlapping, 0.45, "nearest-first")
    assert r2.client_ids == () and r2.saving_over_prefixes == 0.0  # back to prefixes
