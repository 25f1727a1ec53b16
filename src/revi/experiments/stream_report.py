"""A streaming run's report: plots from `revi play`'s metrics.jsonl and summary.json, and
one HTML page over several runs (the demo's runs/demo/report.html)."""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from revi.experiments.plots import figure
from revi.stream.evaluate import RunSummary


def load_run(folder: Path) -> tuple[RunSummary, list[dict], list[dict]]:
    """(summary, frame records, interval records) of one `revi play --out` folder."""
    summary = RunSummary.from_json(json.loads((folder / "summary.json").read_text()))
    lines = [json.loads(x) for x in (folder / "metrics.jsonl").read_text().splitlines()]
    return (
        summary,
        [x for x in lines if x["kind"] == "frame"],
        [x for x in lines if x["kind"] == "interval"],
    )


def plot_run(folder: Path, title: str) -> Path:
    """folder/report.png: kbps against full cloud, theta and client time against the
    target, and the split, per interval."""
    summary, _frames, intervals = load_run(folder)
    path = folder / "report.png"
    with figure(path, ncols=3, figsize=(15, 3.8)) as (fig, axes):
        _plot_intervals(axes, summary, intervals)
        fig.suptitle(title)
    return path


def plot_timing(folder: Path, title: str) -> Path | None:
    """folder/timing.png for a live run (None otherwise): each frame's due and display
    times (late frames marked where they were due), and each frame's latency against
    the frame period."""
    summary, frames, _ = load_run(folder)
    if not summary.realtime:
        return None
    path = folder / "timing.png"
    # Dropped frames never came, so they carry no due time: the clock's line gives it.
    timed = [f for f in frames if f["due_s"] is not None]
    numbers, due = [f["frame"] for f in timed], [f["due_s"] for f in timed]
    period_ms = 1000 * (due[-1] - due[0]) / max(numbers[-1] - numbers[0], 1)
    shown = [f for f in frames if f["display_s"] is not None]
    late = [f["frame"] for f in frames if f["late"]]
    with figure(path, ncols=2, figsize=(12, 3.8)) as (fig, axes):
        ax = axes[0]
        ax.plot(numbers, due, "k-", label="due")
        shown_at = [f["display_s"] for f in shown]
        ax.plot([f["frame"] for f in shown], shown_at, "C0.", ms=3, label="displayed")
        if late:
            ax.plot(late, np.interp(late, numbers, due), "rx", label=f"late ({len(late)})")
        ax.set(xlabel="frame", ylabel="s on the due clock", title="due and display times")
        ax.legend(fontsize=8)
        ax = axes[1]
        ax.plot([f["frame"] for f in shown], [f["latency_ms"] for f in shown], "C0.-", ms=3)
        for n in (1, 2, 3):
            ax.axhline(n * period_ms, color="0.6", ls=":", lw=1)
        ax.set(
            xlabel="frame",
            ylabel="ms",
            title=f"latency, due to display (dotted: 1-3 frame periods of {period_ms:.0f} ms)",
            ylim=(0, None),
        )
        fig.suptitle(title)
    return path


def _plot_intervals(axes, summary: RunSummary, intervals: list[dict]) -> None:
    t = np.array([i["interval"] for i in intervals])
    ax = axes[0]
    ax.plot(t, [i["full_cloud_kbps_measured"] for i in intervals], "k-o", label="full cloud")
    ax.plot(t, [i["measured_kbps"] for i in intervals], "C0-o", label="REVI (measured)")
    ax.plot(t, [i["predicted_kbps"] for i in intervals], "C0:", label="REVI (manifest)")
    ax.set(xlabel="interval", ylabel="kbps", title="bitrate", ylim=(0, None))
    ax.legend(fontsize=8)
    ax = axes[1]
    target = summary.target_time
    if target is not None:
        ax.axhline(target, color="g", ls="--", label=f"target {target}")
    ax.step(t, [i["theta"] for i in intervals], "C1", where="mid", label="theta_t")
    ax.plot(t, [i["measured_c"] for i in intervals], "C3-o", label="client time (measured)")
    ax.plot(t, [i["predicted_c"] for i in intervals], "C3:", label="client time (manifest)")
    ax.set(
        xlabel="interval",
        ylabel="share of the full render",
        title="client render time",
        ylim=(0, None),
    )
    ax.legend(fontsize=8)
    ax = axes[2]
    assets = sorted({a for i in intervals for a in i["client"] + i["server"]})
    grid = np.array([[a in i["client"] for i in intervals] for a in assets], float)
    ax.imshow(
        grid,
        aspect="auto",
        cmap="Blues",
        vmin=0,
        vmax=1.4,
        interpolation="nearest",
        extent=(t[0] - 0.5, t[-1] + 0.5, len(assets) - 0.5, -0.5),
    )
    ax.set_yticks(range(len(assets)), assets, fontsize=7)
    ax.set(xlabel="interval", title="split (blue: client renders it)")


def headline(s: RunSummary) -> str:
    return (
        f"{s.mode}: {s.mean_kbps:.0f} kbps against {s.full_cloud_kbps:.0f} full "
        f"cloud (saving {100 * s.bitrate_saving:.1f}%), client time "
        f"{s.mean_client_time:.2f} of the full render, VMAF {s.vmaf:.1f} "
        f"(min {s.vmaf_min:.1f}), k per interval {list(s.k)}"
    )


def _under(s: RunSummary) -> str:
    """The shares of frames under VMAF 93 and 90 ("-" for a summary from before them)."""
    if s.vmaf_under_93 is None or s.vmaf_under_90 is None:
        return "-"
    return f"{100 * s.vmaf_under_93:.1f}% / {100 * s.vmaf_under_90:.1f}%"


def _timing_section(s: RunSummary, rel: Path, name: str) -> str:
    """A live run's timing: its figures and timing.png."""
    if not s.realtime:
        return ""
    latency = s.latency_ms or {}
    figures = (
        f"Live: {100 * s.late_fraction:.1f}% of frames late ({s.dropped_frames} dropped by "
        f"the server), longest stall {s.stall_max_ms or 0:.0f} ms, latency p50 "
        f"{latency.get('p50', 0):.0f} / p95 {latency.get('p95', 0):.0f} / p99 "
        f"{latency.get('p99', 0):.0f} ms, server CPU {s.server_cpu_s or 0:.1f} s."
    )
    return f"""<p>{html.escape(figures)}</p>
<img src="{rel}/timing.png" alt="frame timing of {html.escape(name)}" width="100%">"""


def _comparison(pairs, summaries: dict[str, RunSummary]) -> str:
    """Ours against the paper's configuration, run by run: where the bits went."""
    head = (
        "<tr><th>configuration</th><th>server</th><th>saving</th><th>client time</th>"
        "<th>VMAF (min)</th><th>video</th><th>mask</th><th>poses</th><th>weights/char</th></tr>"
    )
    rows = []
    for ours, paper in pairs:
        for name, who in ((paper, "paper's"), (ours, "ours")):
            if name not in summaries:
                continue
            s = summaries[name]
            streams = s.kbps_by_stream
            poses = streams.get("weights", 0) + streams.get("shadow", 0)
            cells = (
                ours,
                who,
                f"{100 * s.bitrate_saving:.1f}%",
                f"{s.mean_client_time:.2f}",
                f"{s.vmaf:.1f} ({s.vmaf_min:.1f})",
                f"{streams.get('video', 0):.0f}",
                f"{streams.get('mask', 0):.0f}",
                f"{poses:.0f}",
                f"{s.weights_kbps_per_client_character:.2f}",
            )
            rows.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells))
    return "<h2>Ours against the paper's configuration</h2><p>kbps by stream.</p>" + (
        f"<table>{head}{''.join(rows)}</table>"
    )


def _live_table(live: dict) -> str:
    """The live runs side by side, and REVI's ratios to the plain full cloud."""
    head = (
        "<tr><th>run</th><th>late</th><th>dropped</th><th>longest stall</th>"
        "<th>latency p50 / p95 / p99</th><th>server CPU per streamed s</th><th>kbps</th>"
        "<th>saving</th><th>client time</th><th>VMAF (min; min of the frames on time)</th></tr>"
    )
    rows = []
    for name, f in live["runs"].items():
        lat = f["latency_ms"]
        cells = (
            name,
            f"{100 * f['late_fraction']:.1f}%",
            f["dropped_frames"],
            f"{f['stall_max_ms']:.0f} ms",
            f"{lat['p50']:.0f} / {lat['p95']:.0f} / {lat['p99']:.0f} ms",
            f"{f['server_cpu_per_s']:.2f} s",
            f"{f['kbps']:.0f}",
            f"{100 * f['saving']:.1f}%",
            f"{f['client_time']:.2f}",
            f"{f['vmaf']:.1f} ({f['vmaf_min']:.1f}; on time {f['vmaf_min_on_time']:.1f})",
        )
        rows.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells))
    over = live["revi_over_full_cloud"]
    period = 1000 / live["fps"]
    return f"""
<h2>Live, against the plain full cloud</h2>
<p>Both in real time at {live["fps"]} fps (a frame every {period:.0f} ms: 0.8 of the
{live["calibration"]["sustained_fps"]:.1f} fps the full cloud's server frame sustains
on the server's cores here), server and client as separate processes, each on its own
half of this machine's cores. REVI over the full cloud: server CPU
{over["server_cpu_ratio"]:.2f}x, latency p95 {over["latency_p95_ratio"]:.2f}x.</p>
<table>{head}{"".join(rows)}</table>"""


def write_html(
    out: Path,
    runs: dict[str, Path],
    scene_note: str,
    pairs: list[tuple[str, str]] = (),
    figures: dict[str, Path] | None = None,
    live: dict | None = None,
) -> Path:
    """out/report.html over `runs` (name -> play folder, relative to out's folder);
    `pairs` (ours, the paper's configuration) get a comparison table, `figures` (camera ->
    Fig. 1 PNG) a section each, `live` (the demo's live pair) a table of its figures."""
    rows, sections = [], []
    summaries = {name: load_run(folder)[0] for name, folder in runs.items()}
    comparison = _comparison(pairs, summaries) if pairs else ""
    comparison += _live_table(live) if live else ""
    for camera, png in (figures or {}).items():
        rel = png.relative_to(out.parent)
        csv_rel = rel.parent / "tradeoff.csv"
        comparison += f"""
<h2>Every prefix split, {html.escape(camera)} camera (the paper's Fig. 1)</h2>
<p>kbps received against client time, k (assets on the client) at each point; the runs
as stars (whole clip). The numbers: <a href="{csv_rel}">{csv_rel.name}</a>.</p>
<img src="{rel}" alt="Fig. 1 of the {html.escape(camera)} scene" width="70%">"""
    for name, folder in runs.items():
        s, _, _ = load_run(folder)
        rel = folder.relative_to(out.parent)
        rows.append(
            "<tr>"
            + "".join(
                f"<td>{html.escape(str(v))}</td>"
                for v in (
                    name,
                    s.mode,
                    s.target_time,
                    f"{s.mean_kbps:.0f}",
                    f"{s.full_cloud_kbps:.0f}",
                    f"{100 * s.bitrate_saving:.1f}%",
                    f"{s.mean_client_time:.2f}",
                    f"{s.vmaf:.1f}",
                    f"{s.vmaf_min:.1f}",
                    _under(s),
                    s.late_frames,
                    " ".join(map(str, s.k)),
                )
            )
            + "</tr>"
        )
        kbps = ", ".join(f"{k} {v:.0f}" for k, v in s.kbps_by_stream.items())
        sections.append(f"""
<h2>{html.escape(name)}: {html.escape(s.mode)}, target {s.target_time}</h2>
<p>{html.escape(headline(s))}. Streams (kbps): {html.escape(kbps)}.</p>
<img src="{rel}/report.png" alt="per-interval plots of {html.escape(name)}" width="100%">
{_timing_section(s, rel, name)}
<p>The composite the client showed:</p>
<video src="{rel}/composite.mp4" controls loop muted width="640"></video>
<p>Its worst frame (VMAF {s.vmaf_min:.1f}): composite | full render | difference x4</p>
<img src="{rel}/worst.png" alt="worst frame of {html.escape(name)}" width="100%">""")
    head = (
        "<tr><th>run</th><th>mode</th><th>target</th><th>kbps</th><th>full cloud</th>"
        "<th>saving</th><th>client time</th><th>VMAF</th><th>min</th>"
        "<th>frames &lt; 93 / &lt; 90</th><th>late</th>"
        "<th>k per interval</th></tr>"
    )
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>REVI demo</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px}}</style>
</head><body>
<h1>REVI: render-video streaming demo</h1>
<p>{html.escape(scene_note)}</p>
<table>{head}{"".join(rows)}</table>
{comparison}
{"".join(sections)}
</body></html>
"""
    out.write_text(page)
    return out
