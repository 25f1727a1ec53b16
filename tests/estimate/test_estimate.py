import numpy as np
import pytest

from revi.estimate.dataset import Dataset, build_dataset
from revi.estimate.evaluate import evaluate, previous_interval
from revi.estimate.features import PER_FRAME, WINDOW
from revi.estimate.models import Estimator

from ..conftest import write_stream_scene


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    scene = write_stream_scene(tmp_path_factory.mktemp("estimate") / "scene")
    return build_dataset(scene, variants=2, intervals=2, samples=4)


def test_dataset_has_real_targets_and_windowed_features(data, tmp_path):
    assert len(np.unique(data.clips)) == 4 * 2  # every asset, every variant
    assert np.all(data.y > 0)  # measured kbps and render ms
    assert data.X.shape[1] == WINDOW * PER_FRAME
    back = Dataset.load(data.save(tmp_path / "d.npz"))
    np.testing.assert_array_equal(back.X, data.X)
    assert back.interval == data.interval == 8
    assert list(back.clips) == list(data.clips)
    # Nearer assets cost more bits: in each character clip whose camera closes in or
    # backs off (by over 10%), kbps falls as the distance grows (the features' last frame:
    # asset location 4:7, camera location 19:22). Measured on this data: three such clips
    # (16-22% closer over the clip), correlations -0.98 to -0.99.
    last = data.X[:, -PER_FRAME:]
    distance = np.linalg.norm(last[:, 19:22] - last[:, 4:7], axis=1)
    moving = 0
    for clip in np.unique(data.clips[data.assets != "stage"]):
        at = data.clips == clip
        if np.ptp(distance[at]) > 0.1 * distance[at].min():
            moving += 1
            assert np.corrcoef(distance[at], data.y[at, 0])[0, 1] < -0.8, clip
    assert moving >= 2


@pytest.mark.parametrize("kind", ["rf", "svr", "gbm"])
def test_estimators_fit_save_and_predict(data, kind, tmp_path):
    est = Estimator(kind).fit(data.X, data.y)
    again = Estimator.load(est.save(tmp_path / "e.pkl"))
    np.testing.assert_allclose(again.predict(data.X), est.predict(data.X))
    assert est.predict(data.X).shape == data.y.shape
    report = evaluate(est, data)
    assert report["samples"] > 0
    for name in ("estimator", "previous_interval"):
        assert set(report[name]) == {"kbps", "c_ms"}
        assert all(np.isfinite(v["mae"]) for v in report[name].values())


def test_previous_interval_looks_one_interval_back(data):
    prev = previous_interval(data)
    has = ~np.isnan(prev[:, 0])
    assert has.any() and not has.all()
    i = int(np.flatnonzero(has)[0])
    j = int(np.flatnonzero((data.clips == data.clips[i]) & (data.frames == data.frames[i] - 8))[0])
    np.testing.assert_array_equal(prev[i], data.y[j])


def test_a_file_that_is_not_a_dataset_is_refused(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"nope")
    with pytest.raises(ValueError, match="not an estimator dataset"):
        Dataset.load(bad)


def test_the_server_takes_its_estimates_from_a_trained_estimator(data, tmp_path):
    from revi.compaction.codebook import fit_codebook
    from revi.scene.host import SceneHost
    from revi.stream.session import ServerSession, StreamOptions

    path = Estimator("rf").fit(data.X, data.y).save(tmp_path / "rf.pkl")
    scene = write_stream_scene(tmp_path / "scene")
    session = ServerSession(
        SceneHost.load(scene, fit_codebook),
        "t",
        "client-foreground",
        StreamOptions(crf=30, estimator=str(path)),
    )
    try:
        m = session.make_manifest(1)
    finally:
        session.close()
    assert m.estimator == "rf" and session.probe.c_ms == {}  # no alone renders
    assert all(a.c > 0 and a.b_vid > 0 for a in m.assets)


def test_the_compiled_forest_predicts_what_scikit_learn_does(data):
    est = Estimator("rf").fit(data.X, data.y)
    rng = np.random.default_rng(1)
    X = np.concatenate([data.X, data.X + rng.normal(0, 0.3, data.X.shape)])
    sklearn = np.stack([np.exp(m.predict(X)) for m in est.models_], axis=1)
    np.testing.assert_allclose(est.predict(X), sklearn, rtol=1e-12)
