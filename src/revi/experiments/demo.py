"""`make demo`: the whole REVI pipeline on the embedded default scene.

It generates a third-person scene (the kit's room, 9 characters, an orbiting camera) and
the same cast under a still camera, serves each with `revi serve` on a free loopback port,
and runs `revi play`: client-background at Theta = 0.5 on the orbit, client-foreground at
Theta = 0.4 on the still camera; with PAPER=1 each twice, with our server and with the
paper's configuration (`revi serve --paper`: coded mask, the full scene's CRF, prices of
assets alone; `revi play --no-ceiling`: the paper's AIMD, and with the coded mask the
prefix splits), so each gain can be attributed. Then it measures every prefix split of the orbit
scene in both orders (the paper's Fig. 1, `revi.experiments.tradeoff`) and draws its runs
on the same axes. Last, one live session in real time (`revi play --realtime`) beside the
plain full cloud at the same rate (`revi.experiments.realtime`: a rate this machine
sustains, measured first): late frames, stalls, latency and the server's CPU against the
full cloud's. runs/demo/report.html has the tables, the per-interval plots, the figures,
the live timing and the composite videos. QUICK=1 runs a smaller, shorter version.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from revi.scene.inspect import scene_report
from revi.scene.scenarios import ClipSpec, make_scene
from revi.scene.state import SceneState, compute_state
from revi.stream.evaluate import RunSummary


@dataclass(frozen=True)
class DemoRun:
    name: str
    mode: str
    theta: float
    camera: str
    paper: bool = False  # the paper's configuration (`serve --paper`, `play --no-ceiling`)


@dataclass(frozen=True)
class DemoPlan:
    clip: ClipSpec
    runs: tuple[DemoRun, ...]
    tradeoff: bool = True  # Fig. 1 of the demo scene
    live: bool = True  # REVI and the plain full cloud in real time, on the first camera


# Client-background on the orbiting camera; client-foreground where it pays: a still
# camera, on which the characters, not the background, carry the bits. With `paper`,
# each beside the paper's configuration (two runs more: about 2.5 minutes here, which
# put the demo over its 8: 10 min 18 s with them in the host's slower spell).
RUNS = (
    DemoRun("background-0.5", "client-background", 0.5, "orbit"),
    DemoRun("foreground-0.4-still", "client-foreground", 0.4, "still"),
)
PAPER_RUNS = tuple(
    r for run in RUNS for r in (run, replace(run, name=f"{run.name}-paper", paper=True))
)
# The embedded default: 6 s at 30 fps in 5 intervals of 1.2 s, 320x180 (four runs and a
# Fig. 1 in 401 s here, the codebooks fitted once for all of them; 690-830 s when every
# server fitted its own).
DEMO = DemoPlan(
    ClipSpec(
        name="demo",
        scenario="tpv",
        background="room",
        camera="orbit",
        characters=9,
        seconds=6.0,
        fps=30,
        width=320,
        height=180,
        seed=7,
        interval=36,
    ),
    runs=RUNS,
)
# QUICK=1: the same scene, 4 s in 4 intervals of 1 s, 160x90.
QUICK = DemoPlan(
    DEMO.clip.model_copy(update={"seconds": 4.0, "width": 160, "height": 90, "interval": 30}),
    runs=RUNS,
)


def _boxes_overlay(rgba: np.ndarray, state: SceneState, row: int) -> Image.Image:
    img = Image.fromarray(rgba).convert("RGB")
    draw = ImageDraw.Draw(img)
    for track in state.assets.values():
        if track.kind == "background" or not track.in_view[row]:
            continue
        x0, y0, x1, y1 = (float(v) for v in track.screen_box[row])
        draw.rectangle([x0, y0, x1, y1], outline=(255, 220, 0), width=2)
        draw.text((x0 + 3, y0 + 2), f"{track.id} {track.distance[row]:.1f} m", fill=(255, 255, 0))
    return img


def _checkerboard(layer_rgba: np.ndarray) -> np.ndarray:
    """A transparent layer shown over a grey checkerboard, as image editors do."""
    h, w = layer_rgba.shape[:2]
    y, x = np.mgrid[0:h, 0:w]
    board = np.where(((x // 8 + y // 8) % 2)[..., None] == 0, 200, 140).astype(np.uint8)
    alpha = layer_rgba[..., 3:4] > 0
    return np.where(alpha, layer_rgba[..., :3], np.repeat(board, 3, axis=2))


def _composites(session, scene, state, frame: int, path: Path) -> dict:
    """Both compositing modes at `frame`, two nearest characters split off; one row each:
    server layer | client layer | composite | reference. Returns their PSNR (dB)."""
    from revi.codec.quality import psnr
    from revi.control.split import MODES, mode_split
    from revi.render.view import compose_uncompressed, split_view

    row = int(np.flatnonzero(state.frames == frame)[0])
    order = state.by_distance(row)
    background = [a.id for a in scene.spec.assets if a.kind == "background"]
    ids = [a.id for a in scene.spec.assets]
    dynamic = [a for a in ids if scene.assets[a].layout.dims]
    reference = session.render(frame).rgb
    rows, scores = [], {}
    for mode in MODES:
        client, server = mode_split(order, background, 2, mode)
        view = split_view(ids, background, dynamic, client, server)
        comp = compose_uncompressed(session, frame, view)
        rows.append(
            np.concatenate(
                [
                    _checkerboard(comp.server.rgba),
                    _checkerboard(comp.client.rgba),
                    comp.frame,
                    reference,
                ],
                axis=1,
            )
        )
        scores[mode] = round(psnr([comp.frame], [reference]).mean, 2)
    Image.fromarray(np.concatenate(rows, axis=0)).save(path)
    return {"frame": frame, "client_or_server_nearest": 2, "psnr_db": scores}


def write_demo_scene(out: Path, plan: DemoPlan) -> Path:
    """The scene folder, plus scene.glb, preview.png (first, middle, last frame),
    state.png (screen boxes), composite.png (both modes' layers) and report.json."""
    from revi import render

    out.mkdir(parents=True, exist_ok=True)
    scene = make_scene(plan.clip)
    scene.save(out / "scene")
    scene.export_glb(out / "scene.glb")
    state = compute_state(scene)
    picks = [0, scene.frames // 2, scene.frames - 1]
    with render.open(scene) as session:
        frames = [session.render(f).rgba for f in picks]
        composites = _composites(session, scene, state, picks[1], out / "composite.png")
    Image.fromarray(np.concatenate([f[..., :3] for f in frames], axis=1)).save(out / "preview.png")
    _boxes_overlay(frames[1], state, picks[1]).save(out / "state.png")
    report = scene_report(scene, out / "scene")
    report["composites"] = composites
    (out / "report.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    return out / "scene"


def run_demo(
    out: Path, quick: bool = False, plan: DemoPlan | None = None, paper: bool = False
) -> dict:
    """The demo (`plan` overrides the embedded default, e.g. for a tiny test run; `paper`
    adds the paper's configuration beside each run)."""
    from revi.experiments.stream_report import headline, plot_run, plot_timing, write_html

    plan = plan or (QUICK if quick else DEMO)
    if paper:
        plan = replace(plan, runs=PAPER_RUNS)
    started = time.perf_counter()
    scene_dir = write_demo_scene(out, plan)
    clip = plan.clip
    print(
        f"scene: {scene_dir} ({clip.characters} characters and the {clip.background}, "
        f"{clip.width}x{clip.height}, {clip.seconds:g} s at {clip.fps} fps, "
        f"intervals of {clip.interval} frames)",
        flush=True,
    )
    scenes = {clip.camera: scene_dir}
    summaries, folders = {}, {}
    for run in plan.runs:
        if run.camera not in scenes:  # the same cast and motion, another camera
            other = make_scene(clip.model_copy(update={"camera": run.camera}))
            scenes[run.camera] = other.save(out / f"scene-{run.camera}")
        t0 = time.perf_counter()
        summaries[run.name] = _play(scenes[run.camera], out / run.name, run, out / "reference")
        folders[run.name] = out / run.name
        server = "the paper's configuration" if run.paper else "ours"
        title = f"{run.name}: {run.mode}, target {run.theta}, {server}"
        plot_run(folders[run.name], title)
        plot_timing(folders[run.name], title)
        took = time.perf_counter() - t0
        print(f"{run.name} ({took:.0f} s): {headline(summaries[run.name])}", flush=True)
    figures = {}
    if plan.tradeoff:  # the demo scene's (a minute here; the still one's would be another)
        t0, camera = time.perf_counter(), clip.camera
        runs = {
            r.name: (summaries[r.name].mean_client_time, summaries[r.name].mean_kbps)
            for r in plan.runs
            if r.camera == camera
        }
        figures[camera] = _tradeoff(scene_dir, out / f"tradeoff-{camera}", runs, camera)
        print(f"Fig. 1, {camera} camera ({time.perf_counter() - t0:.0f} s)", flush=True)
    live = None
    if plan.live:
        t0 = time.perf_counter()
        live = _live(scene_dir, out, summaries, folders)
        print(f"live, {live['fps']} fps ({time.perf_counter() - t0:.0f} s): {live}", flush=True)
    note = (
        f"Scene: the kit's {clip.background} with {clip.characters} characters, "
        f"{clip.width}x{clip.height}, {clip.seconds:g} s at {clip.fps} fps, intervals "
        f"of {clip.interval} frames; server and client on one machine (127.0.0.1), "
        "virtual time, but for the live runs."
    )
    pairs = [
        (r.name, p.name)
        for r in plan.runs
        for p in plan.runs
        if not r.paper and p.paper and (r.mode, r.theta, r.camera) == (p.mode, p.theta, p.camera)
    ]
    write_html(out / "report.html", folders, note, pairs, figures, live)
    total = time.perf_counter() - started
    print(f"wrote {out / 'report.html'} in {total:.0f} s")
    return {"seconds": total, "runs": summaries, "live": live}


LIVE_REVI, LIVE_FULL_CLOUD = "live-background-0.5", "live-full-cloud"


def _live(scene_dir: Path, out: Path, summaries: dict, folders: dict) -> dict:
    """The live pair at the rate this machine sustains (the full cloud first); its
    figures and REVI's ratios to the full cloud, as the report shows them."""
    from revi.experiments.realtime import calibrate, figures, live_pair, ratios
    from revi.experiments.stream_report import plot_run, plot_timing

    calibration = calibrate(scene_dir)
    fps = calibration["fps"]
    pair = live_pair(scene_dir, out / "live", fps, (), out / "reference")
    measured = {}
    for name, (run, summary) in zip((LIVE_FULL_CLOUD, LIVE_REVI), pair.items(), strict=True):
        folder = out / "live" / run
        summaries[name], folders[name] = RunSummary.from_json(summary), folder
        measured[name] = figures(summary, fps)
        title = f"{name}: live at {fps} fps" + (
            ", the plain full cloud" if run == "full-cloud" else ""
        )
        plot_run(folder, title)
        plot_timing(folder, title)
    over = ratios(measured[LIVE_REVI], measured[LIVE_FULL_CLOUD])
    return {"fps": fps, "calibration": calibration, "runs": measured, "revi_over_full_cloud": over}


def _play(scene_dir: Path, folder: Path, run: DemoRun, references: Path) -> RunSummary:
    """One `revi serve` + `revi play` run; its summary (the full renders the evaluation
    scores against are kept in `references` for the other runs of the scene)."""
    from revi.experiments.realtime import serve_and_play

    play = ["--mode", run.mode, "--target-time", run.theta, "--reference-cache", references]
    if run.paper:
        play.append("--no-ceiling")
    summary = serve_and_play(scene_dir, folder, ["--paper"] if run.paper else [], play)
    return RunSummary.from_json(summary)


def _tradeoff(
    scene_dir: Path, out: Path, runs: dict[str, tuple[float, float]], camera: str
) -> Path:
    """Fig. 1 of one scene: tradeoff.csv and fig1.png (the runs, name -> mean client time
    and kbps, as stars) under `out`."""
    from revi import render
    from revi.compaction.codebook import default_cache, load_host
    from revi.experiments.tradeoff import measure_tradeoff, plot_tradeoff, window, write_csv
    from revi.measure.split import static_shadows_reach

    out.mkdir(parents=True, exist_ok=True)
    host = load_host(scene_dir, default_cache())
    frames = window(host)
    with render.open(host.scene) as session:
        points = measure_tradeoff(host, session, frames, static_shadows_reach(host, session))
    write_csv(points, out / "tradeoff.csv")
    title = f"Every prefix split, {camera} camera, frames {frames[0]}-{frames[-1]} (Fig. 1)"
    return plot_tradeoff(points, runs, out / "fig1.png", title)
