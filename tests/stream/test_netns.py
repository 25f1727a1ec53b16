"""Network faults between a real `revi serve` and a real `revi play --realtime
--follow-link`, each in its own network namespace (tests/fixtures/netns.py): the link's
bandwidth halved mid-session with tbf, 5% loss (iptables) and 100 ms +- 50 ms jitter
(NFQUEUE). Each fault's late frames, VMAF and recovery time are printed (`pytest -s`);
the bandwidth fault must move work to the client. Skipped, with the reason, where
namespaces or a fault cannot be made."""

from __future__ import annotations

import json
import os
import statistics
from pathlib import Path

import pytest

from revi.scene.scenarios import write_scene
from tests.conftest import STREAM_CLIP
from tests.fixtures import netns

REASON = netns.unavailable()
pytestmark = pytest.mark.skipif(REASON is not None, reason=REASON or "")
# 15 fps (what this CPU makes in real time), 8-frame intervals. (clip seconds, the
# interval the fault begins with): the bandwidth fault needs room for the client to find
# the narrower link and settle (the first link is set after interval 0); loss and jitter
# are judged on the intervals they touch.
RUNS = {"bandwidth-halved": (7.0, 4), "loss-5%": (4.0, 2), "jitter-100ms": (4.0, 2)}


@pytest.fixture(scope="module")
def pair():
    link = netns.NetPair.make(str(os.getpid()))
    yield link
    link.close()


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    made: dict[float, Path] = {}

    def scene(seconds: float) -> Path:
        if seconds not in made:
            update = {"name": "net", "seconds": seconds, "fps": 15, "interval": 8}
            made[seconds] = tmp_path_factory.mktemp("net") / "scene"
            write_scene(STREAM_CLIP.model_copy(update=update), made[seconds], glb=False)
        return made[seconds]

    return scene


@pytest.mark.parametrize("fault", sorted(netns.FAULTS))
def test_a_network_fault_is_measured_and_survived(pair, scenes, tmp_path, fault):
    missing = pair.supports(fault)
    if missing:
        pytest.skip(missing)
    seconds, at = RUNS[fault]
    report = netns.run_fault(pair, scenes(seconds), tmp_path / "play", fault, at)
    print(f"\n{fault}: {json.dumps(report)}")
    assert report["applied_at_interval"] == at
    # Survived: at most a late frame an interval more than before the fault. Each
    # interval's first frame is late anyway (the server's own pause, its probe), and a
    # late frame repeats the last one shown, which holds the VMAF of these short
    # clips near 90.
    late = report["late_by_interval"]
    assert statistics.mean(late[at:]) <= max(late[1:at]) + 1, report
    assert report["vmaf"] >= 85, report
    if fault == "loss-5%":  # the fault was there: packets dropped, TCP sent them again
        assert report["rule_packets"] > 0 and report["tcp_retransmits"] > 0, report
    if fault == "jitter-100ms":  # every packet held, the frames' spacing disturbed
        assert report["rule_packets"] > 0, report
        assert report["jitter_ms"][1] > report["jitter_ms"][0] + 10, report
    if fault == "bandwidth-halved":
        settled = slice(at + 3, None)  # the link measured, the split moved
        kbps, full = report["kbps"], report["full_cloud_kbps"]
        assert statistics.median(kbps[settled]) < netns.LINK_AFTER * full, report
        assert statistics.median(kbps[1:at]) > netns.LINK_AFTER * full, report
        sizes = [len(c) for c in report["client"]]
        assert statistics.median(sizes[settled]) > statistics.median(sizes[:at]), report
        assert report["recovery_s"] is not None and report["recovery_s"] < 3.0, report
