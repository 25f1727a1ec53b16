"""`revi encode` and `revi vmaf`: the video codec and its quality."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from revi.cli.common import AsJson, print_json


def encode(
    source: Annotated[Path, typer.Argument(help="A folder of PNG frames, or a video.")],
    target_vmaf: float = 95.0,
    interval: int = 120,
    fps: int = 60,
    preset: str = "ultrafast",
    as_json: AsJson = False,
) -> None:
    """Visually-lossless HEVC (low-latency recipe) per interval: CRF, kbps, VMAF."""
    from revi.codec.frames import read_frames
    from revi.measure.rate import interval_report

    report = interval_report(read_frames(source), fps, target_vmaf, interval, preset)
    if as_json:
        print_json(report)
        return
    for r in report["intervals"]:
        typer.echo(f"interval {r['interval']}: crf {r['crf']}, {r['kbps']} kbps, vmaf {r['vmaf']}")
    typer.echo(
        f"total {report['kbps']} kbps over {report['frames']} frames; "
        f"encode {report['encode_fps']} fps"
    )


def vmaf_cmd(reference: Path, distorted: Path, fps: int = 60, as_json: AsJson = False) -> None:
    """VMAF (libvmaf, standard model), PSNR and SSIM of DISTORTED against REFERENCE."""
    from revi.codec.frames import read_frames
    from revi.codec.quality import quality_report

    report = quality_report(read_frames(reference), read_frames(distorted), fps)
    if as_json:
        print_json(report)
    else:
        for key, value in report.items():
            typer.echo(f"{key:>10}: {value}")
