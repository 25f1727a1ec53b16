import numpy as np
import pytest

from revi import render
from revi.codec.video import Recipe
from revi.control.split import MODE_ORDER, order_ids
from revi.measure.layers import kbps_at_crf
from revi.measure.split import client_view, marginal_prices, render_client


@pytest.mark.parametrize("mode", ["client-background", "client-foreground"])
def test_marginal_prices_add_up_to_what_the_clients_set_costs(stream_host, mode):
    """Along the mode's order, the first k assets' kbps add up to the client's set of k
    encoded directly; every asset gets a price, none negative; client-background's chain
    starts with the background, which then carries the frame's fixed cost. (A set that
    costs less than a smaller one, from timing or codec noise, prices its asset at zero:
    the sums then follow the largest so far.)"""
    host = stream_host
    frames = list(range(4))
    recipe = Recipe(gop=host.scene.spec.interval).with_crf(24)
    session = render.open(host.scene)
    try:
        prices = marginal_prices(host, session, frames, mode, recipe)
        order = order_ids(host.distances(np.asarray(frames)), MODE_ORDER[mode])
        assert prices.order == tuple(order)
        assert set(prices.c_ms) == set(prices.kbps) == set(host.ids)
        assert min(prices.c_ms.values()) >= 0 and min(prices.kbps.values()) >= 0
        direct = []
        for k in (1, 2, 3):
            view = client_view(host, order[:k], order[k:])
            rgb = [render_client(session, f, view).rgb for f in frames]
            direct.append(kbps_at_crf(rgb, host.scene.fps, recipe))
            chained = sum(prices.kbps[a] for a in order[:k])
            assert chained == pytest.approx(max(direct), rel=1e-9)
        if mode == "client-background":
            assert order[0] in host.background()
            assert prices.kbps[order[0]] > max(prices.kbps[a] for a in order[1:])
    finally:
        session.close()
