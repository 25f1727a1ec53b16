"""The `revi` command: the root app, its user-error handling and the helpers the command
groups share. Each command lives in the module of its group; it parses its options, calls
one function of its stage and prints what it returns."""

from __future__ import annotations

import json
import sys
from typing import Annotated

import typer

from revi.codec.errors import CodecError
from revi.scene.errors import GltfError, SceneError
from revi.stream.wire import ProtocolError, StreamError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="REVI: render-video streaming",
)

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


# The command groups, after the helpers they import. The order of registration is the
# order of `revi --help`: the commands first, then the groups.
from revi.cli import (  # noqa: E402
    asset,
    codec,
    demo,
    estimate,
    profile,
    render,
    scene,
    simulate,
    stream,
    weights,
)

app.command("render")(render.render_cmd)
app.command()(codec.encode)
app.command("vmaf")(codec.vmaf_cmd)
app.command()(simulate.simulate)
app.command()(stream.serve)
app.command()(stream.play)
app.command()(profile.profile)
app.command()(stream.schema)
app.command()(demo.demo)
app.add_typer(asset.app, name="asset")
app.add_typer(scene.app, name="scene")
app.add_typer(weights.app, name="weights")
app.add_typer(estimate.app, name="estimate")


def main() -> None:
    try:
        app()
    except USER_ERRORS as exc:
        typer.echo(f"revi: error: {exc}", err=True)
        sys.exit(2)
