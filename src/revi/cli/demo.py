"""`revi demo`: the whole pipeline on the embedded default scene."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def demo(
    out: Annotated[Path, typer.Option(help="Folder for the demo's outputs.")] = Path("runs/demo"),
    quick: Annotated[bool, typer.Option(help="A smaller, shorter run (about 2 min).")] = False,
    paper: Annotated[
        bool, typer.Option(help="Each run beside the paper's configuration (2 runs more).")
    ] = False,
) -> None:
    """The whole pipeline on the embedded default scene: serve, play, report."""
    from revi.experiments.demo import run_demo

    run_demo(out, quick, paper=paper)
