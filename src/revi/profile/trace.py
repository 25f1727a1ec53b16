"""Trace tables: measured outcomes per clip, interval, order and split, the input of the
simulator (and, later, of the estimators).

A trace is a folder with two CSV tables (one row per line, a header line first):

`assets.csv` — per clip, interval and asset in view:
| column | meaning |
|---|---|
| clip, interval, asset, kind | where and what |
| distance | mean distance to the camera over the interval (m) |
| c_alone | render time of the asset alone, normalised by the full-scene server time |
| kbps_alone | visually-lossless video kbps of the asset alone on a neutral background |
| kbps_weights | control-weight kbps at the rate search's d |
| c_pred, kbps_pred | an estimator's predictions for the interval (empty until trained) |
| box_x0, box_y0, box_x1, box_y1 | screen box over the interval, pixels (occlusion-aware) |

`splits.csv` — per clip, interval, order and split k (the client takes the first k):
| column | meaning |
|---|---|
| clip, interval, order, k | which split |
| server_kbps | measured visually-lossless kbps of the server set (+ mask, farthest-first) |
| weights_kbps | control-weight kbps of the client set |
| client_c | measured client render time, normalised |
| full_cloud_kbps | the whole scene with the same recipe |
| full_scene_ms | the server's render time of the whole scene |
| composite_vmaf | VMAF of the composite against the full render |
"""

from __future__ import annotations

import csv
from dataclasses import asdict, dataclass, fields
from pathlib import Path


@dataclass(frozen=True)
class AssetRow:
    clip: str
    interval: int
    asset: str
    kind: str
    distance: float
    c_alone: float
    kbps_alone: float
    kbps_weights: float
    c_pred: float | None = None
    kbps_pred: float | None = None
    box_x0: float | None = None
    box_y0: float | None = None
    box_x1: float | None = None
    box_y1: float | None = None

    @property
    def box(self) -> tuple[float, float, float, float] | None:
        if self.box_x0 is None:
            return None
        return (self.box_x0, self.box_y0, self.box_x1, self.box_y1)


@dataclass(frozen=True)
class SplitRow:
    clip: str
    interval: int
    order: str
    k: int
    server_kbps: float
    weights_kbps: float
    client_c: float
    full_cloud_kbps: float
    full_scene_ms: float
    composite_vmaf: float

    @property
    def kbps(self) -> float:
        return self.server_kbps + self.weights_kbps


@dataclass
class Trace:
    assets: list[AssetRow]
    splits: list[SplitRow]

    def clips(self) -> list[str]:
        return sorted({r.clip for r in self.splits})

    def intervals(self, clip: str) -> list[int]:
        return sorted({r.interval for r in self.splits if r.clip == clip})

    def index(self) -> tuple[dict, dict]:
        """Lookups: (clip, interval) -> asset rows, (clip, interval, order, k) -> split row."""
        assets: dict = {}
        for r in self.assets:
            assets.setdefault((r.clip, r.interval), []).append(r)
        splits = {(r.clip, r.interval, r.order, r.k): r for r in self.splits}
        return assets, splits

    def save(self, folder: str | Path) -> Path:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        _write(folder / "assets.csv", AssetRow, self.assets)
        _write(folder / "splits.csv", SplitRow, self.splits)
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> Trace:
        folder = Path(folder)
        return cls(_read(folder / "assets.csv", AssetRow), _read(folder / "splits.csv", SplitRow))


def _write(path: Path, row_type, rows) -> None:
    names = [f.name for f in fields(row_type)]
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=names, lineterminator="\n")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: ("" if v is None else v) for k, v in asdict(r).items()})


def _read(path: Path, row_type) -> list:
    kinds = {f.name: f.type for f in fields(row_type)}
    try:
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read trace table ({exc.strerror})") from None
    out = []
    for n, raw in enumerate(rows, start=2):
        try:
            out.append(row_type(**{k: _parse(v, kinds[k]) for k, v in raw.items()}))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}, line {n}: {exc}") from None
    return out


def _parse(value: str, kind: str):
    if "None" in kind and value == "":
        return None
    if kind.startswith("int"):
        return int(value)
    if kind.startswith("float"):
        return float(value)
    return value
