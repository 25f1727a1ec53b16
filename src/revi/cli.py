"""The `revi` command."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from revi.scene.errors import GltfError, SceneError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="REVI: render-video streaming",
)
asset_app = typer.Typer(no_args_is_help=True, help="Inspect glTF assets.")
scene_app = typer.Typer(no_args_is_help=True, help="Make, import and inspect scenes.")
app.add_typer(asset_app, name="asset")
app.add_typer(scene_app, name="scene")

USER_ERRORS = (GltfError, SceneError)


def _print_json(obj: object) -> None:
    typer.echo(json.dumps(obj, indent=2, sort_keys=True))


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise typer.BadParameter(f"size must look like 640x360, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise typer.BadParameter("size must be positive")
    return w, h


@asset_app.command("inspect")
def asset_inspect(
    file: Path,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """What a glTF asset carries: joints, control dims, morphs, animations."""
    from revi.scene import load_asset
    from revi.scene.inspect import asset_info

    info = asset_info(load_asset(file)).to_json()
    if as_json:
        _print_json(info)
        return
    for key, value in info.items():
        if key != "animations":
            typer.echo(f"{key:>14}: {value}")
    for a in info["animations"]:
        typer.echo(f"{'animation':>14}: {a['name']} ({a['frames']} keys, {a['seconds']:.3f} s)")


@scene_app.command("inspect")
def scene_inspect(
    folder: Path,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """The assets of a scene and, per interval, each one's mean distance and in-view share."""
    from revi.scene.inspect import scene_report
    from revi.scene.scene import Scene

    report = scene_report(Scene.load(folder), folder)
    if as_json:
        _print_json(report)
        return
    typer.echo(
        f"{report['name']}: {report['frames']} frames at {report['fps']} fps, "
        f"{report['size'][0]}x{report['size'][1]}, camera {report['camera']}"
    )
    for a in report["assets"]:
        typer.echo(
            f"  {a['id']:<16} {a['kind']:<10} n={a['control_dims']:<6} {a['vertices']} vertices"
        )
    for iv in report["intervals"]:
        parts = [
            f"{k}: {v['mean_distance']:.2f} m, {v['in_view_fraction']:.0%}"
            for k, v in iv["assets"].items()
        ]
        typer.echo(f"  interval {iv['index']} {iv['frames']}: " + "; ".join(parts))


@scene_app.command("import")
def scene_import(
    files: Annotated[list[Path], typer.Argument(help="The user's .glb/.gltf assets.")],
    out: Annotated[Path, typer.Option(help="Scene folder to write.")],
    background: Annotated[
        str, typer.Option(help="A kit background name or a glTF file; 'none' for no background.")
    ] = "stage",
    camera: Annotated[str, typer.Option(help="still | orbit | orbit-zoom")] = "still",
    seconds: float = 5.0,
    fps: int = 60,
    size: str = "640x360",
) -> None:
    """A scene from your own glTF assets, each playing its first animation."""
    from revi.scene.importer import import_scene

    if camera not in ("still", "orbit", "orbit-zoom"):
        raise typer.BadParameter("camera must be still, orbit or orbit-zoom")
    scene = import_scene(
        files,
        background=None if background == "none" else background,
        camera=camera,
        seconds=seconds,
        fps=fps,
        size=_parse_size(size),
    )
    scene.save(out)
    typer.echo(f"wrote {out / 'scene.json'} with {len(scene.assets)} assets")


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="Folder for the demo's outputs.")] = Path("runs/demo"),
    size: str = "640x360",
) -> None:
    """The main job on the embedded default scene."""
    from revi.demo import run_demo

    run_demo(out, _parse_size(size))


def main() -> None:
    try:
        app()
    except USER_ERRORS as exc:
        typer.echo(f"revi: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
