import json
import subprocess
import sys

import numpy as np
import pytest

from revi.estimate.features import PER_FRAME, WINDOW
from revi.estimate.models import Estimator
from revi.experiments.simulate import simulate
from revi.profile.run import plan, profile, shard_path
from revi.profile.trace import Trace
from revi.scene.scenarios import write_scene

from ..conftest import TINY_CLIP


@pytest.fixture(scope="module")
def tiny_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("profile") / "tiny"
    # Two intervals of the clip's 8 frames.
    write_scene(TINY_CLIP.model_copy(update={"interval": 4}), folder, glb=False)
    return folder


def test_an_interrupted_profile_resumes_and_gives_a_complete_trace(tiny_dir, tmp_path):
    shards = plan(tiny_dir)
    assert [s.name for s in shards] == ["tiny/0000", "tiny/0001"]  # a shard per interval
    first = profile(tiny_dir, tmp_path, limit=1, progress=False)  # "interrupted"
    assert first == {"shards": 2, "measured": 1, "skipped": 0, "complete": False}
    assert not (tmp_path / "splits.csv").exists()
    stamp = shard_path(tmp_path, shards[0]).stat().st_mtime_ns
    second = profile(tiny_dir, tmp_path, progress=False)
    assert second == {"shards": 2, "measured": 1, "skipped": 1, "complete": True}
    assert stamp == shard_path(tmp_path, shards[0]).stat().st_mtime_ns

    trace = Trace.load(tmp_path)
    # Per interval: 3 assets, and 2 orders x k = 0..3.
    assert len(trace.assets) == 2 * 3 and len(trace.splits) == 2 * 8
    rows = {(r.order, r.k): r for r in trace.splits if r.interval == 0}
    for order in ("nearest-first", "farthest-first"):
        assert rows[(order, 0)].client_c == 0 and rows[(order, 0)].weights_kbps == 0
        everything = rows[(order, 3)]
        assert everything.server_kbps == 0 and everything.client_c > 0
    # The full render at k = 0 is the reference itself, through the recipe: 95.53 (95.06
    # under GALLIUM_NOSSE=1), at least the CRF search's target. Every split's search aims at
    # 95 too, less where the client's decoded poses cost quality (at most 3 under the
    # uncompressed composite, which scored 99.11 or more): 95.03 the least (95.06).
    assert rows[("nearest-first", 0)].composite_vmaf >= 95
    assert all(r.composite_vmaf >= 90 for r in trace.splits)
    background = next(r for r in trace.assets if r.kind == "background")
    assert background.kbps_weights == 0 and background.c_alone > 0
    # The simulator runs on the measured trace.
    # An estimator's predictions fill c_pred and kbps_pred (no shard is measured again).
    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, WINDOW * PER_FRAME))
    est = Estimator("rf").fit(X, np.exp(rng.normal(size=(40, 2))))
    again = profile(tiny_dir, tmp_path, progress=False, estimator=est.save(tmp_path / "e.pkl"))
    assert again["measured"] == 0
    trace = Trace.load(tmp_path)
    assert all(r.c_pred > 0 and r.kbps_pred > 0 for r in trace.assets)
    assert simulate(trace, "revi-rf", 0.5).steps
    oracle = simulate(trace, "oracle", 0.5)
    assert len(oracle.steps) == 2 and oracle.mean_client_c <= 0.5  # meets it per interval
    for policy in ("revi-norf", "fixed-k"):
        assert len(simulate(trace, policy, 0.5).steps) == 2


def test_profile_refuses_a_folder_without_scenes(tmp_path):
    with pytest.raises(ValueError, match="neither a scene folder"):
        profile(tmp_path, tmp_path / "out", progress=False)


def test_ray_and_local_give_the_same_trace(tiny_dir, tmp_path):
    """Everything but the measured render times agrees (Ray on 2 local CPUs). Ray runs
    in a process of its own, as a user's `revi profile` does: it forks with Python code
    run before exec, and a fork from a process whose renderer threads hold a lock (an
    xdist worker's, after other tests) hung on it."""
    local = profile(tiny_dir, tmp_path / "local", progress=False)
    cli = [sys.executable, "-m", "revi.cli", "profile", str(tiny_dir), "--json"]
    ray = ["--out", str(tmp_path / "ray"), "--executor", "ray", "--workers", "2"]
    done = subprocess.run([*cli, *ray], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    ray_run = json.loads(done.stdout)
    assert local["complete"] and ray_run["complete"]
    a, b = Trace.load(tmp_path / "local"), Trace.load(tmp_path / "ray")
    key = lambda r: (r.interval, r.order, r.k)  # noqa: E731
    for x, y in zip(sorted(a.splits, key=key), sorted(b.splits, key=key), strict=True):
        assert (x.order, x.k, x.server_kbps, x.weights_kbps, x.full_cloud_kbps) == (
            y.order,
            y.k,
            y.server_kbps,
            y.weights_kbps,
            y.full_cloud_kbps,
        )
        assert x.composite_vmaf == pytest.approx(y.composite_vmaf, abs=1e-6)
    for x, y in zip(a.assets, b.assets, strict=True):
        assert (x.asset, x.kbps_alone, x.kbps_weights, x.distance) == (
            y.asset,
            y.kbps_alone,
            y.kbps_weights,
            y.distance,
        )


def test_a_shard_scores_its_splits_as_rendering_them_directly_does(tiny_dir):
    """The composed images are the direct renders' pixel for pixel (the client's view
    drawn with the decoded poses' shadows, its static assets too), so each split's costs
    and quality are the direct renders' exactly, on any CPU: the full render (k = 0) and
    one split per order and mode, the profiler's recipe, each CRF search started where
    the shard's starts (the full render's visually-lossless CRF, then the previous
    split's CRF)."""
    from revi import render
    from revi.codec.quality import VMAF_TARGET
    from revi.compaction.codebook import fit_codebook
    from revi.measure.layers import render_frames
    from revi.measure.rate import visually_lossless
    from revi.measure.split import measure_split
    from revi.profile.measure import Shard, measure, prefix_views, profile_recipe
    from revi.scene.host import SceneHost

    result = measure(Shard(str(tiny_dir), "tiny", 0))
    host = SceneHost.load(tiny_dir, fit_codebook)
    with render.open(host.scene) as session:
        frames = host.interval_frames(0)
        fps, recipe = host.scene.fps, profile_recipe(host)
        reference = render_frames(session, frames).rgb
        views = prefix_views(host, frames)
        rows = {(r.order, r.k): r for r in result.splits}

        def scored(key, start_crf):
            direct = measure_split(
                session, frames, views[key], reference, fps, recipe, host=host, start_crf=start_crf
            )
            row = rows[key]
            # Exact: before the shard drew the client's stage again (it reused the exact
            # view's, shadowed by the exact poses), ("farthest-first", 1) scored 96.905
            # composed and 96.397 direct on an AMD EPYC (AVX2), 96.999 and 96.483 under
            # GALLIUM_NOSSE=1 (lavapipe's other code generation); now equal under both.
            assert (row.server_kbps, row.composite_vmaf) == (
                direct.server_kbps,
                direct.composite_vmaf,
            ), key
            return direct.crf

        full_crf = scored(
            ("nearest-first", 0), visually_lossless(reference, fps, VMAF_TARGET, recipe).crf
        )
        for order, ks in (("nearest-first", (1,)), ("farthest-first", (1, 2))):
            crf = full_crf
            for k in ks:
                crf = scored((order, k), crf)
