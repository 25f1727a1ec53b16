"""`revi serve`, `revi play` and `revi schema`: streaming."""

from __future__ import annotations

import ssl
from pathlib import Path
from typing import Annotated

import typer

from revi.cli.common import AsJson, print_json
from revi.scene.errors import printable

TOKEN_ENV = "REVI_TOKEN"
TokenFile = Annotated[
    Path | None,
    typer.Option(help=f"Read the session token from this file (or set ${TOKEN_ENV})."),
]


def session_token(token: str | None, token_file: Path | None) -> str | None:
    """The session token: --token (visible in `ps`), else --token-file, else $REVI_TOKEN."""
    import os

    if token is not None and token_file is not None:
        raise typer.BadParameter("give --token or --token-file, not both")
    if token_file is not None:
        try:
            token = token_file.read_text().strip()
        except OSError as err:
            raise typer.BadParameter(f"cannot read {token_file}: {err.strerror}") from None
        if not token:
            raise typer.BadParameter(f"{token_file} holds no token")
    return token if token is not None else os.environ.get(TOKEN_ENV) or None


def serve(
    scene_dir: Annotated[Path, typer.Argument(help="The scene folder to stream.")],
    host: str = "127.0.0.1",
    port: Annotated[int, typer.Option(help="0: any free port (printed).")] = 8765,
    token: Annotated[str | None, typer.Option(help="Require this session token.")] = None,
    token_file: TokenFile = None,
    crf: Annotated[int | None, typer.Option(help="Fixed CRF (default: VMAF search).")] = None,
    target_vmaf: float = 95.0,
    refresh: Annotated[int, typer.Option(help="Intervals per manifest.")] = 1,
    request_timeout: Annotated[float, typer.Option(help="Seconds to wait for a request.")] = 30.0,
    estimator: Annotated[
        Path | None, typer.Option(help="b_vid and c from this estimator (REVI w/ RF).")
    ] = None,
    mask: Annotated[
        str, typer.Option(help="depth (holdouts from poses) | video (the coded mask stream)")
    ] = "depth",
    rate: Annotated[
        str, typer.Option(help="The layer's CRF: composite (searched) | scene (inherited)")
    ] = "composite",
    prices: Annotated[
        str | None,
        typer.Option(
            help="Probe prices: marginal (along the mode's order) | alone | live (marginal, "
            "a few sets refreshed an interval). Default: live with --live-pricing, else "
            "marginal."
        ),
    ] = None,
    paper: Annotated[
        bool, typer.Option(help="The paper's setup: --mask video --rate scene --prices alone")
    ] = False,
    live_pricing: Annotated[
        bool,
        typer.Option(
            help="Realtime: price the next interval beside the frames (a pricer process), "
            "not at the interval's start."
        ),
    ] = False,
    pricing_share: Annotated[
        float,
        typer.Option(
            min=0,
            help="--live-pricing: a manifest is priced only while the pricer's CPU is at "
            "most this share of the frames' (inf: every interval).",
        ),
    ] = 0.25,
    max_sessions: Annotated[
        int, typer.Option(min=1, help="Sessions at once; more are told busy.")
    ] = 8,
    grace: Annotated[
        float, typer.Option(min=0, help="Seconds a dropped session is kept for a resume.")
    ] = 10.0,
    cert: Annotated[Path | None, typer.Option(help="TLS certificate chain (PEM): wss://.")] = None,
    key: Annotated[Path | None, typer.Option(help="The certificate's private key (PEM).")] = None,
) -> None:
    """The REVI server: manifests, server-set video, client-set weights over WebSocket."""
    from revi.stream.manifest import MASK_METHODS
    from revi.stream.probe import PRICES
    from revi.stream.server import ServerConfig
    from revi.stream.server import serve as run
    from revi.stream.session import SERVER_RATES, StreamOptions

    if paper:
        mask, rate, prices = "video", "scene", "alone"
    if prices is None:
        prices = "live" if live_pricing else "marginal"
    for name, value, allowed in (
        ("mask", mask, MASK_METHODS),
        ("rate", rate, SERVER_RATES),
        ("prices", prices, PRICES),
    ):
        if value not in allowed:
            raise typer.BadParameter(f"{name} must be one of {', '.join(allowed)}")
    options = StreamOptions(
        target_vmaf=target_vmaf,
        crf=crf,
        refresh=refresh,
        estimator=str(estimator) if estimator else None,
        mask=mask,
        rate=rate,
        prices=prices,
        live_pricing=live_pricing,
        pricing_share=pricing_share,
    )
    token = session_token(token, token_file)
    if (cert is None) != (key is None):
        raise typer.BadParameter("give --cert and --key together")
    config = ServerConfig(
        scene_dir,
        host,
        port,
        token,
        request_timeout,
        options,
        max_sessions=max_sessions,
        grace=grace,
        cert=cert,
        key=key,
    )
    try:
        config.tls()
    except (OSError, ssl.SSLError) as err:
        raise typer.BadParameter(f"cannot use the certificate: {err}") from None
    run(config)


def play(
    url: Annotated[str, typer.Argument(help="ws://HOST:PORT of a revi server.")],
    scene: Annotated[Path, typer.Option(help="The client's own copy of the scene folder.")],
    out: Annotated[Path, typer.Option(help="Folder for composite.mp4, metrics, summary.")],
    mode: Annotated[str, typer.Option(help="client-foreground | client-background")] = (
        "client-background"
    ),
    target_time: Annotated[float | None, typer.Option(help="Theta: normalised client time.")] = (
        None
    ),
    target_kbps: Annotated[float | None, typer.Option(help="A bitrate target instead.")] = None,
    token: str | None = None,
    token_file: TokenFile = None,
    realtime: Annotated[bool, typer.Option(help="Pace at fps; late frames skipped.")] = False,
    pace: Annotated[
        float | None,
        typer.Option(
            min=0.1, help="Realtime: stream at this many frames a second, not the scene's."
        ),
    ] = None,
    tracker: str = "moving-average",
    dither: Annotated[
        bool, typer.Option(help="Alternate neighbouring splits to meet Theta on average.")
    ] = False,
    ceiling: Annotated[
        bool, typer.Option(help="Theta never above the target (off: the paper's AIMD).")
    ] = True,
    deadline: Annotated[
        bool, typer.Option(help="Hold Theta per interval (<= 5% over), not on average.")
    ] = False,
    follow_link: Annotated[
        bool,
        typer.Option(
            help="Realtime: a kbps budget that follows the link's measured throughput "
            "(capped by --target-kbps): a narrower link moves work to the client."
        ),
    ] = False,
    full_cloud: Annotated[
        bool,
        typer.Option(
            help="The baseline: a plain full-cloud stream (everything rendered and encoded "
            "at the visually-lossless CRF; no manifest, probe, map or weights)."
        ),
    ] = False,
    codec: Annotated[
        str, typer.Option(help="The video codec to ask for: hevc | h264 (a browser's).")
    ] = "hevc",
    reference_cache: Annotated[
        Path | None,
        typer.Option(help="Keep and reuse the evaluation's full renders here (same scene)."),
    ] = None,
    cafile: Annotated[
        Path | None, typer.Option(help="wss://: trust this certificate (PEM), e.g. self-signed.")
    ] = None,
    overwrite: Annotated[
        bool, typer.Option(help="Replace the run already in --out (refused otherwise).")
    ] = False,
    as_json: AsJson = False,
) -> None:
    """A REVI client: decides the split per interval, renders its set, composes."""
    from revi.codec.video import VIDEO_CODECS
    from revi.control.split import MODES
    from revi.experiments.stream_report import headline
    from revi.stream.client import PlayOptions
    from revi.stream.play import play as run

    if mode not in MODES:
        raise typer.BadParameter(f"mode must be one of {sorted(MODES)}, got {mode!r}")
    if codec not in VIDEO_CODECS:
        raise typer.BadParameter(f"codec must be one of {list(VIDEO_CODECS)}, got {codec!r}")
    if target_time is not None and (target_kbps is not None or follow_link):
        raise typer.BadParameter("give --target-time, or --target-kbps / --follow-link")
    if follow_link and not realtime:
        raise typer.BadParameter("--follow-link measures the link: it needs --realtime")
    if target_time is None and target_kbps is None and not follow_link:
        target_time = 0.5
    if pace is not None and not realtime:
        raise typer.BadParameter("--pace sets the realtime rate: it needs --realtime")
    if full_cloud and (target_kbps is not None or follow_link):
        raise typer.BadParameter("--full-cloud decides nothing: no --target-kbps, --follow-link")
    options = PlayOptions(
        mode,
        target_time,
        target_kbps,
        realtime,
        tracker,
        dither,
        ceiling,
        deadline,
        follow_link,
        full_cloud,
        pace,
        codec,
    )
    token = session_token(token, token_file)
    summary = run(url, scene, out, options, token, reference_cache, cafile, overwrite)
    if as_json:
        print_json(summary.to_json())
    else:
        typer.echo(printable(f"{summary.scene} {headline(summary)}"))


def schema(
    out: Annotated[Path, typer.Option(help="Where to write it.")] = Path(
        "docs/manifest.schema.json"
    ),
) -> None:
    """Write the manifest's JSON Schema."""
    from revi.stream.manifest import write_schema

    typer.echo(str(write_schema(out)))
