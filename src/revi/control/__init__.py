"""The client's decision logic: splits, AIMD, trackers, device adaptation.

Pure Python + NumPy, no I/O: it runs in the client's loop every interval."""

from revi.control.adapter import ResourceAdapter
from revi.control.aimd import Aimd, AimdBitrate
from revi.control.split import (
    ORDERS,
    AssetEstimate,
    BestSplit,
    Split,
    best_split,
    dual_split,
    fixed_k,
    waterfill,
)
from revi.control.trackers import Kalman, MovingAverage

__all__ = [
    "ORDERS",
    "Aimd",
    "AimdBitrate",
    "AssetEstimate",
    "BestSplit",
    "Kalman",
    "MovingAverage",
    "ResourceAdapter",
    "Split",
    "best_split",
    "dual_split",
    "fixed_k",
    "waterfill",
]
