"""`revi render`: layered renders and render times."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from revi.cli.common import AsJson, parse_frames, parse_size, print_json

if TYPE_CHECKING:
    from revi.render.layer import RenderSession


def render_cmd(
    folder: Path,
    out: Annotated[Path | None, typer.Option(help="PNG folder, or the .mp4 with --video.")] = None,
    frames: Annotated[str | None, typer.Option(help="A:B, a frame range (default: all).")] = None,
    only: Annotated[str | None, typer.Option(help="Comma-separated asset ids to draw.")] = None,
    backend: str = "pygfx",
    size: Annotated[str | None, typer.Option(help="WxH (default: the scene's).")] = None,
    video: Annotated[bool, typer.Option(help="Write an mp4 (H.264) instead of PNGs.")] = False,
    time: Annotated[bool, typer.Option("--time", help="Measure render times.")] = False,
    as_json: AsJson = False,
) -> None:
    """Layered renders of a scene, or (--time) per-asset render times and additivity."""
    from revi import render
    from revi.scene.scene import Scene

    if backend not in render.BACKENDS:
        raise typer.BadParameter(f"backend must be one of {render.BACKENDS}")
    scene = Scene.load(folder)
    picked = parse_frames(frames, scene.frames)
    ids = [a.id for a in scene.spec.assets]
    visible = ids if not only else [v.strip() for v in only.split(",") if v.strip()]
    unknown = sorted(set(visible) - set(ids))
    if unknown:
        raise typer.BadParameter(f"--only names assets not in the scene: {unknown}")
    if out is None and not time:
        raise typer.BadParameter("--out is needed unless --time is given")
    with render.open(scene, parse_size(size) if size else None, backend=backend) as session:
        if not time:
            written = write_frames(session, picked, visible, out, video=video, fps=scene.fps)
            typer.echo(f"wrote {written}")
            return
        from revi.render.timing import time_scene

        report = time_scene(session, visible, list(picked))
    if as_json:
        print_json(report)
        return
    for a, t in report["per_asset"].items():
        typer.echo(f"{a:<16} {t['median_ms']:8.1f} ms (p90 {t['p90_ms']:.1f})")
    typer.echo(
        f"{'scene':<16} {report['scene']['median_ms']:8.1f} ms; additivity "
        f"error mean {report['additivity']['mean_error']:.1%}"
    )


def write_frames(
    session: RenderSession,
    frames: Iterable[int],
    visible: Sequence[str],
    out: Path,
    video: bool = False,
    fps: int = 60,
) -> Path:
    """Render `visible` at each frame; PNGs into folder `out`, or an mp4 at path `out`."""
    from PIL import Image

    from revi.codec.frames import write_mp4

    frames = list(frames)
    if not video:
        out.mkdir(parents=True, exist_ok=True)
        for f in frames:
            Image.fromarray(session.render(f, visible=visible).rgb).save(out / f"frame_{f:05d}.png")
        return out
    return write_mp4((session.render(f, visible=visible).rgb for f in frames), out, fps)
