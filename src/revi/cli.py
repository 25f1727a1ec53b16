"""The `revi` command."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from revi.codec.errors import CodecError
from revi.scene.errors import GltfError, SceneError
from revi.stream.wire import ProtocolError, StreamError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="REVI: render-video streaming",
)
asset_app = typer.Typer(no_args_is_help=True, help="Inspect glTF assets.")
scene_app = typer.Typer(no_args_is_help=True, help="Make, import and inspect scenes.")
app.add_typer(asset_app, name="asset")
app.add_typer(scene_app, name="scene")
weights_app = typer.Typer(no_args_is_help=True, help="Compaction of control weights.")
app.add_typer(weights_app, name="weights")
estimate_app = typer.Typer(no_args_is_help=True, help="Estimators of b_vid and c.")
app.add_typer(estimate_app, name="estimate")

USER_ERRORS = (GltfError, SceneError, CodecError, ProtocolError, StreamError)


def _print_json(obj: object) -> None:
    typer.echo(json.dumps(obj, indent=2, sort_keys=True))


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise typer.BadParameter(f"size must look like 640x360, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise typer.BadParameter("size must be positive")
    return w, h


@asset_app.command("inspect")
def asset_inspect(
    file: Path,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """What a glTF asset carries: joints, control dims, morphs, animations."""
    from revi.scene import load_asset
    from revi.scene.inspect import asset_info

    info = asset_info(load_asset(file)).to_json()
    if as_json:
        _print_json(info)
        return
    for key, value in info.items():
        if key != "animations":
            typer.echo(f"{key:>14}: {value}")
    for a in info["animations"]:
        typer.echo(f"{'animation':>14}: {a['name']} ({a['frames']} keys, {a['seconds']:.3f} s)")


@scene_app.command("inspect")
def scene_inspect(
    folder: Path,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """The assets of a scene and, per interval, each one's mean distance and in-view share."""
    from revi.scene.inspect import scene_report
    from revi.scene.scene import Scene

    report = scene_report(Scene.load(folder), folder)
    if as_json:
        _print_json(report)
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


@scene_app.command("import")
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
) -> None:
    """A scene from your own glTF assets, each playing its first animation."""
    from revi.scene.importer import import_scene

    if camera not in ("still", "orbit", "orbit-zoom"):
        raise typer.BadParameter("camera must be still, orbit or orbit-zoom")
    scene = import_scene(
        files,
        background=None if background == "none" else background,
        camera=camera,
        seconds=seconds,
        fps=fps,
        size=_parse_size(size),
    )
    scene.save(out)
    typer.echo(f"wrote {out / 'scene.json'} with {len(scene.assets)} assets")


@scene_app.command("make")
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
    width, height = _parse_size(size)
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
        first = exc.errors()[0]
        raise typer.BadParameter(f"{'.'.join(map(str, first['loc']))}: {first['msg']}") from None
    scene = write_scene(clip, out)
    typer.echo(f"wrote {out} ({len(scene.assets)} assets, {scene.frames} frames)")


@scene_app.command("suite")
def scene_suite(
    out: Annotated[Path | None, typer.Option(help="Folder for the suite.")] = None,
    scale: Annotated[str, typer.Option(help="full | small (quick, for 2-core machines)")] = "full",
    list_only: Annotated[bool, typer.Option("--list", help="Print the clip specs only.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The paper's 26-clip suite across the TPV, FPV and VR scenarios."""
    from rich.progress import Progress

    from revi.scene.scenarios import SCALES, suite_clips, write_suite

    if scale not in SCALES:
        raise typer.BadParameter(f"scale must be one of {sorted(SCALES)}")
    if list_only:
        clips = [c.model_dump() for c in suite_clips(scale)]
        if as_json:
            _print_json(clips)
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


def _parse_frames(text: str | None, total: int) -> range:
    if not text:
        return range(total)
    try:
        a, _, b = text.partition(":")
        start, stop = int(a or 0), int(b) if b else total
    except ValueError:
        raise typer.BadParameter(f"frames must look like A:B, got {text!r}") from None
    if not 0 <= start < stop <= total:
        raise typer.BadParameter(f"frames {text!r} outside the clip's 0:{total}")
    return range(start, stop)


@app.command("render")
def render_cmd(
    folder: Path,
    out: Annotated[Path | None, typer.Option(help="PNG folder, or the .mp4 with --video.")] = None,
    frames: Annotated[str | None, typer.Option(help="A:B, a frame range (default: all).")] = None,
    only: Annotated[str | None, typer.Option(help="Comma-separated asset ids to draw.")] = None,
    backend: str = "pygfx",
    size: Annotated[str | None, typer.Option(help="WxH (default: the scene's).")] = None,
    video: Annotated[bool, typer.Option(help="Write an mp4 (H.264) instead of PNGs.")] = False,
    time: Annotated[bool, typer.Option("--time", help="Measure render times.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Layered renders of a scene, or (--time) per-asset render times and additivity."""
    from revi import render
    from revi.scene.scene import Scene

    if backend not in render.BACKENDS:
        raise typer.BadParameter(f"backend must be one of {render.BACKENDS}")
    scene = Scene.load(folder)
    picked = _parse_frames(frames, scene.frames)
    ids = [a.id for a in scene.spec.assets]
    visible = ids if not only else [v.strip() for v in only.split(",") if v.strip()]
    unknown = sorted(set(visible) - set(ids))
    if unknown:
        raise typer.BadParameter(f"--only names assets not in the scene: {unknown}")
    session = render.open(scene, _parse_size(size) if size else None, backend=backend)
    if time:
        from revi.render.timing import time_scene

        report = time_scene(session, visible, list(picked))
        if as_json:
            _print_json(report)
        else:
            for a, t in report["per_asset"].items():
                typer.echo(f"{a:<16} {t['median_ms']:8.1f} ms (p90 {t['p90_ms']:.1f})")
            typer.echo(
                f"{'scene':<16} {report['scene']['median_ms']:8.1f} ms; additivity "
                f"error mean {report['additivity']['mean_error']:.1%}"
            )
        return
    if out is None:
        raise typer.BadParameter("--out is needed unless --time is given")
    from revi.render.output import write_frames

    written = write_frames(session, picked, visible, out, video=video, fps=scene.fps)
    typer.echo(f"wrote {written}")


@app.command()
def encode(
    source: Annotated[Path, typer.Argument(help="A folder of PNG frames, or a video.")],
    target_vmaf: float = 95.0,
    interval: int = 120,
    fps: int = 60,
    preset: str = "ultrafast",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Visually-lossless HEVC (low-latency recipe) per interval: CRF, kbps, VMAF."""
    import time as clock

    from revi.codec.frames import read_frames
    from revi.codec.quality import visually_lossless
    from revi.codec.video import HevcEncoder, Recipe

    frames = read_frames(source)
    h, w = frames[0].shape[:2]
    frames = [f[: h - h % 2, : w - w % 2] for f in frames]  # 4:2:0 needs even sizes
    recipe = Recipe(preset=preset, gop=interval)
    rows = []
    for k, start in enumerate(range(0, len(frames), interval)):
        chunk = frames[start : start + interval]
        r = visually_lossless(chunk, fps, target_vmaf, recipe)
        rows.append(
            {
                "interval": k,
                "crf": r.crf,
                "kbps": round(r.kbps, 2),
                "vmaf": round(r.vmaf, 3),
                "hit_limit": r.hit_limit,
            }
        )
    t0 = clock.perf_counter()
    HevcEncoder(frames[0].shape[1], frames[0].shape[0], fps, recipe).encode_all(frames)
    speed = len(frames) / (clock.perf_counter() - t0)
    seconds = len(frames) / fps
    total_kbits = sum(
        r["kbps"] * min(interval, len(frames) - r["interval"] * interval) / fps for r in rows
    )
    report = {
        "intervals": rows,
        "frames": len(frames),
        "kbps": round(total_kbits / seconds, 2),
        "encode_fps": round(speed, 1),
    }
    if as_json:
        _print_json(report)
        return
    for r in rows:
        typer.echo(f"interval {r['interval']}: crf {r['crf']}, {r['kbps']} kbps, vmaf {r['vmaf']}")
    typer.echo(
        f"total {report['kbps']} kbps over {len(frames)} frames; encode {report['encode_fps']} fps"
    )


@app.command("vmaf")
def vmaf_cmd(
    reference: Path,
    distorted: Path,
    fps: int = 60,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """VMAF (libvmaf, standard model), PSNR and SSIM of DISTORTED against REFERENCE."""
    from revi.codec.frames import read_frames
    from revi.codec.quality import libvmaf_scores, psnr

    ref, dist = read_frames(reference), read_frames(distorted)
    scores = libvmaf_scores(dist, ref, fps)
    report = {
        "vmaf_mean": round(scores["vmaf"].mean, 3),
        "vmaf_min": round(scores["vmaf"].min, 3),
        "psnr": round(psnr(dist, ref).mean, 3),
        "ssim": round(scores["ssim"].mean, 5),
        "frames": len(ref),
    }
    if as_json:
        _print_json(report)
    else:
        for key, value in report.items():
            typer.echo(f"{key:>10}: {value}")


@app.command()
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
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Replay control policies on a trace: bitrate saving vs full cloud, client time."""
    from revi.control.simulate import POLICIES, sweep, synthetic_trace
    from revi.control.simulate import simulate as run
    from revi.control.trace import Trace

    try:
        data = synthetic_trace(seed) if trace == "synthetic" else Trace.load(trace)
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None
    if occlusion:
        from revi.control.simulate import occlusion_report

        report = [occlusion_report(data, round(0.1 * i, 1), order) for i in range(1, 10)]
        if as_json:
            _print_json(report)
        else:
            for r in report:
                typer.echo(
                    f"target {r['target']}: occlusion-aware saves "
                    f"{r['mean_saving_over_prefixes']:.1%} over prefixes"
                )
        return
    if target == "sweep":
        # The paper's sweep of client time targets, 0.05 to 0.85 (Figs. 5 and 7).
        rows = sweep(data, [round(0.05 + 0.1 * i, 2) for i in range(9)], order, k)
        if as_json:
            _print_json(rows)
            return
        typer.echo(f"{'target':>6} " + " ".join(f"{p:>18}" for p in POLICIES))
        for row in rows:
            cells = [f"{row[p]['saving']:7.1%} @ c={row[p]['client_c']:.2f}" for p in POLICIES]
            typer.echo(f"{row['target']:>6} " + " ".join(f"{c:>18}" for c in cells))
        return
    value = target if target in ("step", "triangle", "sine", "sawtooth") else float(target)
    policies = POLICIES if policy == "all" else (policy,)
    try:
        results = [run(data, p, value, order, k, tracker, dither) for p in policies]
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None
    report = [
        {
            "policy": r.policy,
            "bitrate_saving": round(r.bitrate_saving, 4),
            "mean_client_c": round(r.mean_client_c, 4),
            "tracking_error": round(r.tracking_error, 4),
        }
        for r in results
    ]
    if as_json:
        _print_json(report)
    else:
        for r in report:
            typer.echo(
                f"{r['policy']:>10}: saving {r['bitrate_saving']:.1%}, client "
                f"{r['mean_client_c']:.2f}, tracking error {r['tracking_error']:.3f}"
            )


@weights_app.command("train")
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
    from revi.compaction.models import ComposableAutoencoder, make_model

    weights = load_weights(data)
    if model == "composable-paper":
        m = ComposableAutoencoder.paper_exact(d_max=dmax, epochs=epochs, seed=seed)
    else:
        kwargs = {} if model == "pca" else {"epochs": epochs, "seed": seed}
        m = make_model(model, dmax, **kwargs)
    m.fit(weights.train).save(out)
    typer.echo(f"wrote {out} ({model}, n={weights.train.shape[1]}, d_max={dmax})")


@weights_app.command("curve")
def weights_curve(
    models: Annotated[list[Path], typer.Argument(help="Model files.")],
    data: str = "rig",
    plot: Annotated[Path | None, typer.Option(help="Write the curves as a PNG.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Held-out MSE at every d = 1..d_max for each model (the paper's Fig. 3a)."""
    from revi.compaction.data import load_weights
    from revi.compaction.models import load_model, mse_curve

    test = load_weights(data).test
    curves = {}
    for path in models:
        m = load_model(path)
        curves[path.stem] = mse_curve(m, test, range(1, m.d_max + 1))
    if plot:
        _plot_curves(curves, plot)
    if as_json:
        _print_json({k: {str(d): v for d, v in c.items()} for k, c in curves.items()})
        return
    for name, c in curves.items():
        picks = [d for d in (1, 2, 5, 10, 20, 40, 80) if d in c]
        typer.echo(f"{name:>20}: " + ", ".join(f"d={d} {c[d]:.2e}" for d in picks))


@weights_app.command("rate")
def weights_rate(
    data: Annotated[str, typer.Argument(help="avatar (a kit head, per vertex) or a glTF file")],
    model: Annotated[Path, typer.Option(help="A model trained on the same data.")],
    q: float = 95.0,
    frames: Annotated[int, typer.Option(help="Held-out frames to judge on.")] = 60,
    size: str = "256x256",
    plot: Annotated[Path | None, typer.Option(help="Write the VMAF curve as a PNG.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The smallest d whose render is visually lossless (VMAF >= q): Fig. 3b."""
    from revi.compaction.data import load_asset_weights
    from revi.compaction.models import load_model
    from revi.compaction.rate import rate_search

    asset, weights = load_asset_weights(data)
    test = weights.test[:: max(1, len(weights.test) // frames)][:frames]
    r = rate_search(asset, load_model(model), test, q=q, size=_parse_size(size))
    report = {
        "d": r.d,
        "n": r.n,
        "compaction": round(r.compaction, 2),
        "kbps": round(r.kbps, 2),
        "vmaf": round(r.vmaf, 3),
        "hit_limit": r.hit_limit,
        "curve": [[d, round(v, 3)] for d, v in sorted(r.curve)],
    }
    if plot:
        _plot_vmaf(report["curve"], q, plot)
    if as_json:
        _print_json(report)
    else:
        typer.echo(
            f"d={r.d} of n={r.n} ({r.compaction:.1f}x), VMAF {r.vmaf:.2f}, {r.kbps:.1f} kbps"
        )


def _save_plot(path: Path, title: str, xlabel: str, ylabel: str, draw) -> None:
    """One matplotlib figure, drawn by `draw(ax)`, saved as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    draw(ax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _plot_vmaf(curve: list, q: float, path: Path) -> None:
    def draw(ax):
        ax.plot([c[0] for c in curve], [c[1] for c in curve], "o-")
        ax.axhline(q, linestyle="--", color="grey")
        ax.set_xscale("log")

    _save_plot(path, "Perceptual rate search (Fig. 3b)", "latent dimensions d", "VMAF", draw)


def _plot_curves(curves: dict, path: Path) -> None:
    def draw(ax):
        for name, c in curves.items():
            ax.semilogy(list(c), list(c.values()), label=name)
        ax.legend()

    title = "Compaction of control weights (Fig. 3a)"
    _save_plot(path, title, "latent dimensions d", "held-out MSE", draw)


@app.command()
def serve(
    scene_dir: Annotated[Path, typer.Argument(help="The scene folder to stream.")],
    host: str = "127.0.0.1",
    port: Annotated[int, typer.Option(help="0: any free port (printed).")] = 8765,
    token: Annotated[str | None, typer.Option(help="Require this session token.")] = None,
    crf: Annotated[int | None, typer.Option(help="Fixed CRF (default: VMAF search).")] = None,
    target_vmaf: float = 95.0,
    refresh: Annotated[int, typer.Option(help="Intervals per manifest.")] = 1,
    request_timeout: Annotated[float, typer.Option(help="Seconds to wait for a request.")] = 30.0,
    estimator: Annotated[
        Path | None, typer.Option(help="b_vid and c from this estimator (REVI w/ RF).")
    ] = None,
) -> None:
    """The REVI server: manifests, server-set video, client-set weights over WebSocket."""
    from revi.stream.server import ServerConfig
    from revi.stream.server import serve as run
    from revi.stream.session import StreamOptions

    options = StreamOptions(
        target_vmaf=target_vmaf,
        crf=crf,
        refresh=refresh,
        estimator=str(estimator) if estimator else None,
    )
    run(ServerConfig(scene_dir, host, port, token, request_timeout, options))


@app.command()
def play(
    url: Annotated[str, typer.Argument(help="ws://HOST:PORT of a revi server.")],
    scene: Annotated[Path, typer.Option(help="The client's own copy of the scene folder.")],
    out: Annotated[Path, typer.Option(help="Folder for composite.mp4, metrics, summary.")],
    mode: Annotated[str, typer.Option(help="client-foreground | client-background")] = (
        "client-background"
    ),
    target_time: Annotated[float | None, typer.Option(help="Theta: normalised client time.")] = (
        None
    ),
    target_kbps: Annotated[float | None, typer.Option(help="A bitrate target instead.")] = None,
    token: str | None = None,
    realtime: Annotated[bool, typer.Option(help="Pace at fps; late frames skipped.")] = False,
    tracker: str = "moving-average",
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """A REVI client: decides the split per interval, renders its set, composes."""
    from revi.stream.client import PlayOptions
    from revi.stream.manifest import MODE_ORDER
    from revi.stream.play import play as run

    if mode not in MODE_ORDER:
        raise typer.BadParameter(f"mode must be one of {sorted(MODE_ORDER)}, got {mode!r}")
    if target_time is not None and target_kbps is not None:
        raise typer.BadParameter("give --target-time or --target-kbps, not both")
    if target_time is None and target_kbps is None:
        target_time = 0.5
    options = PlayOptions(mode, target_time, target_kbps, realtime, tracker)
    summary = run(url, scene, out, options, token)
    if json_out:
        _print_json(summary)
    else:
        typer.echo(_headline(summary))


def _headline(s: dict) -> str:
    return (
        f"{s['scene']} {s['mode']}: {s['mean_kbps']:.0f} kbps vs full cloud "
        f"{s['full_cloud_kbps']:.0f} (saving {100 * s['bitrate_saving']:.1f}%), client time "
        f"{s['mean_client_time']:.2f} of the full render, VMAF {s['vmaf']:.1f}, "
        f"k per interval {s['k']}"
    )


@app.command()
def profile(
    path: Annotated[Path, typer.Argument(help="A scene folder, or a suite of them.")],
    out: Annotated[Path, typer.Option(help="The trace folder (resumes what is there).")],
    executor: Annotated[str, typer.Option(help="local (processes) | ray")] = "local",
    workers: int = 1,
    address: Annotated[str | None, typer.Option(help="Ray cluster: auto | HOST:PORT")] = None,
    estimator: Annotated[
        Path | None, typer.Option(help="Fill c_pred, kbps_pred from this estimator.")
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print counts as JSON.")] = False,
) -> None:
    """Measured outcomes of every split of every interval: the trace tables."""
    from revi.profile.run import profile as run

    counts = run(
        path, out, executor, workers, progress=not json_out, address=address, estimator=estimator
    )
    if json_out:
        _print_json(counts)
    else:
        typer.echo(
            f"{counts['measured']} shards measured, {counts['skipped']} already there, "
            f"{'complete: ' + str(out) if counts['complete'] else 'incomplete'}"
        )


@estimate_app.command("dataset")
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


@estimate_app.command("train")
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


@estimate_app.command("eval")
def estimate_eval(
    estimator: Annotated[Path, typer.Argument(help="An estimator file.")],
    data: Annotated[Path, typer.Option(help="Held-out dataset (other scenes).")],
    json_out: Annotated[bool, typer.Option("--json", help="Print the scores as JSON.")] = False,
) -> None:
    """MAE, R2 and bias per target, against the previous-interval baseline."""
    from revi.estimate.dataset import Dataset
    from revi.estimate.evaluate import evaluate
    from revi.estimate.models import Estimator

    report = evaluate(Estimator.load(estimator), Dataset.load(data))
    if json_out:
        _print_json(report)
        return
    for name in ("estimator", "previous_interval"):
        for target, s in report[name].items():
            typer.echo(
                f"{name:18s} {target:5s} MAE {s['mae']:9.2f}  R2 {s['r2']:6.3f}  "
                f"bias {s['bias']:+9.2f}"
            )


@app.command()
def schema(
    out: Annotated[Path, typer.Option(help="Where to write it.")] = Path(
        "docs/manifest.schema.json"
    ),
) -> None:
    """Write the manifest's JSON Schema."""
    from revi.stream.manifest import write_schema

    typer.echo(str(write_schema(out)))


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="Folder for the demo's outputs.")] = Path("runs/demo"),
    quick: Annotated[bool, typer.Option(help="A smaller, shorter run (about 2 min).")] = False,
) -> None:
    """The whole pipeline on the embedded default scene: serve, play twice, report."""
    from revi.demo import run_demo

    run_demo(out, quick)


def main() -> None:
    try:
        app()
    except USER_ERRORS as exc:
        typer.echo(f"revi: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
