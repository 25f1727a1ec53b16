"""Low-latency video through FFmpeg (PyAV): the server's stream of rendered layers, HEVC
(x265) for native clients, H.264 (x264) for browsers (Chromium on Linux decodes no HEVC
in WebCodecs); the codec is negotiated in the hello (`VIDEO_CODECS`).

The low-latency recipe (as in cloud gaming):
- no B-frames and no lookahead (`bframes=0`, `rc-lookahead=0`, `tune=zerolatency`), and
  one frame thread, so every frame in gives exactly one access unit out, at once;
- a fixed GOP (`keyint=min-keyint=gop`, no scene-cut keyframes), the decision interval
  by default, so bitrate per interval is comparable;
- headers repeated on every keyframe, so a client can join at any keyframe, and a
  keyframe (IDR) on request, for a client that joins or lost data;
- constant quality (CRF) or constrained bitrate (VBV: maxrate = bitrate, a one-frame
  buffer), and a preset (ultrafast by default: real time on a 2-core CPU).
`hevc_nvenc` is used where the machine has NVENC (and `Recipe.codec="auto"`), else x265.
The same recipe in x264's terms gives one access unit per frame too, Annex B, with its
parameter sets on every keyframe.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.errors import CodecError
from revi.codec.fpu import clear_mmx_state

# What a client may ask for in its hello -> the encoder the server uses for it.
VIDEO_CODECS = {"hevc": "libx265", "h264": "libx264"}
# Each encoder's stream, as a decoder names it.
DECODER_OF = {"libx265": "hevc", "hevc_nvenc": "hevc", "auto": "hevc", "libx264": "h264"}


@dataclass(frozen=True)
class Recipe:
    # "libx265", "hevc_nvenc", "auto" (NVENC where it works, else x265), or "libx264"
    codec: str = "libx265"
    preset: str = "ultrafast"
    crf: int | None = 28  # constant quality; None with bitrate_kbps for VBV
    bitrate_kbps: int | None = None
    gop: int = 120
    pix_fmt: str = "yuv420p"  # "gray" for a luma-only stream (the mask)

    def with_crf(self, crf: int) -> Recipe:
        return replace(self, crf=int(crf), bitrate_kbps=None)

    @property
    def decoder(self) -> str:
        """The decoder of this recipe's stream ("hevc" or "h264")."""
        return DECODER_OF[self.codec]

    def options(self, fps: int) -> dict[str, str]:
        if self.codec == "hevc_nvenc":
            opts = {"preset": "p1", "tune": "ull", "bf": "0", "g": str(self.gop), "forced-idr": "1"}
            if self.bitrate_kbps:
                opts |= {"rc": "cbr", "b": f"{self.bitrate_kbps}k"}
            else:
                opts |= {"rc": "constqp", "qp": str(self.crf)}
            return opts
        x264 = self.codec == "libx264"
        params = [
            "bframes=0",
            "rc-lookahead=0",
            f"keyint={self.gop}",
            f"min-keyint={self.gop}",
            "scenecut=0",
            "repeat-headers=1",
            *(
                ["threads=1", "sliced-threads=0"]
                if x264
                else ["frame-threads=1", "log-level=error"]
            ),
        ]
        opts = {"preset": self.preset, "tune": "zerolatency", "forced-idr": "1"}
        if self.bitrate_kbps:
            buffer_kbits = max(1, self.bitrate_kbps // fps)  # one frame: low delay
            params += [
                f"bitrate={self.bitrate_kbps}",
                f"vbv-maxrate={self.bitrate_kbps}",
                f"vbv-bufsize={buffer_kbits}",
            ]
        else:
            opts["crf"] = str(self.crf if self.crf is not None else 28)
        opts["x264-params" if x264 else "x265-params"] = ":".join(params)
        return opts


@dataclass(frozen=True)
class AccessUnit:
    data: bytes
    pts: int
    is_key: bool

    @property
    def size(self) -> int:
        return len(self.data)


def nvenc_available() -> bool:
    """Whether hevc_nvenc can open here (the codec is in the wheel; a GPU may not be)."""
    import av

    try:
        ctx = av.CodecContext.create("hevc_nvenc", "w")
        ctx.width, ctx.height, ctx.pix_fmt = 64, 64, "yuv420p"
        ctx.time_base = Fraction(1, 30)
        ctx.open()
        return True
    except Exception:  # no NVIDIA driver or device: x265 it is
        return False


class LowLatencyEncoder:
    """Frame in, access unit out (see the module docstring for the recipe)."""

    def __init__(self, width: int, height: int, fps: int = 60, recipe: Recipe = Recipe()):
        import av

        if width % 2 or height % 2:
            raise CodecError(f"4:2:0 video needs even sizes, got {width}x{height}")
        if recipe.codec not in DECODER_OF:
            raise CodecError(
                f"unknown video encoder {recipe.codec!r}; choose from {list(DECODER_OF)}"
            )
        codec = recipe.codec
        if codec == "auto":
            codec = "hevc_nvenc" if nvenc_available() else "libx265"
        self.recipe = replace(recipe, codec=codec)
        self.size, self.fps = (width, height), fps
        self.ctx = av.CodecContext.create(codec, "w")
        self.ctx.width, self.ctx.height = width, height
        self.ctx.pix_fmt = recipe.pix_fmt
        self.ctx.time_base = Fraction(1, fps)
        self.ctx.framerate = Fraction(fps, 1)
        self.ctx.options = self.recipe.options(fps)
        self._pts = 0
        self._key_requested = False

    def request_keyframe(self) -> None:
        self._key_requested = True

    def encode(self, frame: np.ndarray) -> AccessUnit:
        """One RGB (H, W, 3) uint8 frame (or (H, W) uint8 luma for gray) to one AU."""
        import av

        frame = np.ascontiguousarray(frame)
        expected = (self.size[1], self.size[0])
        if frame.dtype != np.uint8 or frame.shape[:2] != expected:
            raise CodecError(
                f"frame must be uint8 of {expected[1]}x{expected[0]}, got "
                f"{frame.shape[1::-1]} {frame.dtype}"
            )
        fmt = "gray" if frame.ndim == 2 else "rgb24"
        vf = av.VideoFrame.from_ndarray(frame, format=fmt).reformat(format=self.recipe.pix_fmt)
        vf.pts = self._pts
        if self._key_requested:
            vf.pict_type = av.video.frame.PictureType.I
            self._key_requested = False
        packets = self.ctx.encode(vf)
        clear_mmx_state()  # x265 returns in MMX state; see revi.codec.fpu
        self._pts += 1
        if len(packets) != 1:
            raise CodecError(f"expected one access unit per frame, got {len(packets)}")
        p = packets[0]
        return AccessUnit(bytes(p), int(p.pts), bool(p.is_keyframe))

    def encode_all(self, frames: Iterable[np.ndarray]) -> list[AccessUnit]:
        return [self.encode(f) for f in frames]


@dataclass
class LowLatencyDecoder:
    """Access units back to frames. A corrupt unit is dropped, and so is everything up
    to the next keyframe (whose repeated headers make it a clean restart); `lost` lists
    the pts of what was not shown."""

    gray: bool = False
    codec: str = "hevc"  # or "h264" (`Recipe.decoder`)
    lost: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.codec not in VIDEO_CODECS:
            raise CodecError(
                f"unknown video codec {self.codec!r}; choose from {list(VIDEO_CODECS)}"
            )
        self._new_context()
        self._waiting_for_key = False

    def _new_context(self) -> None:
        import av

        self.ctx = av.CodecContext.create(self.codec, "r")

    def decode(self, au: AccessUnit) -> np.ndarray | None:
        import av

        if self._waiting_for_key and not au.is_key:
            self.lost.append(au.pts)
            return None
        try:
            frames = self.ctx.decode(av.Packet(au.data))
        except av.error.FFmpegError:
            frames = None
        if not frames:
            # One in, one out (both recipes): an empty result is a unit the decoder refused.
            self.lost.append(au.pts)
            self._waiting_for_key = True
            self._new_context()
            return None
        self._waiting_for_key = False
        return _to_array(frames[-1], self.gray)

    def decode_all(self, units: Sequence[AccessUnit]) -> list[np.ndarray | None]:
        return [self.decode(u) for u in units]


def _to_array(frame, gray: bool) -> np.ndarray:
    if gray:
        return frame.to_ndarray(format="gray")
    return frame.to_ndarray(format="rgb24")


def decode_file(path: str | Path, gray: bool = False) -> list[np.ndarray]:
    """Every frame of a saved `.hevc` / `.mp4` (or any video FFmpeg reads)."""
    import av

    path = Path(path)
    try:
        with av.open(str(path)) as container:
            return [_to_array(f, gray) for f in container.decode(video=0)]
    except (av.error.FFmpegError, OSError) as exc:
        raise CodecError(f"{path}: cannot decode ({exc})") from None


def write_annexb(units: Sequence[AccessUnit], path: str | Path) -> Path:
    """The raw HEVC elementary stream (Annex B), playable by ffplay/VLC."""
    path = Path(path)
    path.write_bytes(b"".join(u.data for u in units))
    return path


def kbps_per_interval(units: Sequence[AccessUnit], fps: int, interval: int = 120) -> list[float]:
    """Bitrate (kbit/s) of each interval of `interval` frames at `fps`."""
    sizes = np.array([u.size for u in units], dtype=np.float64)
    return [
        float(kbps(sizes[s : s + interval].sum(), len(sizes[s : s + interval]), fps))
        for s in range(0, len(sizes), interval)
    ]
