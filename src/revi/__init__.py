"""REVI: adaptive render-video streaming."""

__version__ = "0.1.0"
