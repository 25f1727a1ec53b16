import csv

from PIL import Image

from revi import render
from revi.experiments.tradeoff import measure_tradeoff, plot_tradeoff, window, write_csv


def test_the_tradeoff_prices_every_prefix_of_both_modes(stream_host, tmp_path):
    """Fig. 1 on the test scene: the full cloud, then for each mode every client set of
    its order (client-foreground: 1 .. all characters, the background stays on the
    server; client-background: the background, then 1 .. all characters too); giving
    the client more costs it more time; the composites stay close to the full render;
    the CSV and the plot are written."""
    host = stream_host
    with render.open(host.scene) as session:
        points = measure_tradeoff(host, session, window(host, 6))
    n = len(host.ids)
    full = [p for p in points if p.mode == "full cloud"]
    assert len(full) == 1 and full[0].k == 0 and full[0].kbps > 0
    for mode, most in (("client-foreground", n - 1), ("client-background", n)):
        line = sorted((p for p in points if p.mode == mode), key=lambda p: p.k)
        assert [p.k for p in line] == list(range(1, most + 1)), mode
        # Measured times, by default: 0.95 against 0.28 (client-foreground), 0.83 against
        # 0.08; under GALLIUM_NOSSE=1 0.64 against 0.49 and 1.09 against 0.21.
        assert line[-1].client_time > line[0].client_time
        # Each split's CRF search aims at 95 (its uncompressed composite 99.25 or more):
        # 95.24 the least (95.31 under GALLIUM_NOSSE=1).
        assert all(p.vmaf >= 90 for p in line), [p.vmaf for p in line]
    # All on the client: the server sends nothing but poses, far under the full cloud.
    (everything,) = [p for p in points if p.k == n]
    # 3.84 kbps against 817, by default and under GALLIUM_NOSSE=1.
    assert everything.kbps < 0.2 * full[0].kbps
    rows = list(csv.DictReader(write_csv(points, tmp_path / "tradeoff.csv").open()))
    assert len(rows) == len(points)
    png = plot_tradeoff(points, {"a run": (0.4, 0.5 * full[0].kbps)}, tmp_path / "fig1.png", "test")
    assert Image.open(png).size[0] > 300
