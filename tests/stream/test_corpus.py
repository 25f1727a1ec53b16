"""Real-asset corpus: rigs other tools write (a quadruped, a four-skin robot with morph
targets, a centimetre-unit Mixamo export), generated here with pygltflib, each imported
with `revi scene import` (orbit camera, the stage, the generated sky's lighting),
streamed end to end in both modes, and composed as the full render shows it."""

from __future__ import annotations

import numpy as np
import pytest

from revi.codec.quality import vmaf
from revi.compaction.codebook import fit_codebook
from revi.scene.camera import camera_matrices
from revi.scene.framing import Stage
from revi.scene.host import SceneHost
from revi.scene.importer import import_scene
from revi.stream.client import PlayOptions
from revi.stream.session import ServerSession, StreamOptions
from tests.fixtures import gltf_builders as gb

from .conftest import run_in_process

CORPUS = {
    "quadruped": lambda p: gb.build_quadruped(p, vertices=600),
    "robot": lambda p: gb.build_robot(p, vertices=800),
    "mixamo-cm": lambda p: (
        gb.build_mixamo_character(p, vertices=600, mesh_space="armature", morph_targets=2).path
    ),
}
SIZE, FPS, FRAMES = (160, 90), 30, 16


def corpus_host(name: str, folder) -> SceneHost:
    """`name` imported alone on the stage, orbited, in a scene folder, and loaded."""
    path = CORPUS[name](folder / f"{name}.glb")
    imported = import_scene(
        [path], background="stage", camera="orbit", seconds=FRAMES / FPS, fps=FPS, size=SIZE
    )
    scene_dir = folder / "scene"
    imported.save(scene_dir)
    spec = imported.scene.spec
    (scene_dir / "scene.json").write_text(
        spec.model_copy(update={"interval": FRAMES // 2}).model_dump_json(indent=2)
    )
    return SceneHost.load(scene_dir, fit_codebook)


@pytest.fixture(scope="module", params=sorted(CORPUS))
def host(request, tmp_path_factory):
    return corpus_host(request.param, tmp_path_factory.mktemp(request.param))


def test_the_corpus_asset_is_framed_inside_the_set(host):
    scene = host.scene
    stage = Stage.of(scene.assets["background"])
    eyes = camera_matrices(scene.spec.camera, np.arange(scene.frames), scene.frames)[:, :3, 3]
    assert (eyes >= stage.lo).all() and (eyes <= stage.hi).all()
    assert scene.spec.environment.ibl == "sky"


@pytest.mark.parametrize("mode", ["client-foreground", "client-background"])
def test_the_corpus_asset_streams_as_the_full_render_shows_it(host, mode):
    """The controller's own splits at Theta 0.9 (it leaves an asset on the server where
    moving it would not save bits), streamed in process, against the full render."""
    server = ServerSession(host, "local", mode, StreamOptions())
    pipe = run_in_process(server, PlayOptions(mode=mode, target_time=0.9))
    try:
        reference = [pipe.renderer.render(f).rgb for f in range(host.scene.frames)]
        scores = vmaf(pipe.composites, reference, FPS)
        # The server's search aims at 96 on what the client shows (tests/stream/
        # test_session.py); before it drew the client's layer from the decoded STATE,
        # 96.29-98.00 over the assets and modes (95.96-98.42 under GALLIUM_NOSSE=1).
        print(f"\n{mode}: composite VMAF {scores.mean:.2f}")
        assert scores.mean >= 95, scores
    finally:
        pipe.close()


def test_the_client_poses_the_corpus_asset_from_its_weights(host):
    """The asset on the client, posed from its decoded weight packets, the set on the
    server, composed: as the full render shows it."""
    from revi import render
    from revi.measure.layers import render_frames
    from revi.measure.split import host_view, measure_split
    from revi.profile.measure import profile_recipe

    asset = next(a for a in host.ids if a != "background")
    view = host_view(host, (asset,), ("background",))
    with render.open(host.scene) as session:
        frames = np.arange(host.scene.frames)
        reference = render_frames(session, frames).rgb
        outcome = measure_split(
            session, frames, view, reference, FPS, profile_recipe(host), host=host
        )
    assert outcome.client_ms > 0 and outcome.server_kbps > 0
    # The CRF search's own target: 95.03-96.06 (95.21-95.98 under GALLIUM_NOSSE=1); the
    # uncompressed composite scores 99.77 or more, above the 98 below which the target
    # would come down (`reachable_target`).
    assert outcome.composite_vmaf >= 95, outcome
