"""`revi play` against a hostile server (issue "Reliability 2", findings 2, 3, 7, 13, 15):
a real `revi play` process meets a scripted fake server on 127.0.0.1, and each attack
ends in one clear line with the client's peak memory under budget.

Before the bounds, a 2 MB MODEL chunk or MASK payload that inflates to gigabytes drove
`revi play` to 4.47 GB; a server's text reached the terminal raw (escape sequences, 5 MB
of it); a welcome's `grace: 1e9` had the client retry for as long as it was let.
"""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest

from revi.codec.mask import MAP_HEADER, MAP_MAGIC, MAP_SET, MAP_VERSION
from revi.stream.manifest import Accepted
from revi.stream.session import ServerSession, StreamOptions
from revi.stream.wire import Chunk, ChunkType, ServerTimes
from tests.fixtures.fake_server import FakeServer
from tests.fixtures.peak import PEAK_BUDGET_MB, revi_measured

BOMB_BYTES = 512 << 20  # what each bomb inflates to: twice the whole budget
# A full-cloud `revi play` (a video client, no renderer) holds ~92 MB before its first
# frame; one that renders holds its lavapipe renderer too, ~263 MB on this project's
# machine before any chunk. Every attack ends under PEAK_BUDGET_MB in the first, and may
# cost either this much more than the same session's garbage, measured in the same run.
ATTACK_MB = 64.0


@pytest.fixture(scope="module")
def welcome(stream_host) -> dict:
    """A true welcome of the streaming scene (full cloud: no manifest needed)."""
    session = ServerSession(stream_host, "fake", "client-background", StreamOptions(), None, True)
    try:
        return json.loads(session.welcome().model_dump_json())
    finally:
        session.close()


def _npz_bomb() -> bytes:
    """A codebook-shaped .npz whose `model` array claims BOMB_BYTES of zeros, deflated."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "|u1", "fortran_order": False, "shape": (BOMB_BYTES,)}
    )
    buf = io.BytesIO()
    zeros = bytes(1 << 20)
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z, z.open("model.npy", "w") as f:
        f.write(header.getvalue())
        for _ in range(BOMB_BYTES >> 20):
            f.write(zeros)
    return buf.getvalue()


def _map_packet(welcome: dict, body: bytes) -> bytes:
    """An intra exact-map packet of the session's size (its checksum a wrong one)."""
    h, w = welcome["height"], welcome["width"]
    return MAP_HEADER.pack(MAP_MAGIC, MAP_VERSION, 0, h, w, MAP_SET, 0, 0) + body


def _accepted() -> str:
    return Accepted(interval=0, client=[], server=[], d={}, kept=False, crf=20).model_dump_json()


def _end(frame: int) -> bytes:
    return Chunk(ChunkType.END, 0, frame, ServerTimes(0, 0, 0, 0).pack()).pack()


def _mask_script(welcome: dict, payload: bytes) -> list[str | bytes]:
    mask = Chunk(ChunkType.MASK, 0, 0, payload).pack()
    return [json.dumps(welcome), _accepted(), mask, _end(0)]


def _run(script: list, scene, tmp_path, *flags: str):
    """`revi play` against the fake server (a full-cloud client unless `flags` say)."""
    flags = flags or ("--full-cloud",)
    with FakeServer(lambda hello: script) as server:
        return revi_measured(
            "play", server.url, "--scene", scene, "--out", tmp_path / "run", *flags, timeout=90
        )


@pytest.fixture(scope="module")
def baseline_mb(welcome, stream_scene, tmp_path_factory) -> float:
    """`revi play`'s peak when its first frame's map is 20 bytes of garbage: the
    client at its fullest before a frame (scene, renderer, decoders), nothing inflated."""
    script = _mask_script(welcome, _map_packet(welcome, b"not a coded map....."))
    run = _run(script, stream_scene, tmp_path_factory.mktemp("garbage"))
    assert run.returncode == 2 and "mask packet for frame 0 is corrupt" in run.one_line()
    return run.peak_mb


def _within_budget(what: str, run, baseline_mb: float, absolute: bool = True) -> None:
    print(f"\n{what}: peak {run.peak_mb:.0f} MB, {baseline_mb:.0f} without")
    assert run.peak_mb < baseline_mb + ATTACK_MB, f"{run.peak_mb:.0f} MB, {baseline_mb:.0f} without"
    assert not absolute or run.peak_mb < PEAK_BUDGET_MB, f"{run.peak_mb:.0f} MB"


def _model(payload: bytes) -> bytes:
    return Chunk(ChunkType.MODEL, 0, 0, payload).pack()


def test_a_model_bomb_ends_in_one_line(welcome, stream_scene, baseline_mb, tmp_path):
    model = _model(_npz_bomb())
    assert len(model) < 4 << 20
    run = _run([json.dumps(welcome), model], stream_scene, tmp_path)
    assert run.returncode == 2
    assert "declare" in run.one_line() and "over" in run.one_line()
    _within_budget("model bomb", run, baseline_mb)


def test_a_model_bomb_costs_a_rendering_client_what_garbage_does(welcome, stream_scene, tmp_path):
    """A client that renders holds its renderer before the first chunk (263 MB here):
    the bomb may add to that only what the full-cloud client's budget allows."""
    flags = ("--mode", "client-background")
    garbage = _run(
        [json.dumps(welcome), _model(b"not a codebook")], stream_scene, tmp_path / "g", *flags
    )
    assert garbage.returncode == 2 and "not a codebook" in garbage.one_line()
    run = _run([json.dumps(welcome), _model(_npz_bomb())], stream_scene, tmp_path / "b", *flags)
    assert run.returncode == 2 and "declare" in run.one_line()
    _within_budget("model bomb, rendering client", run, garbage.peak_mb, absolute=False)


def test_a_mask_packet_of_megabytes_ends_in_one_line(welcome, stream_scene, baseline_mb, tmp_path):
    """A map decodes into its frame's pixels whatever its body holds (the coder reads only
    what it needs): 4 MiB of junk (the old map bombs' size) costs the client the packet."""
    junk = np.random.default_rng(3).bytes(4 << 20)
    run = _run(_mask_script(welcome, _map_packet(welcome, junk)), stream_scene, tmp_path)
    assert run.returncode == 2
    assert "mask packet for frame 0 is corrupt (checksum)" in run.one_line()
    _within_budget("mask packet of 4 MiB", run, baseline_mb)


def _welcome_with(welcome: dict, **fields) -> str:
    return json.dumps({**welcome, **fields})


def test_a_servers_text_reaches_the_terminal_escaped_and_capped(welcome, stream_scene, tmp_path):
    """Escape sequences (screen clear, colour, an OSC title) and 500 KB of error text
    from a server: one line, control characters escaped, a few hundred characters (it
    printed 5 MB raw; a message over 1 MiB is now refused unparsed, as below)."""
    text = "\x1b[2J\x1b[31mred\x1b]0;title\x07\nline two" + "x" * 500_000
    error = json.dumps({"type": "error", "code": "busy", "message": text, "fatal": True})
    run = _run([error], stream_scene, tmp_path)
    line = run.one_line()
    assert run.returncode == 2 and "\x1b" not in run.stderr and "\x07" not in run.stderr
    assert "\\x1b[2J" in line and len(line) < 1000, line[:200]


def test_a_servers_grace_is_capped_by_the_client(welcome, stream_scene, tmp_path, monkeypatch):
    """A welcome that says `grace: 1e9`, then a dropped connection and a server that
    knows no such session: the client gives up at its own cap, not the server's (it
    retried for as long as it was let). The cap is made 3 s here to keep the test short."""
    import asyncio
    import time

    from revi.stream import play
    from revi.stream.client import PlayOptions
    from revi.stream.wire import StreamError

    first = _welcome_with(welcome, grace=1e9, resume_token="t" * 22)
    unknown = json.dumps(
        {"type": "error", "code": "unknown-session", "message": "no", "fatal": True}
    )
    monkeypatch.setattr(play, "MAX_GRACE", 3.0)
    options = PlayOptions(full_cloud=True)
    started = time.perf_counter()

    def script(hello: str) -> list[str]:
        return [unknown] if '"resume":"' in hello else [first]

    with (
        FakeServer(script, close=True) as fake,
        pytest.raises(StreamError, match="within 3 s"),
    ):
        asyncio.run(play.play_async(fake.url, stream_scene, tmp_path / "run", options))
    assert time.perf_counter() - started < 60 and len(fake.hellos) > 2


def test_a_manifest_of_200k_assets_is_refused_unparsed(welcome, stream_scene, tmp_path):
    offer = {"id": "a" * 8, "kind": "character", "distance": 1.0, "order": 0}
    manifest = json.dumps({"type": "manifest", "assets": [offer] * 200_000})  # 13 MB
    run = _run([json.dumps(welcome), manifest], stream_scene, tmp_path)
    assert run.returncode == 2 and "control message: too long" in run.one_line()
