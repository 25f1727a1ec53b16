"""One split measured: the server set rendered and encoded (with its mask stream when
the background is on the client), the client set rendered and timed, and the composite
the viewer sees, scored against the full render."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.mask import mask_stream
from revi.codec.quality import VMAF_TARGET, visually_lossless, vmaf
from revi.codec.video import HevcDecoder, HevcEncoder, Recipe
from revi.render.compose import composite
from revi.render.layer import RenderSession
from revi.scene.host import SceneHost


@dataclass(frozen=True)
class SplitOutcome:
    server_kbps: float  # the server set's video at its visually-lossless CRF (+ mask)
    client_ms: float  # mean client render ms per frame (0: no client set)
    composite_vmaf: float


def measure_split(
    session: RenderSession,
    frames: Sequence[int],
    client: Sequence[str],
    server: Sequence[str],
    background_on_client: bool,
    reference: Sequence[np.ndarray],
    fps: int,
    recipe: Recipe,
) -> SplitOutcome:
    """The split's measured costs and its composite's VMAF against `reference`."""
    server_kbps, decoded, masks = 0.0, [None] * len(frames), [None] * len(frames)
    if server:
        layers = [
            session.render(f, visible=server, background=None if background_on_client else "scene")
            for f in frames
        ]
        rgb = [layer.rgb for layer in layers]
        search = visually_lossless(rgb, fps, VMAF_TARGET, recipe)
        units = HevcEncoder(*session.size, fps, recipe.with_crf(search.crf)).encode_all(rgb)
        decoded = HevcDecoder().decode_all(units)
        server_kbps = search.kbps
        if background_on_client:
            report = mask_stream([layer.mask for layer in layers], fps)
            server_kbps += report.kbps
            masks = list(report.decoded)
    client_ms, shown = [], []
    for i, f in enumerate(frames):
        layer = None
        if client:
            background = "scene" if background_on_client else None
            layer = session.render(f, visible=client, background=background)
            client_ms.append(1000 * layer.seconds)
        shown.append(composite(decoded[i] if server else None, layer, masks[i]))
    return SplitOutcome(
        server_kbps,
        float(np.mean(client_ms)) if client_ms else 0.0,
        vmaf(shown, list(reference), fps).mean,
    )


def weights_kbps(host: SceneHost, ids: Sequence[str], frames: np.ndarray) -> float:
    """The control weights' kbps of the dynamic assets among `ids` over `frames`, each
    at its codebook's offered d."""
    fps = host.scene.fps
    return sum(
        host.codebooks[a].kbps(host.scene.assets[a], host.state.assets[a].weights[frames], fps)
        for a in ids
        if a in host.codebooks
    )
