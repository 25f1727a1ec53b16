"""Writing renders: numbered PNG frames or an H.264 mp4 (through PyAV)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from revi.render.layer import RenderSession


def write_frames(
    session: RenderSession,
    frames: Iterable[int],
    visible: Sequence[str],
    out: Path,
    video: bool = False,
    fps: int = 60,
) -> Path:
    """Render `visible` at each frame; PNGs into folder `out`, or an mp4 at path `out`."""
    frames = list(frames)
    if not video:
        out.mkdir(parents=True, exist_ok=True)
        for f in frames:
            Image.fromarray(session.render(f, visible=visible).rgb).save(out / f"frame_{f:05d}.png")
        return out
    import av

    out.parent.mkdir(parents=True, exist_ok=True)
    w, h = session.size
    with av.open(str(out), mode="w") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.width, stream.height = w - w % 2, h - h % 2  # yuv420p needs even sizes
        stream.pix_fmt = "yuv420p"
        stream.options = {"crf": "18", "preset": "veryfast"}
        for f in frames:
            rgb = np.ascontiguousarray(
                session.render(f, visible=visible).rgb[: stream.height, : stream.width]
            )
            for packet in stream.encode(av.VideoFrame.from_ndarray(rgb, format="rgb24")):
                container.mux(packet)
        for packet in stream.encode(None):
            container.mux(packet)
    return out
