"""The `revi` command: the root app and its user-error handling; `revi.cli.common` holds
what the command groups share. Each command lives in the module of its group: it parses
its options, calls one function of its stage and prints what it returns."""

from __future__ import annotations

import sys

import typer

from revi.cli import (
    asset,
    codec,
    demo,
    estimate,
    experiments,
    profile,
    render,
    scene,
    simulate,
    stream,
    weights,
)
from revi.cli.common import USER_ERRORS
from revi.scene.errors import printable

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="REVI: render-video streaming",
)

# The order of registration is the order of `revi --help`: commands, then groups.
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
app.add_typer(experiments.app, name="experiments")


def main() -> None:
    try:
        app()
    except USER_ERRORS as exc:
        typer.echo(f"revi: error: {printable(exc)}", err=True)
        sys.exit(2)
