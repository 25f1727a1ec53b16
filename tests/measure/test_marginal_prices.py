import numpy as np
import pytest

from revi import render
from revi.codec.video import Recipe
from revi.control.split import MODE_ORDER, order_ids
from revi.measure.layers import kbps_at_crf
from revi.measure.split import chain_costs, marginal_prices


@pytest.mark.parametrize("mode", ["client-background", "client-foreground"])
def test_marginal_prices_add_up_to_what_the_servers_layer_saves(stream_host, mode):
    """Along the mode's order, the first k assets' kbps add up to what the server's layer
    saves when they move (the whole scene against the rest, each encoded directly);
    every asset gets a price, none negative; client-background's chain starts with the
    background, which saves more than the characters after it. (A step that saves less
    than nothing, from codec noise, prices its asset at zero: the sums then follow the
    least so far.)"""
    host = stream_host
    frames = list(range(4))
    recipe = Recipe(gop=host.scene.spec.interval).with_crf(24)
    with render.open(host.scene) as session:
        prices = marginal_prices(host, session, frames, mode, recipe)
        order = order_ids(host.distances(np.asarray(frames)), MODE_ORDER[mode])
        assert prices.order == tuple(order)
        assert set(prices.c_ms) == set(prices.kbps) == set(host.ids)
        assert min(prices.c_ms.values()) >= 0 and min(prices.kbps.values()) >= 0
        full = kbps_at_crf([session.render(f).rgb for f in frames], host.scene.fps, recipe)
        rest = [full]
        for k in (1, 2, 3):
            on_client = bool(host.background() & set(order[:k]))
            rgb = [
                session.render(f, visible=order[k:], background=None if on_client else "scene").rgb
                for f in frames
            ]
            rest.append(kbps_at_crf(rgb, host.scene.fps, recipe))
            chained = sum(prices.kbps[a] for a in order[:k])
            assert chained == pytest.approx(full - min(rest), rel=1e-9)
        assert sum(prices.kbps.values()) == pytest.approx(full, rel=1e-9)
        if mode == "client-background":
            assert order[0] in host.background()
            # 69.4 kbps, then 7.5, 17.4 and 119.2 (67.3; 8.7, 16.8, 119.6 under
            # GALLIUM_NOSSE=1). The last asset's price is all that is left of the server's
            # layer, the stream's own cost included, so it is not compared. (Before
            # mipmapped textures the grainy stage saved more than even that: 184 kbps.)
            assert prices.kbps[order[0]] > max(prices.kbps[a] for a in order[1:-1])


def test_chain_costs_price_by_the_fitted_model_not_by_noisy_steps():
    """A chain timed with 20% noise: each asset's price comes from the fitted fixed,
    per-triangle and per-pixel costs, so no asset is priced at the whim of its step."""
    rng = np.random.default_rng(0)
    triangles = [3000, 33000, 12000, 5000, 9000, 17000, 3800, 3600, 10700]
    covered = np.cumsum([57600, 0, 0, 0, 0, 0, 0, 0, 0]).astype(float)  # the room first
    truth = 6.0 + 1e-3 * np.cumsum(triangles) + 3e-4 * covered
    ms = truth * rng.uniform(0.8, 1.2, len(truth))
    prices, fixed = chain_costs(ms, triangles, covered)
    assert min(prices) >= 0 and len(prices) == len(triangles)
    per_asset = np.array(prices[1:]) / np.array(triangles[1:])
    assert np.allclose(per_asset, per_asset[0])  # by triangles, not by each step's noise
    assert per_asset[0] == pytest.approx(1e-3, rel=0.3)
    assert sum(prices) == pytest.approx(truth[-1], rel=0.15)
    assert prices[0] == pytest.approx(truth[0], rel=0.3)  # the fixed cost goes first
    assert 0 < fixed < prices[0]
