"""The images a profiler needs per frame: every prefix split of both orders, each as the
client's layer and the server's layer (with the client's assets as holdouts). Baseline:
rendering each directly (4 (N + 1) renders a frame). Ours: each asset once, with its
depth, and every set composed by depth (`revi.measure.layers.render_assets`). A kit clip:
the room and 9 characters at 320x180, 4 frames, medians of 3 runs. Prints JSON."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
from _timing import median_seconds, print_figures  # noqa: E402

from revi import render  # noqa: E402
from revi.control.split import ORDERS, order_ids  # noqa: E402
from revi.measure.layers import render_assets  # noqa: E402
from revi.scene.host import SceneHost  # noqa: E402
from revi.scene.scenarios import ClipSpec, write_scene  # noqa: E402

CLIP = ClipSpec(
    name="bench",
    scenario="tpv",
    background="room",
    camera="orbit",
    characters=9,
    seconds=8 / 30,
    fps=30,
    width=320,
    height=180,
    seed=3,
    interval=8,
)
FRAMES = range(4)


def _splits(host: SceneHost) -> list[tuple[list[str], list[str]]]:
    distances = host.distances(np.asarray(list(FRAMES)))
    out = []
    for order in ORDERS:
        sequence = order_ids(distances, order)
        out += [(sequence[:k], sequence[k:]) for k in range(len(sequence) + 1)]
    return out


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "clip"
        write_scene(CLIP, folder, glb=False)
        host = SceneHost.load(folder)
        with render.open(host.scene) as session:
            splits = _splits(host)

            def direct() -> None:
                for f in FRAMES:
                    for client, server in splits:
                        session.render(f, visible=client, background=None)
                        session.render(f, visible=server, holdouts=client)

            def composed() -> None:
                for f in FRAMES:
                    assets = render_assets(session, f)
                    for client, server in splits:
                        assets.layer(client, None)
                        assets.layer(server, "scene", client)

            direct_s = median_seconds(direct, repeats=3)
            composed_s = median_seconds(composed, repeats=3)
    print_figures(
        {
            "assets": len(host.ids),
            "splits_per_frame": len(splits),
            "direct_s_per_frame": direct_s / len(FRAMES),
            "composed_s_per_frame": composed_s / len(FRAMES),
            "speedup": direct_s / composed_s,
        }
    )


if __name__ == "__main__":
    main()
