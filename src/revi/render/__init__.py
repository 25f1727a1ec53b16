"""Rendering: scenes posed from control weights, drawn headless."""
