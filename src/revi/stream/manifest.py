"""The control half of the wire protocol: typed JSON messages (pydantic), the manifest
first among them.

Inspired by MPEG-DASH's client-driven adaptation: per interval the server describes its
options (the manifest), the client picks (the request). The manifest's JSON Schema is
exported to docs/manifest.schema.json (`revi schema`); docs/protocol.md describes the
whole exchange.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    TypeAdapter,
    ValidationError,
    model_validator,
)

from revi.codec.video import VIDEO_CODECS
from revi.control.split import MODES, ORDERS
from revi.scene.errors import first_problem
from revi.stream.wire import ProtocolError

PROTOCOL_VERSION = 1
# The names are revi.control's (one declaration); Literal makes them part of the schema.
Mode = Literal[MODES]  # type: ignore[valid-type]
Order = Literal[ORDERS]  # type: ignore[valid-type]
MASK_METHODS = ("depth", "video")
MaskMethod = Literal[MASK_METHODS]  # type: ignore[valid-type]
VideoCodec = Literal[tuple(VIDEO_CODECS)]  # type: ignore[valid-type]
SIGNIFICANT = 4


def _significant(x: float) -> float:
    return float(f"{x:.{SIGNIFICANT}g}")


# A measured number (a price, a distance, a box) goes out to `SIGNIFICANT` digits, more
# than any of them was measured to: Python's 17 made the netns scene's manifest 1.34 KB
# (0.97 KB at four), which a narrowed link (1.1 KB/s) carries in front of the next
# frames every interval.
Measured = Annotated[float, PlainSerializer(_significant, return_type=float, when_used="json")]


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class VideoRepresentation(_Message):
    codec: str = Field(description="encoder of the server set's video, e.g. libx265")
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    fps: int = Field(gt=0)
    preset: str
    crf: int = Field(ge=0, le=51, description="constant rate factor of this session")
    gop: int = Field(gt=0, description="frames between keyframes")
    target_vmaf: float = Field(description="VMAF the CRF was chosen to reach on the full scene")


class AssetOffer(_Message):
    id: str
    kind: str
    distance: Measured = Field(description="metres from the camera (mean over the interval)")
    order: int = Field(ge=0, description="rank by distance, nearest first")
    b_vid: Measured = Field(
        ge=0,
        description="kbps if the server renders it: what it saves the server's layer along "
        "the mode's chain (marginal prices) or alone on grey (alone prices), over the "
        "previous interval's probe, or an estimator's prediction",
    )
    b_enc: Measured = Field(ge=0, description="kbps of its control weights at d")
    c: Measured = Field(ge=0, description="client render time, normalised by full_render_ms")
    c_ms: Measured = Field(ge=0, description="client render time per frame, ms (estimated)")
    box: tuple[Measured, Measured, Measured, Measured] = Field(
        description="screen box x0, y0, x1, y1 in pixels (union over the interval)"
    )
    d: int = Field(ge=0, description="the latent size offered (0: static, no weights)")
    d_max: int = Field(ge=0, description="the largest latent size the decoder takes")


class Manifest(_Message):
    type: Literal["manifest"] = "manifest"
    version: int = PROTOCOL_VERSION
    session: str
    interval: int = Field(ge=0)
    frame_start: int = Field(ge=0)
    frame_end: int = Field(gt=0, description="exclusive")
    fps: int = Field(gt=0)
    video: VideoRepresentation
    assets: list[AssetOffer]
    full_cloud_kbps: Measured = Field(ge=0, description="kbps of the whole scene as video")
    full_render_ms: Measured = Field(gt=0, description="server render time of the whole scene")
    c_fixed: Measured = Field(
        0.0,
        ge=0,
        description="normalised per-frame cost any client set pays (drawing anything at all); "
        "included in the c of the first asset in the mode's order",
    )
    estimator: str = Field(description="where b_vid and c come from, e.g. previous-interval")
    refresh: int = Field(gt=0, description="intervals until the next manifest")


class Hello(_Message):
    type: Literal["hello"] = "hello"
    version: int = PROTOCOL_VERSION
    mode: Mode
    realtime: bool = Field(False, description="pace frames at fps (else virtual time)")
    pace: float | None = Field(
        None,
        gt=0,
        le=1000,
        description="realtime: frames per second to stream at, instead of the scene's fps "
        "(a machine too slow for the clip's rate streams it slower, each frame on time)",
    )
    full_cloud: bool = Field(
        False,
        description="a plain full-cloud stream (the baseline): everything rendered and "
        "encoded at the session's visually-lossless CRF, with no manifest, probe, map or "
        "weights",
    )
    resume: str | None = Field(
        None, max_length=64, description="a dropped session's resume token: go on with it"
    )
    codecs: tuple[VideoCodec, ...] = Field(
        ("hevc",),
        min_length=1,
        max_length=len(VIDEO_CODECS),
        description="the video codecs the client decodes, in its order of preference: the "
        "server streams the first (a browser: h264; WebCodecs in Chromium on Linux has no "
        "HEVC)",
    )


class AssetInfo(_Message):
    id: str
    kind: str
    dims: int = Field(ge=0, description="control weights per frame (0: static)")


class Welcome(_Message):
    type: Literal["welcome"] = "welcome"
    version: int = PROTOCOL_VERSION
    session: str
    scene: str
    scene_hash: str = Field(description="SHA-256 of scene.json and the asset files")
    resume_token: str | None = Field(
        None, description="say it in a new hello to resume this session after a drop"
    )
    resumed_at: int | None = Field(None, description="resumed: the interval it goes on at")
    grace: float = Field(0.0, ge=0, description="seconds a dropped session is kept to resume")
    frames: int = Field(gt=0)
    fps: int = Field(gt=0)
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    interval: int = Field(gt=0)
    video: VideoRepresentation = Field(description="the session's recipe, as manifests repeat it")
    full_cloud: bool = Field(False, description="the hello's: no manifests, no client set")
    assets: list[AssetInfo] = Field(description="stream id i is assets[i]")
    lights: list[str]
    mode: Mode
    mask: MaskMethod = Field(
        "depth",
        description="how the client composes: depth (holdouts from the poses it receives) "
        "or video (the server's coded mask stream, the paper's client-background)",
    )
    static_shadows: bool = Field(
        True,
        description="whether static assets' shadows fall on dynamic ones in this clip; if "
        "not, a client that draws no static asset does not cast them",
    )
    moves: bool = Field(
        False,
        description="realtime: the server takes a move (a request for the rest of the "
        "interval streaming now) at its next frame",
    )


class Request(_Message):
    type: Literal["request"] = "request"
    interval: int = Field(ge=0)
    client: list[str] = Field(description="assets the client renders")
    server: list[str] = Field(description="assets the server renders")
    order: Order
    d: dict[str, int] = Field(default_factory=dict, description="latent size per client asset")
    move: bool = Field(
        False,
        description="realtime: for the rest of `interval`, the one streaming now (a link "
        "that narrowed within it), not for an interval to come",
    )


class Accepted(_Message):
    type: Literal["accepted"] = "accepted"
    interval: int
    client: list[str]
    server: list[str]
    d: dict[str, int]
    kept: bool = Field(description="true: no valid request came, the last split goes on")
    crf: int = Field(ge=0, le=51, description="the server layer's CRF this interval")
    rate_encodes: int = Field(0, ge=0, description="encodes the layer's CRF search took")
    rate_ms: float = Field(0.0, ge=0, description="what the CRF search cost the server, ms")
    start: int | None = Field(
        None, ge=0, description="a move: the first frame on this split (None: the interval's)"
    )


CAMERA_REACH = 1e4  # metres: a viewer's camera this far out is a mistake, not a view


class CameraMessage(_Message):
    """Realtime: the viewer's camera from now on (a page's drag or wheel): the server
    draws the frames from the latest one it has and stamps each frame's state with it,
    so the client draws its own set from the camera the frame was made with."""

    type: Literal["camera"] = "camera"
    position: tuple[float, float, float] = Field(description="camera position, metres")
    quaternion: tuple[float, float, float, float] = Field(
        description="camera-to-world rotation, x, y, z, w (a unit quaternion)"
    )

    @model_validator(mode="after")
    def _a_view(self) -> CameraMessage:
        numbers = (*self.position, *self.quaternion)
        if not all(math.isfinite(x) for x in numbers):
            raise ValueError("the camera's numbers must be finite")
        if math.hypot(*self.position) > CAMERA_REACH:
            raise ValueError(f"the camera is more than {CAMERA_REACH:g} m out")
        if abs(math.hypot(*self.quaternion) - 1) > 1e-3:
            raise ValueError("the camera's quaternion is not a unit quaternion")
        return self


class Ack(_Message):
    """Virtual time: the client has shown `frame`; the server sends the next one only then,
    so the two never render at once and each one's timings are its own."""

    type: Literal["ack"] = "ack"
    frame: int


class IntervalEnd(_Message):
    type: Literal["interval-end"] = "interval-end"
    interval: int
    server_render_ms: float = Field(description="mean server render time per frame")
    bytes: dict[str, int] = Field(description="bytes sent per stream kind")


class ErrorMessage(_Message):
    type: Literal["error"] = "error"
    code: str
    message: str
    fatal: bool = False


class Bye(_Message):
    type: Literal["bye"] = "bye"
    frames: int
    reason: str = "end of clip"
    server_cpu_s: float = Field(
        0.0,
        ge=0,
        description="the server's CPU seconds for the session, from the hello to the bye: "
        "its process's, and its pricer's for the session's jobs",
    )
    pricing_cpu_s: float = Field(
        0.0, ge=0, description="of those, the pricer's (live: pricing beside the stream)"
    )
    server_setup_cpu_s: float = Field(
        0.0, ge=0, description="of those, the session's setup (before its first frame)"
    )
    dropped_frames: int = Field(
        0, ge=0, description="realtime: frames the server dropped (they could not be on time)"
    )
    held_frames: int = Field(
        0, ge=0, description="of those, dropped because the link still held an older frame"
    )
    moves: int = Field(0, ge=0, description="realtime: the client's moves the server took")
    prices_missed: int = Field(
        0,
        ge=0,
        description="realtime: intervals whose manifest or CRF was not ready in time (the "
        "last split and CRF went on)",
    )
    unpriced: int = Field(
        0,
        ge=0,
        description="realtime: intervals whose next manifest was not priced, the pricer "
        "being over its share of the frames' CPU (`--pricing-share`)",
    )


ControlMessage = Annotated[
    Manifest
    | Hello
    | Welcome
    | Request
    | Accepted
    | CameraMessage
    | Ack
    | IntervalEnd
    | ErrorMessage
    | Bye,
    Field(discriminator="type"),
]
_CONTROL = TypeAdapter(ControlMessage)


def parse_control(text: str | bytes):
    """A JSON text message to its typed record; ProtocolError naming the bad field."""
    try:
        return _CONTROL.validate_json(text)
    except ValidationError as err:
        problem = first_problem(err, "message")
        raise ProtocolError(f"invalid control message: {problem}") from None


def manifest_schema() -> dict:
    return Manifest.model_json_schema()


def write_schema(path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(manifest_schema(), indent=2, sort_keys=True) + "\n")
    return path
