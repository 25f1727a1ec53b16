"""Frame sequences on disk: a folder of PNG frames or a video file read, an mp4 written."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from revi.codec.errors import CodecError
from revi.codec.fpu import clear_mmx_state
from revi.codec.video import decode_file


def read_frames(path: str | Path) -> list[np.ndarray]:
    """RGB uint8 frames: the folder's PNGs in name order, or a video's frames."""
    path = Path(path)
    if not path.exists():
        raise CodecError(f"{path}: no such file or folder")
    if not path.is_dir():
        return decode_file(path)
    files = sorted(path.glob("*.png"))
    if not files:
        raise CodecError(f"{path}: no PNG frames in the folder")
    frames = []
    for f in files:
        try:
            frames.append(np.asarray(Image.open(f).convert("RGB")))
        except (UnidentifiedImageError, OSError) as exc:
            raise CodecError(f"{f}: not a readable PNG ({exc})") from None
        if frames[-1].shape != frames[0].shape:
            raise CodecError(
                f"{f}: size {frames[-1].shape[1::-1]} differs from the first "
                f"frame's {frames[0].shape[1::-1]}"
            )
    return frames


def write_mp4(frames: Iterable[np.ndarray], out: Path, fps: int = 60) -> Path:
    """RGB frames to an H.264 mp4 (CRF 18), which every browser and player shows."""
    import av

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(out), mode="w", format="mp4") as container:
        stream = None
        for rgb in frames:
            if stream is None:
                h, w = rgb.shape[:2]
                stream = container.add_stream("libx264", rate=fps)
                stream.width, stream.height = w - w % 2, h - h % 2  # yuv420p: even sizes
                stream.pix_fmt = "yuv420p"
                stream.options = {"crf": "18", "preset": "veryfast"}
            rgb = np.ascontiguousarray(rgb[: stream.height, : stream.width])
            for packet in stream.encode(av.VideoFrame.from_ndarray(rgb, format="rgb24")):
                container.mux(packet)
            clear_mmx_state()  # as after x265: see revi.codec.fpu
        if stream is not None:
            for packet in stream.encode(None):
                container.mux(packet)
    return out
