"""What the command groups share: the user errors, the `--json` flag and option parsers."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from revi.codec.errors import CodecError
from revi.scene.errors import GltfError, SceneError
from revi.stream.wire import ProtocolError, StreamError

USER_ERRORS = (GltfError, SceneError, CodecError, ProtocolError, StreamError)

# Every command's `--json` flag, as the parameter `as_json`.
AsJson = Annotated[bool, typer.Option("--json", help="Print JSON.")]


def print_json(obj: object) -> None:
    typer.echo(json.dumps(obj, indent=2, sort_keys=True))


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise typer.BadParameter(f"size must look like 640x360, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise typer.BadParameter("size must be positive")
    return w, h


def parse_frames(text: str | None, total: int) -> range:
    if not text:
        return range(total)
    try:
        a, _, b = text.partition(":")
        start, stop = int(a or 0), int(b) if b else total
    except ValueError:
        raise typer.BadParameter(f"frames must look like A:B, got {text!r}") from None
    if not 0 <= start < stop <= total:
        raise typer.BadParameter(f"frames {text!r} outside the clip's 0:{total}")
    return range(start, stop)
