"""`revi experiments`: the paper's experiments on the suite."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from revi.cli.common import AsJson, print_json

app = typer.Typer(no_args_is_help=True, help="The paper's experiments on the suite.")


@app.command("run")
def experiments_run(
    out: Annotated[Path, typer.Option(help="The experiments' folder (resumes what is there).")],
    scale: Annotated[str, typer.Option(help="small | medium | paper")] = "small",
    executor: Annotated[str, typer.Option(help="local (processes) | ray")] = "local",
    workers: int = 1,
    address: Annotated[str | None, typer.Option(help="Ray cluster: auto | HOST:PORT")] = None,
    seed: int = 0,
    as_json: AsJson = False,
) -> None:
    """Profile what is missing of the suite, then regenerate Figs. 1, 3, 5 and 6 and a
    report.html beside the paper's figures."""
    from revi.experiments.reproduce import run_experiments

    try:
        result = run_experiments(
            scale, out, executor, workers, address, progress=not as_json, seed=seed
        )
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None
    if as_json:
        print_json(result)
    elif result["complete"]:
        typer.echo(f"wrote {result['report']}")
    else:
        p = result["profile"]
        typer.echo(f"profile incomplete: {p['measured']} measured of {p['shards']}; run again")
