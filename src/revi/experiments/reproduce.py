"""`revi experiments run --scale S --out DIR`: the paper's experiments regenerated on the
26-clip suite, side by side with the paper's figures.

DIR/suite      the suite at the scale (written once)
DIR/trace      its profile (`revi profile`: resumes; only what is missing is measured)
DIR/*.csv      every figure's numbers; DIR/*.png the figures; DIR/report.html both,
               beside what the paper reports
"""

from __future__ import annotations

import csv
import html
import json
from pathlib import Path

from revi.experiments import plots, suite, transfer
from revi.profile.run import CODEBOOKS, profile
from revi.profile.trace import Trace
from revi.scene.scenarios import SCALES, write_suite

# What the compaction figures train and render at each scale.
COMPACTION = {
    "small": {"epochs": 20, "rate_frames": 12},
    "medium": {"epochs": 200, "rate_frames": 60},
    "paper": {"epochs": 200, "rate_frames": 60},
}

# The paper's Exp. 1 figures for TPV (Fig. 5), as its text reads them off the plot.
PAPER_EXP1 = {
    ("tpv", "client-background", "REVI w/o RF"): "60% at 0.5; up to 90%",
    ("tpv", "client-foreground", "REVI w/o RF"): "up to 60% at <= 0.4",
}
# The paper's results, as its text states them (it has no tables).
PAPER = {
    "client-background": "60% saving at 50% client time (REVI w/o RF), up to 90% with more "
    "client time; REVI w/o RF above w/ RF and above every fixed number of characters",
    "client-foreground": "up to 60% saving with up to 40% client time (REVI w/o RF); "
    "w/o RF slightly above w/ RF; REVI above fixed 2 and 4 characters, fixed 6, 8 and 9 "
    "slightly above REVI",
    "compaction": "d of about 600 of n = 21,918 on a Multiface head at VMAF 95: 36x",
    "tracking": "AIMD tracks step, triangle, sine and sawtooth targets, with spikes and "
    "oscillations around them (a discrete choice against a continuous target)",
}


def run_experiments(
    scale: str,
    out: Path,
    executor: str = "local",
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
    seed: int = 0,
) -> dict:
    """Profile what is missing, then every figure and the report. Returns what it wrote
    (or, while the profile is incomplete, the profile's counts)."""
    if scale not in SCALES:
        raise ValueError(f"scale must be one of {sorted(SCALES)}, got {scale!r}")
    out = Path(out)
    _check_scale(out, scale)
    if not (out / "suite" / "suite.json").exists():
        write_suite(out / "suite", scale)
    counts = profile(
        out / "suite", out / "trace", executor, workers, progress=progress, address=address
    )
    if not counts["complete"]:
        return {"complete": False, "profile": counts}
    trace = Trace.load(out / "trace")
    backgrounds = {c["name"]: c["background"] for c in _clips(out)}
    samples_file = out / "estimators" / "samples.npz"
    if samples_file.exists():
        samples = transfer.Samples.load(samples_file)
    else:
        samples_file.parent.mkdir(parents=True, exist_ok=True)
        codebooks = out / "trace" / CODEBOOKS
        samples = transfer.trace_samples(out / "suite", trace, backgrounds, codebooks)
        samples.save(samples_file)
    estimators = transfer.held_out_table(samples, seed)
    (out / "estimators" / "held_out.json").write_text(json.dumps(estimators, indent=2) + "\n")
    trace = transfer.with_predictions(trace, samples, "rf", seed)
    written = {
        "fig1": _fig1(trace, out),
        "fig5": _fig5(trace, out, seed),
        "fig6": _fig6(trace, out),
        "fig3": _fig3(out, COMPACTION[scale], seed),
    }
    report = write_report(out, scale, written, estimators, counts)
    return {"complete": True, "profile": counts, "report": str(report)}


def _check_scale(out: Path, scale: str) -> None:
    """One folder, one scale: a rerun resumes it, another scale is refused."""
    stamp = out / "experiments.json"
    if stamp.exists():
        had = json.loads(stamp.read_text())["scale"]
        if had != scale:
            raise ValueError(f"{out} holds the {had} scale's experiments, not {scale}'s")
        return
    out.mkdir(parents=True, exist_ok=True)
    stamp.write_text(json.dumps({"scale": scale}) + "\n")


def _clips(out: Path) -> list[dict]:
    return json.loads((out / "suite" / "suite.json").read_text())


def write_csv(rows: list[dict], path: Path) -> Path:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return path


def _fig1(trace: Trace, out: Path) -> dict:
    rows = suite.tradeoff_curves(trace)
    return {
        "rows": rows,
        "csv": write_csv(rows, out / "fig1_prefixes.csv"),
        "png": plots.plot_prefix_curves(rows, out / "fig1_prefixes.png"),
    }


def _fig5(trace: Trace, out: Path, seed: int) -> dict:
    rows = suite.policy_sweep(trace, seed)
    pngs = {
        s: plots.plot_policy_sweep(rows, s, out / f"fig5_{s}.png")
        for s in suite.SETTINGS
        if any(r["setting"] == s for r in rows)
    }
    return {"rows": rows, "csv": write_csv(rows, out / "fig5_policies.csv"), "png": pngs}


def _fig6(trace: Trace, out: Path) -> dict:
    rows, series = suite.tracking(trace)
    return {
        "rows": rows,
        "csv": write_csv(rows, out / "fig6_tracking.csv"),
        "png": plots.plot_tracking(series, out / "fig6_tracking.png"),
    }


def _fig3(out: Path, settings: dict, seed: int) -> dict:
    """Fig. 3a: held-out MSE against d on the kit's rig, PCA and our composable
    autoencoder; Fig. 3b: the perceptual rate search on the kit's head avatar (PCA)."""
    from revi.compaction.data import load_weights
    from revi.compaction.models import held_out_curves, make_model
    from revi.measure.rate import held_out_rate

    folder = out / "compaction"
    folder.mkdir(parents=True, exist_ok=True)
    rig = load_weights("rig")
    paths = [make_model("pca", 80).fit(rig.train).save(folder / "pca.pkl")]
    composable = make_model("composable", 80, epochs=settings["epochs"], seed=seed)
    paths.append(composable.fit(rig.train).save(folder / "composable.pkl"))
    curves = held_out_curves(paths, rig.test)
    rows = [{"d": d, **{m: f"{c[d]:.3e}" for m, c in curves.items()}} for d in curves["pca"]]
    head = make_model("pca", 512).fit(load_weights("avatar").train).save(folder / "head.pkl")
    rate = held_out_rate("avatar", head, 95.0, settings["rate_frames"]).to_json()
    (folder / "rate.json").write_text(json.dumps(rate, indent=2) + "\n")
    return {
        "rows": rows,
        "rate": rate,
        "csv": write_csv(rows, out / "fig3a_mse.csv"),
        "png": plots.plot_mse_curves(curves, out / "fig3a_mse.png"),
        "png_rate": plots.plot_rate_curve(rate["curve"], 95.0, out / "fig3b_rate.png"),
    }


# ---- the report ----


def exp1_table(rows: list[dict]) -> list[dict]:
    """Exp. 1: saving and mean client time at EXP1_TARGETS per setting, mode and policy."""
    out = []
    keys = dict.fromkeys((r["setting"], r["mode"], r["policy"]) for r in rows)
    for setting, mode, policy in keys:
        cells = {"setting": setting, "mode": mode, "policy": policy}
        for theta in suite.EXP1_TARGETS:
            r = next(
                x
                for x in rows
                if (x["setting"], x["mode"], x["policy"], x["target"])
                == (setting, mode, policy, theta)
            )
            cells[f"saving@{theta}"] = r["saving"]
            cells[f"c@{theta}"] = r["client_c"]
        cells["paper"] = PAPER_EXP1.get((setting, mode, policy), "")
        out.append(cells)
    return out


def _table(rows: list[dict], formats: dict | None = None) -> str:
    formats = formats or {}
    head = "".join(f"<th>{html.escape(k)}</th>" for k in rows[0])
    body = []
    for r in rows:
        cells = []
        for k, v in r.items():
            text = formats[k](v) if k in formats else (f"{v:.3f}" if isinstance(v, float) else v)
            cells.append(f"<td>{html.escape(str(text))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _percent(v: float) -> str:
    return f"{100 * v:.1f}%"


def write_report(out: Path, scale: str, written: dict, estimators: dict, counts: dict) -> Path:
    exp1 = exp1_table(written["fig5"]["rows"])
    write_csv(exp1, out / "exp1_table.csv")
    percent = {f"saving@{t}": _percent for t in suite.EXP1_TARGETS}
    fig5 = "".join(
        f'<img src="{p.name}" alt="Fig. 5, {s}" width="100%">'
        for s, p in written["fig5"]["png"].items()
    )
    models = [
        {"model": name, **{f"{t} {m}": s[t][m] for t in ("kbps", "c_ms") for m in ("mae", "r2")}}
        for name, s in estimators["models"].items()
    ]
    held = (
        _table(models)
        if models
        else f"<p>{html.escape(estimators.get('why_empty', 'no held-out samples'))}</p>"
    )
    rate = written["fig3"]["rate"]
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>REVI experiments ({scale})</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto}}
table{{border-collapse:collapse;font-size:90%}}td,th{{border:1px solid #ccc;padding:2px 6px}}
.paper{{background:#f4f4f4;padding:4px 10px;border-left:4px solid #888}}</style>
</head><body>
<h1>REVI: the paper's experiments on the suite, {scale} scale</h1>
<p>{counts["shards"]} profiled intervals of the 26-clip suite (trace in <code>trace/</code>).
Every number below is replayed by the simulator on that measured trace; the CSVs hold
them all.</p>

<h2>Experiment 1: bitrate saving against client time (Fig. 5)</h2>
<p class="paper">The paper, client-background: {PAPER["client-background"]}.<br>
The paper, client-foreground: {PAPER["client-foreground"]}.</p>
<p>Saving against the full cloud and mean client time at targets 0.3, 0.5 and 0.7, over
{suite.WINDOWS} windows of up to {suite.WINDOW_INTERVALS} intervals per setting
(<a href="exp1_table.csv">exp1_table.csv</a>, every target in
<a href="fig5_policies.csv">fig5_policies.csv</a>).</p>
{_table(exp1, percent)}
{fig5}

<h2>Every prefix split (Fig. 1)</h2>
<p>Per TPV clip, kbps (share of the full cloud) against client time, k assets on the
client at each point; still against rotating cameras
(<a href="fig1_prefixes.csv">fig1_prefixes.csv</a>).</p>
<img src="fig1_prefixes.png" alt="Fig. 1" width="100%">

<h2>Experiment 2: time-varying targets (Fig. 6) and the hard deadline</h2>
<p class="paper">The paper: {PAPER["tracking"]}.</p>
<p>Relative error is the mean |measured - target| / target; spikes are intervals more
than {int(100 * suite.SPIKE)}% over the target
(<a href="fig6_tracking.csv">fig6_tracking.csv</a>).</p>
{_table(written["fig6"]["rows"], {"saving": _percent, "over_target": _percent})}
<img src="fig6_tracking.png" alt="Fig. 6" width="100%">

<h2>Estimators on a held-out background (street)</h2>
<p>Trained on {estimators["train_samples"]} samples of {estimators["train_clips"]} clips,
scored on {estimators["held_out_samples"]} samples of the held-out clips that have an
interval before them; "previous interval" is the paper's REVI w/o RF, "delta" ours.</p>
{held}

<h2>Compaction (Fig. 3)</h2>
<p class="paper">The paper: {PAPER["compaction"]}.</p>
<p>The kit's head avatar: d = {rate["d"]} of n = {rate["n"]}
({rate["compaction"]:.0f}x) at VMAF {rate["vmaf"]:.2f}.</p>
<img src="fig3a_mse.png" alt="Fig. 3a" width="48%">
<img src="fig3b_rate.png" alt="Fig. 3b" width="48%">
</body></html>
"""
    path = out / "report.html"
    path.write_text(page)
    return path
