"""`revi simulate`: control policies replayed on traces."""

from __future__ import annotations

from typing import Annotated

import typer

from revi.cli.common import AsJson, print_json


def simulate(
    trace: Annotated[str, typer.Argument(help="A trace folder, or 'synthetic'.")],
    policy: Annotated[
        str, typer.Option(help="revi-rf | revi-norf | fixed-k | oracle | all")
    ] = "all",
    target: Annotated[
        str, typer.Option(help="A number, step|triangle|sine|sawtooth, or sweep")
    ] = "sweep",
    order: str = "nearest-first",
    k: int = 2,
    tracker: str = "moving-average",
    dither: Annotated[bool, typer.Option(help="Dither between neighbouring splits.")] = False,
    occlusion: Annotated[bool, typer.Option(help="Occlusion-aware vs prefix kbps.")] = False,
    seed: int = 0,
    as_json: AsJson = False,
) -> None:
    """Replay control policies on a trace: bitrate saving vs full cloud, client time."""
    from revi.experiments import simulate as sim
    from revi.experiments.simulate import POLICIES

    try:
        data = sim.load_trace(trace, seed)
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None
    if occlusion:
        report = sim.occlusion_sweep(data, order)
        if as_json:
            print_json(report)
        else:
            for r in report:
                typer.echo(
                    f"target {r['target']}: occlusion-aware saves "
                    f"{r['mean_saving_over_prefixes']:.1%} over prefixes"
                )
        return
    if target == "sweep":
        rows = sim.target_sweep(data, order, k)
        if as_json:
            print_json(rows)
            return
        typer.echo(f"{'target':>6} " + " ".join(f"{p:>18}" for p in POLICIES))
        for row in rows:
            cells = [f"{row[p]['saving']:7.1%} @ c={row[p]['client_c']:.2f}" for p in POLICIES]
            typer.echo(f"{row['target']:>6} " + " ".join(f"{c:>18}" for c in cells))
        return
    value = _number(target)
    try:
        report = sim.policy_reports(data, policy, value, order, k, tracker, dither)
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None
    if as_json:
        print_json(report)
    else:
        for r in report:
            typer.echo(
                f"{r['policy']:>10}: saving {r['bitrate_saving']:.1%}, client "
                f"{r['mean_client_c']:.2f}, tracking error {r['tracking_error']:.3f}"
            )


def _number(text: str) -> float | str:
    """A number, or the text as given (the simulator names the shapes it knows)."""
    try:
        return float(text)
    except ValueError:
        return text
