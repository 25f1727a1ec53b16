"""The client's decision logic: splits, AIMD, trackers, device adaptation, and the
controller that runs them in order.

Pure Python + NumPy, no I/O and no other stage: it runs in the client's loop every
interval, and any stage may use it (the mode and order names live here)."""

from revi.control.adapter import ResourceAdapter
from revi.control.aimd import Aimd, AimdBitrate
from revi.control.controller import Controller
from revi.control.split import (
    MODE_ORDER,
    MODES,
    ORDERS,
    AssetEstimate,
    BestSplit,
    Split,
    best_split,
    dual_split,
    fixed_k,
    mode_split,
    order_ids,
    set_time,
    subset_split,
    waterfill,
)
from revi.control.trackers import TRACKERS, Kalman, MovingAverage, make_tracker

__all__ = [
    "MODES",
    "MODE_ORDER",
    "ORDERS",
    "TRACKERS",
    "Aimd",
    "AimdBitrate",
    "AssetEstimate",
    "BestSplit",
    "Controller",
    "Kalman",
    "MovingAverage",
    "ResourceAdapter",
    "Split",
    "best_split",
    "dual_split",
    "fixed_k",
    "make_tracker",
    "mode_split",
    "order_ids",
    "set_time",
    "subset_split",
    "waterfill",
]
