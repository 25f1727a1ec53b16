import json
from pathlib import Path

import numpy as np
import pytest

from revi.stream.live import camera_matrix
from revi.stream.manifest import (
    CameraMessage,
    Hello,
    Manifest,
    Request,
    manifest_schema,
    parse_control,
)
from revi.stream.wire import ProtocolError

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_exported_schema_is_current():
    """docs/manifest.schema.json is what the code validates (`revi schema` rewrites it)."""
    on_disk = json.loads((DOCS / "manifest.schema.json").read_text())
    assert on_disk == manifest_schema()
    assert {"assets", "video", "full_cloud_kbps", "full_render_ms"} <= set(on_disk["required"])


def test_messages_round_trip_by_type():
    hello = Hello(mode="client-foreground")
    assert parse_control(hello.model_dump_json()) == hello
    req = Request(interval=2, client=["a"], server=["b"], order="nearest-first", d={"a": 5})
    assert parse_control(req.model_dump_json()) == req


@pytest.mark.parametrize(
    "text, where",
    [
        ('{"type": "hello", "mode": "sideways"}', "hello.mode"),
        ('{"type": "shout"}', "message"),
        (
            '{"type": "request", "interval": -1, "client": [], "server": [], '
            '"order": "nearest-first"}',
            "request.interval",
        ),
        ('{"type": "hello", "mode": "client-foreground", "extra": 1}', "hello.extra"),
        ("not json", "message"),
    ],
)
def test_invalid_messages_name_the_field(text, where):
    with pytest.raises(ProtocolError, match=f"invalid control message: {where}"):
        parse_control(text)


def test_a_viewers_camera_is_a_unit_rotation_somewhere_near(tmp_path):
    """The page's camera message: a position and a unit quaternion, as the renderer takes
    them (camera-to-world); NaNs, a rotation that is not one and a camera 20 km out are
    refused, naming what is wrong."""
    text = '{"type": "camera", "position": [1, 2, 3], "quaternion": [0, 0.6, 0, 0.8]}'
    camera = parse_control(text)
    assert isinstance(camera, CameraMessage)
    m = camera_matrix(camera)
    assert np.allclose(m[:3, 3], [1, 2, 3]) and np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3))
    for position, quaternion, why in [
        ("[1, 2, NaN]", "[0, 0, 0, 1]", "finite"),
        ("[1, 2, 3]", "[0, 0, 0, 2]", "unit quaternion"),
        ("[20000, 0, 0]", "[0, 0, 0, 1]", "m out"),
    ]:
        bad = f'{{"type": "camera", "position": {position}, "quaternion": {quaternion}}}'
        with pytest.raises(ProtocolError, match=why):
            parse_control(bad)


def test_manifest_rejects_negative_bitrates(stream_server):
    from revi.stream.session import StreamOptions

    session = stream_server("client-foreground", StreamOptions(crf=30))
    try:
        data = json.loads(session.make_manifest(0).model_dump_json())
    finally:
        session.close()
    data["assets"][0]["b_vid"] = -1
    with pytest.raises(ProtocolError, match="manifest.assets.0.b_vid"):
        parse_control(json.dumps(data))
    # What goes out is what comes back, its measured numbers to four significant digits.
    sent = session.manifest.model_dump_json()
    back = Manifest.model_validate_json(sent)
    assert back.model_dump_json() == sent
    for ours, theirs in zip(session.manifest.assets, back.assets, strict=True):
        assert theirs.c == pytest.approx(ours.c, rel=5e-4, abs=1e-12)
        assert theirs.box == pytest.approx(ours.box, rel=5e-4)
