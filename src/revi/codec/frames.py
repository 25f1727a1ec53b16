"""Reading frame sequences from disk: a folder of PNG frames, or any video file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from revi.codec.errors import CodecError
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
