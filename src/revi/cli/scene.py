"""`revi scene`: make, import and inspect scenes."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from revi.cli.common import AsJson, parse_size, print_json

app = typer.Typer(no_args_is_help=True, help="Make, import and inspect scenes.")


@app.command("inspect")
def scene_inspect(folder: Path, as_json: AsJson = False) -> None:
    """The assets of a scene and, per interval, each one's mean distance and in-view share."""
    from revi.scene.inspect import scene_report
    from revi.scene.scene import Scene

    report = scene_report(Scene.load(folder), folder)
    if as_json:
        print_json(report)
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


@app.command("import")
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
    height: Annotated[
        float | None, typer.Option(help="Scale characters and avatars to this height (m).")
    ] = None,
    animation: Annotated[
        str, typer.Option(help="The animation each asset plays: a name, or 'longest'.")
    ] = "longest",
    environment: Annotated[
        str,
        typer.Option(
            help="Image-based lighting: 'sky' (generated), an equirectangular .png/.jpg, "
            "or 'none' (ambient light only)."
        ),
    ] = "sky",
) -> None:
    """A scene from your own glTF assets, stood in the background's set and framed by a
    camera that stays inside it."""
    from revi.scene.importer import import_scene
    from revi.scene.spec import FRAMING_CAMERAS

    if camera not in FRAMING_CAMERAS:
        raise typer.BadParameter(f"camera must be one of {', '.join(FRAMING_CAMERAS)}")
    if height is not None and not height > 0:
        raise typer.BadParameter("height must be a positive number of metres")
    imported = import_scene(
        files,
        background=None if background == "none" else background,
        camera=camera,
        seconds=seconds,
        fps=fps,
        size=parse_size(size),
        height=height,
        animation=animation,
        environment=None if environment == "none" else environment,
    )
    imported.save(out)
    for note in imported.notes:
        typer.echo(f"note: {note}")
    typer.echo(f"wrote {out / 'scene.json'} with {len(imported.scene.assets)} assets")


@app.command("make")
def scene_make(
    scenario: Annotated[str, typer.Argument(help="tpv | fpv | vr")],
    out: Annotated[Path, typer.Option(help="Scene folder to write.")],
    seed: int = 0,
    characters: Annotated[int | None, typer.Option(help="Characters (or heads).")] = None,
    camera: Annotated[str | None, typer.Option(help="still | orbit | orbit-zoom | head")] = None,
    background: Annotated[str | None, typer.Option(help="room | street | arena | stage")] = None,
    avatars: Annotated[str, typer.Option(help="vr: bodies | heads")] = "bodies",
    seconds: float = 8.0,
    fps: int = 60,
    size: str = "640x360",
) -> None:
    """A procedural scene: scene.json, its assets and a combined scene.glb."""
    from pydantic import ValidationError

    from revi.scene.scenarios import ClipSpec, write_scene

    defaults = {"tpv": ("orbit", 9), "fpv": ("head", 6), "vr": ("still", 4)}
    if scenario not in defaults:
        raise typer.BadParameter("scenario must be tpv, fpv or vr")
    width, height = parse_size(size)
    try:
        clip = ClipSpec(
            name=f"{scenario}-{seed}",
            scenario=scenario,
            seed=seed,
            background=background or ("room" if scenario != "fpv" else "street"),
            camera=camera or defaults[scenario][0],
            characters=characters or defaults[scenario][1],
            avatars=avatars,
            seconds=seconds,
            fps=fps,
            width=width,
            height=height,
        )
    except ValidationError as exc:
        from revi.scene.errors import first_problem

        raise typer.BadParameter(first_problem(exc, "clip")) from None
    scene = write_scene(clip, out)
    typer.echo(f"wrote {out} ({len(scene.assets)} assets, {scene.frames} frames)")


@app.command("suite")
def scene_suite(
    out: Annotated[Path | None, typer.Option(help="Folder for the suite.")] = None,
    scale: Annotated[
        str, typer.Option(help="paper (640x360, 60 fps) | medium (320x180, 30 fps) | small")
    ] = "paper",
    list_only: Annotated[bool, typer.Option("--list", help="Print the clip specs only.")] = False,
    as_json: AsJson = False,
) -> None:
    """The paper's 26-clip suite across the TPV, FPV and VR scenarios."""
    from rich.progress import Progress

    from revi.scene.scenarios import SCALES, suite_clips, write_suite

    if scale not in SCALES:
        raise typer.BadParameter(f"scale must be one of {sorted(SCALES)}")
    if list_only:
        clips = [c.model_dump() for c in suite_clips(scale)]
        if as_json:
            print_json(clips)
        else:
            for c in clips:
                typer.echo(
                    f"{c['name']:<24} {c['scenario']} {c['background']:<7} "
                    f"{c['camera']:<10} n={c['characters']} {c['seconds']} s"
                )
        return
    if out is None:
        raise typer.BadParameter("--out is needed unless --list is given")
    with Progress(transient=True) as bar:
        task = bar.add_task("building suite assets", total=None)
        clips = write_suite(out, scale, progress=lambda name: bar.advance(task))
    typer.echo(f"wrote {len(clips)} clips to {out}")
