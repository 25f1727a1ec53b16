"""Codecs: HEVC low-latency video, quality metrics, and the control-weight bitstream."""
