import json

import numpy as np
from PIL import Image

from revi.demo import run_demo


def test_demo_writes_preview_and_report(tmp_path):
    report = run_demo(tmp_path, size=(64, 36))
    strip = np.asarray(Image.open(tmp_path / "preview.png"))
    assert strip.shape == (36, 3 * 64, 3)
    assert strip.std() > 5  # a picture, not a blank
    assert (tmp_path / "state.png").exists() and (tmp_path / "scene.glb").stat().st_size > 1000
    on_disk = json.loads((tmp_path / "report.json").read_text())
    assert on_disk == json.loads(json.dumps(report))
    assert {a["kind"] for a in on_disk["assets"]} == {"background", "character"}
