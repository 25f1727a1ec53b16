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
# 7 s at 15 fps (what this CPU makes in real time), 8-frame intervals: room for the
# fault and the recovery after it.
CLIP = STREAM_CLIP.model_copy(update={"name": "net", "seconds": 7.0, "fps": 15, "interval": 8})
FAULT_AT = 4  # the fault begins with this interval (the first link is set after interval 0)


@pytest.fixture(scope="module")
def pair():
    link = netns.NetPair.make(str(os.getpid()))
    yield link
    link.close()


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("net") / "scene"
    write_scene(CLIP, folder, glb=False)
    return folder


@pytest.mark.parametrize("fault", sorted(netns.FAULTS))
def test_a_network_fault_is_measured_and_survived(pair, scene, tmp_path, fault):
    missing = pair.supports(fault)
    if missing:
        pytest.skip(missing)
    report = netns.run_fault(pair, scene, tmp_path / "play", fault, FAULT_AT)
    print(f"\n{fault}: {json.dumps(report)}")
    assert report["applied_at_interval"] == FAULT_AT
    assert report["vmaf"] >= 90, report  # late frames repeat the last one shown
    if fault == "bandwidth-halved":
        settled = slice(FAULT_AT + 3, None)  # the link measured, the split moved
        kbps, full = report["kbps"], report["full_cloud_kbps"]
        assert statistics.median(kbps[settled]) < netns.LINK_AFTER * full, report
        assert statistics.median(kbps[1:FAULT_AT]) > netns.LINK_AFTER * full, report
        sizes = [len(c) for c in report["client"]]
        assert statistics.median(sizes[settled]) > statistics.median(sizes[:FAULT_AT]), report
        assert report["recovery_s"] is not None and report["recovery_s"] < 3.0, report
