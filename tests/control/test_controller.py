"""The controller alone, and the live client and the simulator deciding alike on it."""

import pytest

from revi import render
from revi.control.controller import Controller
from revi.control.split import AssetEstimate
from revi.experiments.simulate import simulate, synthetic_trace
from revi.stream.client import ClientPipeline, FrameRecord, PlayOptions
from revi.stream.manifest import (
    Accepted,
    AssetInfo,
    AssetOffer,
    Manifest,
    VideoRepresentation,
    Welcome,
)


def _estimates(costs):
    return [AssetEstimate(f"a{i}", float(i), c, 100.0, 1.0) for i, c in enumerate(costs)]


def test_theta_follows_aimd_and_the_split_follows_theta():
    control = Controller("nearest-first", 0.5, adapt=False)
    assert control.decide(_estimates([0.25, 0.25, 0.1])).k == 2
    control.observe(0.3, 0.5)  # under target: + alpha
    assert control.theta == pytest.approx(0.6)
    assert control.decide(_estimates([0.25, 0.25, 0.1])).k == 3
    control.observe(0.9, 0.5)  # the moving average (0.6) is over: * beta
    assert control.theta == pytest.approx(0.54)


def test_the_adapter_scales_estimates_by_what_the_client_measured():
    control = Controller("nearest-first", 0.5)
    for _ in range(30):  # the device is twice as slow as the estimates say
        control.observe(0.5, 0.5, predicted_c=0.2, measured_c=0.4)
    assert control.adapter.factor == pytest.approx(2.0, rel=1e-3)
    unadapted = Controller("nearest-first", control.theta, adapt=False)
    estimates = _estimates([control.theta / 12] * 8)  # all 8 fit, but not at twice the cost
    assert control.decide(estimates).k < unadapted.decide(estimates).k


def test_the_dual_budgets_kbps():
    control = Controller("nearest-first", 0.5, budget="kbps")
    split = control.decide(_estimates([0.1, 0.1, 0.1]), full_cloud_kbps=300.0)
    assert split.predicted_kbps <= 150.0 and split.k == 2


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"tracker": "median"}, "tracker must be one of"),
        ({"budget": "joules"}, "budget must be one of"),
        ({"order": "left-first"}, "order must be one of"),
        ({"budget": "kbps", "dither": True}, "time budget only"),
    ],
)
def test_unknown_names_are_errors(kwargs, message):
    args = {"order": "nearest-first", "theta0": 0.5, **kwargs}
    with pytest.raises(ValueError, match=message):
        Controller(**args)


def test_an_unknown_tracker_is_an_error_in_the_simulator_too():
    with pytest.raises(ValueError, match="tracker must be one of"):
        simulate(synthetic_trace(0, clips=1, intervals=2), "revi-norf", 0.5, tracker="median")


VIDEO = VideoRepresentation(
    codec="libx265", width=64, height=36, fps=30, preset="ultrafast", crf=20, gop=1, target_vmaf=95
)


@pytest.mark.parametrize("ceiling", [False, True])
def test_the_live_client_decides_what_the_simulator_replays(tiny_scene, ceiling):
    """The same manifests (a trace's previous-interval measurements) and the same
    measured client times in: the client's pipeline and the simulator pick the same k
    in every interval, resource adapter included. (The traces hold prefix splits, the
    paper's family: the client picks among them too when the mask is the coded one.)"""
    trace = synthetic_trace(seed=1, clips=1, intervals=12, characters=5)
    simulated = simulate(trace, "revi-norf", 0.4, "nearest-first", adapt=True, ceiling=ceiling)
    assets, splits = trace.index()
    (clip,) = trace.clips()
    ids = [r.asset for r in assets[(clip, 0)]]
    welcome = Welcome(
        session="t",
        scene="synthetic",
        scene_hash="-",
        frames=tiny_scene.frames,
        fps=30,
        width=tiny_scene.spec.width,
        height=tiny_scene.spec.height,
        interval=1,
        video=VIDEO,
        assets=[AssetInfo(id=a, kind="character", dims=0) for a in ids],
        lights=[],
        mode="client-foreground",
        mask="video",
    )
    options = PlayOptions("client-foreground", 0.4, ceiling=ceiling)
    video = VIDEO
    previous = None
    with render.open(tiny_scene) as renderer:
        pipe = ClientPipeline(welcome, tiny_scene, options, renderer)
        for t, interval in enumerate(trace.intervals(clip)):
            rows = assets[(clip, interval)]
            priced = {r.asset: r for r in (previous or rows)}
            offers = [
                AssetOffer(
                    id=r.asset,
                    kind=r.kind,
                    distance=r.distance,
                    order=0,
                    b_vid=priced[r.asset].kbps_alone,
                    b_enc=r.kbps_weights,
                    c=priced[r.asset].c_alone,
                    c_ms=priced[r.asset].c_alone,
                    box=(0, 0, 1, 1),
                    d=0,
                    d_max=0,
                )
                for r in rows
            ]
            m = Manifest(
                session="t",
                interval=t,
                frame_start=t,
                frame_end=t + 1,
                fps=30,
                video=video,
                assets=offers,
                full_cloud_kbps=1.0,
                full_render_ms=1.0,
                estimator="previous-interval",
                refresh=1,
            )
            request = pipe.on_manifest(m)
            k = len(request.client)
            assert k == simulated.steps[t].k, t
            pipe.on_accepted(
                Accepted(
                    interval=t,
                    client=request.client,
                    server=request.server,
                    d={},
                    kept=False,
                    crf=20,
                )
            )
            measured = splits[(clip, interval, "nearest-first", k)].client_c
            pipe.frames.append(FrameRecord(t, t, {}, measured, 0.0, tuple(request.client)))
            pipe.on_interval_end()
            assert pipe.control.theta == pytest.approx(simulated.steps[t].theta, abs=1e-12)
            previous = rows
    assert len({s.k for s in simulated.steps}) > 1  # the decisions moved: a real test


def test_the_ceiling_keeps_theta_at_the_target():
    """Under the target theta stays at it; over, it falls as the paper's AIMD does."""
    control = Controller("nearest-first", 0.5, adapt=False, ceiling=True)
    for _ in range(3):
        control.observe(0.3, 0.5)
    assert control.theta == pytest.approx(0.5)
    control.observe(2.0, 0.5)  # the moving average (0.725) is over
    assert control.theta == pytest.approx(0.45)
    assert Controller("nearest-first", 0.5, adapt=False).observe(0.3, 0.5) == pytest.approx(0.6)


def test_an_interval_with_nothing_drawn_stays_out_of_the_tracker():
    control = Controller("nearest-first", 0.3, adapt=False)
    control.observe(0.0, 0.5)  # nothing drawn: theta grows, the tracker learns nothing
    assert control.theta == pytest.approx(0.4) and control.track.value == 0.0
    control.observe(0.6, 0.5)  # the first real measurement is the whole average
    assert control.track.value == pytest.approx(0.6) and control.theta == pytest.approx(0.36)


def test_an_interval_on_the_last_decisions_split_steps_theta_no_further():
    """A live client decides only when a manifest comes; the intervals between stream on
    its split: they feed the tracker and the adapter, and theta waits for the next
    decision (stepping it again for the same split's overshoot cut 0.5 to 0.365)."""
    control = Controller("farthest-first", 0.5, ceiling=True)
    control.observe(0.54, 0.5, 0.5, 0.54)
    assert control.theta == pytest.approx(0.45)
    factor = control.adapter.factor
    for _ in range(2):
        control.observe(0.54, 0.5, 0.5, 0.54, decided=False)
    assert control.theta == pytest.approx(0.45) and control.adapter.factor > factor
    assert control.track.value == pytest.approx(0.54)
    control.observe(0.3, 0.5, 0.4, 0.3)  # decided: the average of four (0.48) is under
    assert control.theta == pytest.approx(0.5)


def test_any_set_needs_a_time_budget():
    with pytest.raises(ValueError, match="time budget only"):
        Controller("nearest-first", 0.5, budget="kbps", sets="any")
    with pytest.raises(ValueError, match="sets must be one of"):
        Controller("nearest-first", 0.5, sets="some")
    control = Controller("nearest-first", 0.4, adapt=False, sets="any")
    split = control.decide(_estimates([0.4, 0.2, 0.15]))
    assert set(split.client_ids) == {"a1", "a2"}  # the prefix rule would take a0 alone


def test_client_background_keeps_the_background_while_it_fits_the_target():
    room = AssetEstimate("room", 9.0, 0.42, 2000.0, 0.0, background=True)
    chars = [AssetEstimate("a", 1.0, 0.05, 100.0, 2.0)]
    control = Controller("farthest-first", 0.5, adapt=False, ceiling=True, sets="any")
    control.observe(0.6, 0.5)  # over: theta 0.45
    control.observe(0.6, 0.5)  # over: theta 0.405, under the background's 0.42
    assert control.theta < 0.42
    assert control.decide([room, *chars]).client_ids == ("room",)
    paper = Controller("farthest-first", 0.405, adapt=False, sets="any")
    assert paper.decide([room, *chars]).k == 0  # without the ceiling: nothing fits
    near = AssetEstimate("room", 9.0, 0.55, 2000.0, 0.0, background=True)
    assert control.decide([near, *chars]).client_ids == ("room",)  # within 0.5 / 0.9
    too_dear = AssetEstimate("room", 9.0, 0.6, 2000.0, 0.0, background=True)
    assert control.decide([too_dear, *chars]).k == 0  # over the target itself
