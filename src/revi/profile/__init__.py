"""Profiling: measured outcomes of every split of every interval (the trace tables)."""
