"""Figures as PNG files (matplotlib, no display): the one figure helper, and the plots of
the compaction experiments (the paper's Fig. 3)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def figure(path: Path, ncols: int = 1, figsize: tuple[float, float] = (6, 4)) -> Iterator:
    """(fig, axes) of one row of `ncols` plots at 100 dpi, saved to `path` as a PNG once
    the block has drawn them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=figsize, dpi=100)
    try:
        yield fig, axes
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)


def plot_mse_curves(curves: dict[str, dict[int, float]], path: Path) -> Path:
    """Held-out MSE against d, one line per model (Fig. 3a)."""
    with figure(path) as (_, ax):
        for name, c in curves.items():
            ax.semilogy(list(c), list(c.values()), label=name)
        ax.legend()
        ax.set(
            xlabel="latent dimensions d",
            ylabel="held-out MSE",
            title="Compaction of control weights (Fig. 3a)",
        )
    return path


def plot_rate_curve(curve: list, q: float, path: Path) -> Path:
    """VMAF against d as the rate search tried them, and the target q (Fig. 3b)."""
    with figure(path) as (_, ax):
        ax.plot([c[0] for c in curve], [c[1] for c in curve], "o-")
        ax.axhline(q, linestyle="--", color="grey")
        ax.set_xscale("log")
        ax.set(
            xlabel="latent dimensions d", ylabel="VMAF", title="Perceptual rate search (Fig. 3b)"
        )
    return path
