"""Figures as PNG files (matplotlib, no display): the one figure helper, and the plots of
the compaction experiments (the paper's Fig. 3)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def figure(
    path: Path, ncols: int = 1, figsize: tuple[float, float] = (6, 4), nrows: int = 1
) -> Iterator:
    """(fig, axes) of `nrows` rows of `ncols` plots at 100 dpi (axes a grid, [row][col],
    when nrows > 1), saved to `path` as a PNG once the block has drawn them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, dpi=100, squeeze=nrows == 1)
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


def plot_prefix_curves(rows: list[dict], path: Path) -> Path:
    """Fig. 1 for every TPV clip: kbps (share of the full cloud) against client time,
    one panel per mode and background, one line per camera, k at the points."""
    backgrounds = sorted({r["clip"].split("-")[1] for r in rows})
    modes = sorted({r["mode"] for r in rows})
    size = (4.2 * len(backgrounds), 3.6 * len(modes))
    with figure(path, len(backgrounds), size, nrows=len(modes)) as (fig, axes):
        for i, mode in enumerate(modes):
            for j, bg in enumerate(backgrounds):
                ax = axes[i][j]
                clips = sorted({r["clip"] for r in rows if r["clip"].split("-")[1] == bg})
                for clip in clips:
                    line = sorted(
                        (r for r in rows if r["clip"] == clip and r["mode"] == mode),
                        key=lambda r: r["k"],
                    )
                    x = [r["client_c"] for r in line]
                    y = [r["kbps_share"] for r in line]
                    ax.plot(x, y, "o-", markersize=3, label=clip.split("-", 2)[2])
                    for r in line:
                        ax.annotate(str(r["k"]), (r["client_c"], r["kbps_share"]), fontsize=6)
                ax.set(title=f"{bg}, {mode}", xlabel="client time / full render")
                ax.set_ylabel("kbps / full cloud")
                ax.set_ylim(bottom=0)
                ax.legend(fontsize=7)
        fig.suptitle("Every prefix split (Fig. 1): k assets on the client")
    return path


def plot_policy_sweep(rows: list[dict], setting: str, path: Path) -> Path:
    """Fig. 5 for one setting: client time against bitrate saving per policy, one
    point per target, one panel per mode (bottom right is best)."""
    modes = ("client-foreground", "client-background")
    with figure(path, ncols=2, figsize=(11, 4.2)) as (_, axes):
        for ax, mode in zip(axes, modes, strict=True):
            at = [r for r in rows if r["setting"] == setting and r["mode"] == mode]
            for policy in dict.fromkeys(r["policy"] for r in at):
                line = sorted((r for r in at if r["policy"] == policy), key=lambda r: r["target"])
                style = "o-" if policy.startswith(("REVI", "oracle")) else "x--"
                ax.plot(
                    [100 * r["saving"] for r in line],
                    [r["client_c"] for r in line],
                    style,
                    markersize=4,
                    label=policy,
                )
            ax.set(
                title=f"{setting.upper()}, {mode}",
                xlabel="bitrate saving vs full cloud (%)",
                ylabel="mean client time / full render",
            )
            ax.legend(fontsize=7)
    return path


def plot_tracking(series: dict, path: Path) -> Path:
    """Fig. 6: each target shape (dashed) and what REVI measured under it (solid), for
    the time budget (moving average, Kalman, the hard deadline) and its kbps dual."""
    shapes = sorted({key[1] for key in series}, key=["step", "triangle", "sine", "sawtooth"].index)
    with figure(path, len(shapes), (4 * len(shapes), 6.5), nrows=2) as (fig, axes):
        for j, shape in enumerate(shapes):
            for i, budget in enumerate(("time", "kbps")):
                ax = axes[i][j]
                runs = [("moving-average", False), ("kalman", False)]
                lines = [((budget, shape, t, d), t) for t, d in runs]
                if budget == "time":
                    lines.append((("deadline", shape, "moving-average", False), "deadline"))
                target = series[lines[0][0]][0]
                ax.plot(target, "g--", label="target")
                for key, label in lines:
                    ax.plot(series[key][1], label=label, linewidth=1)
                unit = "client time" if budget == "time" else "kbps / full cloud"
                ax.set(title=f"{shape}, {budget} budget", xlabel="interval", ylabel=unit)
                ax.legend(fontsize=7)
        fig.suptitle("Time-varying targets (Fig. 6), TPV client-foreground, REVI w/o RF")
    return path
