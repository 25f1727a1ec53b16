"""Load time of a 30k-vertex skinned asset (65 joints, textured, animated).

Baseline in the same run: pygltflib parsing the same file (JSON and buffers only, no
decoding or checks), so the ratio shows what decoding and validation cost. Prints JSON.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import pygltflib  # noqa: E402
from _timing import median_seconds, print_figures  # noqa: E402

from revi.scene import load_asset  # noqa: E402
from revi.scene.gltf_write import save_document  # noqa: E402
from revi.scene.kit.humanoid import build_humanoid  # noqa: E402
from revi.scene.kit.motion import build_motion  # noqa: E402


def main() -> None:
    doc = build_humanoid(seed=0, vertices=31700)
    for name in ("walk-1", "idle-1", "wave-1"):
        doc.animations.append(build_motion(doc, name, 4.0))
    with tempfile.TemporaryDirectory() as tmp:
        path = save_document(doc, Path(tmp) / "big.glb")
        asset = load_asset(path)
        ours = median_seconds(lambda: load_asset(path), repeats=7)
        theirs = median_seconds(lambda: pygltflib.GLTF2().load(str(path)), repeats=7)
        size = path.stat().st_size
    print_figures(
        {
            "vertices": asset.vertex_count,
            "joints": asset.layout.skin_joint_count,
            "file_mb": round(size / 1e6, 2),
            "load_seconds_median": round(ours, 4),
            "pygltflib_parse_seconds_median": round(theirs, 4),
            "ratio_vs_pygltflib": round(ours / theirs, 2),
        }
    )


if __name__ == "__main__":
    main()
