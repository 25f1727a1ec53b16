"""The `revi` command, run as a user runs it (a subprocess)."""

import json
import subprocess
import sys

from revi.scene.gltf_write import save_document
from revi.scene.kit.humanoid import build_humanoid
from revi.scene.kit.motion import build_motion


def revi(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "revi.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def _character(path, seed=0):
    doc = build_humanoid(seed=seed, vertices=400)
    doc.animations.append(build_motion(doc, "idle-1", 0.5))
    save_document(doc, path)
    return path


def test_asset_inspect_json(tmp_path):
    out = revi("asset", "inspect", _character(tmp_path / "hero.glb"), "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert set(info) == {
        "file",
        "joints",
        "control_dims",
        "morph_targets",
        "vertices",
        "triangles",
        "animations",
        "materials",
        "textures",
        "notes",
    }
    assert info["notes"] == []
    assert (info["joints"], info["control_dims"]) == (65, 455)
    assert info["animations"] == [{"name": "idle-1", "frames": 16, "seconds": 0.5}]


def test_bad_file_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00\xff\xff\xff\x00")
    out = revi("asset", "inspect", bad, "--json")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "broken.glb" in lines[0] and "Traceback" not in out.stderr
    assert out.stdout == ""


def test_scene_import_then_inspect(tmp_path):
    a = _character(tmp_path / "alice.glb", seed=1)
    b = _character(tmp_path / "bob.glb", seed=2)
    scene_dir = tmp_path / "scene"
    out = revi(
        "scene",
        "import",
        a,
        b,
        "--camera",
        "orbit",
        "--seconds",
        "0.5",
        "--fps",
        "24",
        "--size",
        "64x36",
        "--out",
        scene_dir,
    )
    assert out.returncode == 0, out.stderr
    out = revi("scene", "inspect", scene_dir, "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert [a["id"] for a in report["assets"]] == ["background", "alice", "bob"]
    assert report["frames"] == 12 and report["size"] == [64, 36]
    interval = report["intervals"][0]["assets"]
    assert interval["alice"]["in_view_fraction"] == 1.0
    assert interval["bob"]["in_view_fraction"] == 1.0
    assert interval["alice"]["mean_distance"] > 0


def test_scene_import_of_a_bad_file_leaves_no_scene(tmp_path):
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"nope")
    out = revi("scene", "import", bad, "--out", tmp_path / "scene")
    assert out.returncode == 2 and "bad.glb" in out.stderr
    assert not (tmp_path / "scene").exists()


def test_scene_inspect_of_a_missing_folder_exits_2(tmp_path):
    out = revi("scene", "inspect", tmp_path / "nowhere")
    assert out.returncode == 2
    assert "scene.json" in out.stderr and "Traceback" not in out.stderr


def _tiny_scene_dir(tmp_path):
    folder = tmp_path / "scene"
    out = revi(
        "scene",
        "make",
        "tpv",
        "--characters",
        "2",
        "--seconds",
        "0.5",
        "--fps",
        "8",
        "--size",
        "64x36",
        "--background",
        "stage",
        "--out",
        folder,
    )
    assert out.returncode == 0, out.stderr
    return folder


def test_render_pngs_video_and_timing(tmp_path):
    folder = _tiny_scene_dir(tmp_path)
    out = revi("render", folder, "--frames", "1:3", "--only", "stage", "--out", tmp_path / "png")
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in (tmp_path / "png").iterdir()) == [
        "frame_00001.png",
        "frame_00002.png",
    ]
    out = revi("render", folder, "--video", "--out", tmp_path / "clip.mp4")
    assert out.returncode == 0, out.stderr
    import av

    with av.open(str(tmp_path / "clip.mp4")) as c:
        assert sum(1 for _ in c.decode(video=0)) == 4
    out = revi("render", folder, "--time", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert len(report["per_asset"]) == 3 and report["scene"]["median_ms"] > 0
    assert report["additivity"]["mean_error"] >= 0 and len(report["additivity"]["subsets"]) == 6


def test_render_bad_arguments_exit_2(tmp_path):
    folder = _tiny_scene_dir(tmp_path)
    for args in (["--frames", "3:99"], ["--only", "nobody"], [], ["--backend", "povray"]):
        out = revi("render", folder, *args)
        assert out.returncode == 2, args


def test_encode_and_vmaf_commands(tmp_path):
    folder = _tiny_scene_dir(tmp_path)
    assert revi("render", folder, "--out", tmp_path / "png").returncode == 0
    out = revi("encode", tmp_path / "png", "--interval", "2", "--fps", "8", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert len(report["intervals"]) == 2 and report["encode_fps"] > 0
    assert all(r["vmaf"] >= 95 or r["hit_limit"] for r in report["intervals"])
    out = revi("vmaf", tmp_path / "png", tmp_path / "png", "--json")
    assert out.returncode == 0, out.stderr
    scores = json.loads(out.stdout)
    assert scores["frames"] == 4 and scores["vmaf_mean"] > 97 and scores["psnr"] == 100.0


def test_codec_commands_reject_bad_input(tmp_path):
    (tmp_path / "empty").mkdir()
    out = revi("encode", tmp_path / "empty")
    assert out.returncode == 2 and "no PNG frames" in out.stderr
    folder = _tiny_scene_dir(tmp_path)
    revi("render", folder, "--frames", "0:2", "--out", tmp_path / "two")
    revi("render", folder, "--frames", "0:3", "--out", tmp_path / "three")
    out = revi("vmaf", tmp_path / "two", tmp_path / "three")
    assert out.returncode == 2 and "reference 2 vs distorted 3 frames" in out.stderr


def test_weights_train_and_curve_on_a_users_glb(tmp_path):
    from tests.fixtures import gltf_builders as gb

    path = gb.build_mixamo_character(tmp_path / "hero.glb", vertices=300).path
    for model, extra in (("pca", []), ("composable", ["--epochs", "2"])):
        out = revi(
            "weights",
            "train",
            "--data",
            path,
            "--model",
            model,
            "--dmax",
            "8",
            *extra,
            "--out",
            tmp_path / f"{model}.pkl",
        )
        assert out.returncode == 0, out.stderr
    out = revi(
        "weights",
        "curve",
        tmp_path / "pca.pkl",
        tmp_path / "composable.pkl",
        "--data",
        path,
        "--json",
        "--plot",
        tmp_path / "curve.png",
    )
    assert out.returncode == 0, out.stderr
    curves = json.loads(out.stdout)
    assert set(curves) == {"pca", "composable"} and len(curves["pca"]) == 8
    assert (tmp_path / "curve.png").stat().st_size > 1000


def test_every_json_flag_is_the_shared_as_json_option():
    import typer

    from revi.cli import app

    def commands(group):
        for c in group.commands.values():
            yield from commands(c) if hasattr(c, "commands") else [c]

    flags = [
        (c.name, p.name, p.help)
        for c in commands(typer.main.get_command(app))
        for p in c.params
        if "--json" in p.opts
    ]
    assert len(flags) == 13
    assert {(name, help) for _, name, help in flags} == {("as_json", "Print JSON.")}


def test_play_into_a_folder_that_holds_a_run_is_refused(tmp_path):
    """Runs never mix: a folder with a run's files is refused before any connection
    (a rerun emptied metrics.jsonl at its start, and a kill then left two runs' files
    side by side), unless --overwrite, which removes that run's files and no others."""
    from revi.stream.evaluate import claim_run_folder

    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.jsonl").write_text('{"kind": "frame"}\n')
    (out / "notes.txt").write_text("mine")
    refused = revi("play", "ws://127.0.0.1:9", "--scene", tmp_path, "--out", out)
    assert refused.returncode == 2
    assert "holds a run (metrics.jsonl)" in refused.stderr and "--overwrite" in refused.stderr
    assert (out / "metrics.jsonl").read_text() == '{"kind": "frame"}\n'
    claim_run_folder(out, overwrite=True)
    assert not (out / "metrics.jsonl").exists() and (out / "notes.txt").exists()
