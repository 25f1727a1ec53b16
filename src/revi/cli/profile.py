"""`revi profile`: the trace tables."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from revi.cli.common import AsJson, print_json


def profile(
    path: Annotated[Path, typer.Argument(help="A scene folder, or a suite of them.")],
    out: Annotated[Path, typer.Option(help="The trace folder (resumes what is there).")],
    executor: Annotated[str, typer.Option(help="local (processes) | ray")] = "local",
    workers: int = 1,
    address: Annotated[str | None, typer.Option(help="Ray cluster: auto | HOST:PORT")] = None,
    estimator: Annotated[
        Path | None, typer.Option(help="Fill c_pred, kbps_pred from this estimator.")
    ] = None,
    as_json: AsJson = False,
) -> None:
    """Measured outcomes of every split of every interval: the trace tables."""
    from revi.profile.run import profile as run

    counts = run(
        path, out, executor, workers, progress=not as_json, address=address, estimator=estimator
    )
    if as_json:
        print_json(counts)
    else:
        typer.echo(
            f"{counts['measured']} shards measured, {counts['skipped']} already there, "
            f"{'complete: ' + str(out) if counts['complete'] else 'incomplete'}"
        )
