"""Executors: where independent jobs run (local processes by default)."""
