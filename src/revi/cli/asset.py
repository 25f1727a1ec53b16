"""`revi asset`: glTF assets."""

from __future__ import annotations

from pathlib import Path

import typer

from revi.cli.common import AsJson, print_json

app = typer.Typer(no_args_is_help=True, help="Inspect glTF assets.")


@app.command("inspect")
def asset_inspect(file: Path, as_json: AsJson = False) -> None:
    """What a glTF asset carries: joints, control dims, morphs, animations."""
    from revi.scene import load_asset
    from revi.scene.inspect import asset_info

    info = asset_info(load_asset(file)).to_json()
    if as_json:
        print_json(info)
        return
    for key, value in info.items():
        if key not in ("animations", "notes"):
            typer.echo(f"{key:>14}: {value}")
    for a in info["animations"]:
        typer.echo(f"{'animation':>14}: {a['name']} ({a['frames']} keys, {a['seconds']:.3f} s)")
    for note in info["notes"]:
        typer.echo(f"{'warning':>14}: {note}")
