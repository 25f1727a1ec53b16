import json
from pathlib import Path

import pytest

from revi.stream.manifest import Hello, Manifest, Request, manifest_schema, parse_control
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
    assert Manifest.model_validate_json(session.manifest.model_dump_json()) == session.manifest
