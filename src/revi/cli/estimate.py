"""`revi estimate`: estimators of b_vid and c."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from revi.cli.common import AsJson, print_json

app = typer.Typer(no_args_is_help=True, help="Estimators of b_vid and c.")


@app.command("dataset")
def estimate_dataset(
    path: Annotated[Path, typer.Argument(help="A scene folder, or a suite of them.")],
    out: Annotated[Path, typer.Option(help="The dataset file (.npz).")],
    variants: Annotated[int, typer.Option(help="Alone clips per asset.")] = 4,
    intervals: Annotated[int, typer.Option(help="Intervals per clip (plus one).")] = 2,
    seed: int = 0,
) -> None:
    """Each asset alone over varied cameras and animations: features and targets."""
    from revi.estimate.dataset import build_dataset

    data = build_dataset(path, variants, intervals, seed=seed, progress=lambda n: None)
    data.save(out)
    typer.echo(f"{len(data.y)} samples from {len(set(data.clips))} clips: {out}")


@app.command("train")
def estimate_train(
    data: Annotated[Path, typer.Argument(help="A dataset from `revi estimate dataset`.")],
    out: Annotated[Path, typer.Option(help="The estimator file.")],
    model: Annotated[str, typer.Option(help="rf | svr | gbm")] = "rf",
    seed: int = 0,
) -> None:
    """Fit an estimator of (kbps, render ms)."""
    from revi.estimate.dataset import Dataset
    from revi.estimate.models import Estimator

    d = Dataset.load(data)
    Estimator(model, seed).fit(d.X, d.y).save(out)
    typer.echo(f"{model} on {len(d.y)} samples: {out}")


@app.command("eval")
def estimate_eval(
    estimator: Annotated[Path, typer.Argument(help="An estimator file.")],
    data: Annotated[Path, typer.Option(help="Held-out dataset (other scenes).")],
    as_json: AsJson = False,
) -> None:
    """MAE, R2 and bias per target, against the previous-interval baseline."""
    from revi.estimate.dataset import Dataset
    from revi.estimate.evaluate import evaluate
    from revi.estimate.models import Estimator

    report = evaluate(Estimator.load(estimator), Dataset.load(data))
    if as_json:
        print_json(report)
        return
    for name in ("estimator", "previous_interval"):
        for target, s in report[name].items():
            typer.echo(
                f"{name:18s} {target:5s} MAE {s['mae']:9.2f}  R2 {s['r2']:6.3f}  "
                f"bias {s['bias']:+9.2f}"
            )
