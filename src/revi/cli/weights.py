"""`revi weights`: compaction of control weights."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from revi.cli.common import AsJson, parse_size, print_json

app = typer.Typer(no_args_is_help=True, help="Compaction of control weights.")


@app.command("train")
def weights_train(
    out: Annotated[Path, typer.Option(help="Model file to write.")],
    data: Annotated[str, typer.Option(help="rig, or a glTF file with 2+ animations")] = "rig",
    model: Annotated[str, typer.Option(help="composable | composable-paper | pca | ae")] = (
        "composable"
    ),
    dmax: int = 80,
    epochs: int = 200,
    seed: int = 0,
) -> None:
    """Train a compaction model on the training sequences."""
    from revi.compaction.data import load_weights
    from revi.compaction.models import make_model

    weights = load_weights(data)
    kwargs = {} if model == "pca" else {"epochs": epochs, "seed": seed}
    make_model(model, dmax, **kwargs).fit(weights.train).save(out)
    typer.echo(f"wrote {out} ({model}, n={weights.train.shape[1]}, d_max={dmax})")


@app.command("curve")
def weights_curve(
    models: Annotated[list[Path], typer.Argument(help="Model files.")],
    data: str = "rig",
    plot: Annotated[Path | None, typer.Option(help="Write the curves as a PNG.")] = None,
    as_json: AsJson = False,
) -> None:
    """Held-out MSE at every d = 1..d_max for each model (the paper's Fig. 3a)."""
    from revi.compaction.data import load_weights
    from revi.compaction.models import held_out_curves

    curves = held_out_curves(models, load_weights(data).test)
    if plot:
        from revi.experiments.plots import plot_mse_curves

        plot_mse_curves(curves, plot)
    if as_json:
        print_json({k: {str(d): v for d, v in c.items()} for k, c in curves.items()})
        return
    for name, c in curves.items():
        picks = [d for d in (1, 2, 5, 10, 20, 40, 80) if d in c]
        typer.echo(f"{name:>20}: " + ", ".join(f"d={d} {c[d]:.2e}" for d in picks))


@app.command("rate")
def weights_rate(
    data: Annotated[str, typer.Argument(help="avatar (a kit head, per vertex) or a glTF file")],
    model: Annotated[Path, typer.Option(help="A model trained on the same data.")],
    q: float = 95.0,
    frames: Annotated[int, typer.Option(help="Held-out frames to judge on.")] = 60,
    size: str = "256x256",
    plot: Annotated[Path | None, typer.Option(help="Write the VMAF curve as a PNG.")] = None,
    as_json: AsJson = False,
) -> None:
    """The smallest d whose render is visually lossless (VMAF >= q): Fig. 3b."""
    from revi.measure.rate import held_out_rate

    r = held_out_rate(data, model, q, frames, parse_size(size))
    report = r.to_json()
    if plot:
        from revi.experiments.plots import plot_rate_curve

        plot_rate_curve(report["curve"], q, plot)
    if as_json:
        print_json(report)
    else:
        typer.echo(
            f"d={r.d} of n={r.n} ({r.compaction:.1f}x), VMAF {r.vmaf:.2f}, {r.kbps:.1f} kbps"
        )
