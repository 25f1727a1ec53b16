"""The browser client's JavaScript under `node --test`, against vectors the Python
encoders write here (so they never go stale): the exact map's and the pose stream's
decoders, the state stream's (camera, lights), the codebook that turns latents into an
asset's weights, the chunks they arrive in, the H.264 access units' keyframes and codec
string, and the page's decision loop against the Python Controller's on one trace."""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from revi.codec.mask import MapState, encode_shown
from revi.codec.weights import FrameDecoder, FrameEncoder
from revi.control import Controller
from revi.control.split import MODE_ORDER, AssetEstimate, set_time

NODE = shutil.which("node")
HERE = Path(__file__).parent


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


def _stream(name: str, maps: list[np.ndarray]) -> dict:
    """One map stream as the server codes it: its packets, and each map's h*w bytes."""
    state = MapState()
    frames = list(range(10, 10 + len(maps)))
    packets = [encode_shown(m, f, state) for f, m in zip(frames, maps, strict=True)]
    h, w = maps[0].shape
    return {
        "name": name,
        "height": h,
        "width": w,
        "frames": frames,
        "packets": [_b64(p) for p in packets],
        "maps": [_b64(m.astype(np.uint8).tobytes()) for m in maps],
    }


def _blobs(frame: int, shape=(36, 64)) -> np.ndarray:
    """Two discs and a box moving their own ways, as characters do."""
    y, x = np.mgrid[: shape[0], : shape[1]]
    a = (y - 18) ** 2 + (x - 12 - frame) ** 2 < 64
    b = (y - 10 - frame // 2) ** 2 + (x - 45) ** 2 < 30
    box = (abs(y - 28) < 5) & (abs(x - 40 + 2 * frame) < 7)
    return a | b | box


def pose_vectors() -> dict:
    """Three assets' latents over 14 frames as the server's pose stream codes them: smooth
    motion (delta, linear), a jump (intra), an asset leaving and coming back, a latent
    count that changes, and values far out (long exp-Golomb codes); what the Python
    decoder gives back is what the browser's must."""
    rng = np.random.default_rng(11)
    steps = {0: 0.01, 3: 0.05, 7: 0.002}
    t = np.arange(14)[:, None]
    tracks = {
        0: np.sin(0.3 * t + np.arange(12)) * 2.0,
        3: np.cumsum(rng.normal(0, 0.2, (14, 5)), axis=0),
        7: rng.normal(0, 1.0, (14, 30)) * np.where(t == 6, 400.0, 1.0),
    }
    encoder, decoder = FrameEncoder(steps), FrameDecoder(steps)
    packets, latents = [], []
    for f in range(14):
        frame = {i: y[f] for i, y in tracks.items() if not (i == 3 and 4 <= f < 7)}
        if f >= 10:
            frame[0] = frame[0][:8]  # fewer latents: its d changed
        packet = encoder.encode(frame)
        packets.append(_b64(packet))
        got = decoder.decode(packet, f)
        latents.append({str(i): got[i].tolist() for i in sorted(got)})
    return {"steps": {str(i): s for i, s in steps.items()}, "packets": packets, "latents": latents}


def wire_vectors() -> dict:
    """Chunks of every type as the server packs them, and an END chunk's times."""
    from revi.stream.wire import Chunk, ChunkType, ServerTimes

    chunks = [Chunk(kind, 3 * kind, 1000 + kind, bytes(range(kind * 5))) for kind in ChunkType]
    times = ServerTimes(0.5, 12.25, 15.0, 15.5)
    return {
        "chunks": [
            {
                "type": int(c.type),
                "stream": c.stream,
                "frame": c.frame,
                "payload": _b64(c.payload),
                "message": _b64(c.pack()),
            }
            for c in chunks
        ],
        "end": _b64(Chunk(ChunkType.END, 0, 7, times.pack()).pack()),
        "times": [0.5, 12.25, 15.0, 15.5],  # float32 exactly
    }


def state_vectors() -> dict:
    """Ten frames of an orbiting camera and two moving lights as the STATE stream codes
    them (per-stream packets: intra, then deltas), and the vectors the Python decoder
    gives back."""
    from revi.codec.state import state_vector
    from revi.codec.streams import StateDecoder, StateEncoder
    from revi.scene.transforms import trs_matrices

    encoder, decoder = StateEncoder(), StateDecoder()
    packets, states = [], []
    for f in range(10):
        a = 0.05 * f
        q = np.array([0.0, np.sin(a / 2), 0.0, np.cos(a / 2)])
        camera = trs_matrices(np.array([4 * np.sin(a), 1.6, 4 * np.cos(a)]), q, np.ones(3))
        lights = [np.array([1.0, 3.0 - 0.1 * f, 0.5, 40.0]), np.array([-2.0, 2.5, f, 10.0])]
        packet = encoder.encode(state_vector(camera, lights), 100 + f)
        packets.append(_b64(packet))
        states.append(decoder.decode(packet, 100 + f).tolist())
    return {"lights": 2, "first_frame": 100, "packets": packets, "states": states}


def codebook_vectors() -> dict:
    """A PCA codebook of 40 weights fitted on correlated motion, as a MODEL chunk carries
    it (scikit-learn's components Fortran-ordered in it), and the weights the Python
    codebook gives for a few latents."""
    import io

    from revi.compaction.codebook import Codebook
    from revi.compaction.models import PCA

    rng = np.random.default_rng(3)
    W = rng.normal(size=(200, 6)) @ rng.normal(size=(6, 40)) + rng.normal(0, 0.01, (200, 40))
    book = Codebook(PCA(d_max=12).fit(W), step=0.004, d=6)
    latents = [book.model.encode(W[f : f + 1], d)[0] for f, d in ((0, 6), (5, 12), (9, 3))]
    deflated = io.BytesIO()
    np.savez_compressed(deflated, model=np.zeros(3, np.uint8))
    return {
        "codebook": _b64(book.to_bytes()),
        "dims": 40,
        "d": 6,
        "step": 0.004,
        "latents": [y.tolist() for y in latents],
        "weights": [book.weights(y)[0].tolist() for y in latents],
        "deflated": _b64(deflated.getvalue()),
    }


def vectors() -> dict:
    rng = np.random.default_rng(5)
    moving = [_blobs(f) for f in range(10)]
    moving[6] = np.zeros_like(moving[6])  # nothing set: a header alone, then on again
    noise = [rng.random((9, 100)) < p for p in (0.5, 0.05, 0.95)]  # odd sizes, every bit
    return {"streams": [_stream("moving", moving), _stream("noise", noise)]}


def video_vectors() -> dict:
    """Eight frames of the server's H.264 (libx264, the low-latency recipe, a keyframe
    every 4), each access unit with whether x264 made it a keyframe, and the codec string
    a browser must configure, from the profile and level PyAV reads from the stream."""
    import av

    from revi.codec.video import LowLatencyEncoder, Recipe

    rng = np.random.default_rng(3)
    base = rng.integers(0, 256, (36, 64, 3), dtype=np.uint8)
    encoder = LowLatencyEncoder(64, 36, 30, Recipe("libx264", gop=4, crf=30))
    units = [encoder.encode(np.roll(base, f, axis=1)) for f in range(8)]
    decoder = av.CodecContext.create("h264", "r")
    for unit in units:
        decoder.decode(av.Packet(unit.data))
    profile = {"Baseline": 0x42, "Constrained Baseline": 0x42, "Main": 0x4D, "High": 0x64}
    return {
        "units": [_b64(u.data) for u in units],
        "keys": [u.is_key for u in units],
        "profile": profile[decoder.profile],
        "level": decoder.level,
    }


def control_vectors() -> dict:
    """Forty intervals of manifests and measured client times, and what the Python
    Controller (as `revi play` runs it: AIMD with the ceiling, the moving average, the
    adapter, water-filling over the prefixes) decided in each: the page's port must
    decide the same."""
    rng = np.random.default_rng(7)
    mode, target, fixed = "client-background", 0.5, 0.04
    control = Controller(MODE_ORDER[mode], target, ceiling=True)
    intervals = []
    for i in range(40):
        estimates = [
            AssetEstimate(
                a,
                distance=100.0 if a == "bg" else float(rng.uniform(1, 20)),
                c=float(rng.uniform(0.03, 0.35)),
                b_vid=float(rng.uniform(50, 900)),
                b_enc=float(rng.uniform(1, 20)),
                background=a == "bg",
            )
            for a in ("bg", "ann", "bob", "cy", "dee")
        ]
        split = control.decide(estimates, 2000.0, fixed)
        predicted = set_time(estimates, split.client_ids, control.order, fixed)
        # A slower device for a while, then a faster one: the adapter has work to do.
        measured = predicted * float(rng.uniform(0.6, 1.6)) * (1.8 if 10 <= i < 20 else 1.0)
        decided = i % 3 != 2  # every third on the last decision's split (a live server's)
        theta = control.observe(measured, target, predicted, measured, decided)
        intervals.append(
            {
                "estimates": [e.__dict__ for e in estimates],
                "client": list(split.client_ids),
                "measured": measured,
                "decided": decided,
                "theta": theta,
            }
        )
    return {"mode": mode, "target": target, "fixed": fixed, "intervals": intervals}


@pytest.mark.skipif(NODE is None, reason="Node.js is not installed")
def test_the_browser_decoders_agree_with_the_python_encoders(tmp_path):
    (tmp_path / "map.json").write_text(json.dumps(vectors()))
    (tmp_path / "weights.json").write_text(json.dumps(pose_vectors()))
    (tmp_path / "codebook.json").write_text(json.dumps(codebook_vectors()))
    (tmp_path / "state.json").write_text(json.dumps(state_vectors()))
    (tmp_path / "wire.json").write_text(json.dumps(wire_vectors()))
    (tmp_path / "video.json").write_text(json.dumps(video_vectors()))
    (tmp_path / "control.json").write_text(json.dumps(control_vectors()))
    names = ("map", "weights", "codebook", "wire", "video", "control")
    tests = [str(HERE / f"{n}.test.mjs") for n in names]
    run = subprocess.run(
        [NODE, "--test", *tests],
        env={"REVI_VECTORS": str(tmp_path), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "# pass 10" in run.stdout and "# skipped 0" in run.stdout, run.stdout[-2000:]
