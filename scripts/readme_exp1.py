"""Rewrite the numbers of README.md's Experiment 1 table from a results folder's
`exp1_table.csv` (saving / mean client time at each target; a fixed policy's one cell),
keeping the table's hand-written "the paper" column.

    python scripts/readme_exp1.py README.md docs/results/medium/exp1_table.csv
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

SETTINGS = {"TPV": "tpv", "FPV": "fpv", "VR": "vr"}
MODES = {"foreground": "client-foreground", "background": "client-background"}
TARGETS = ("0.3", "0.5", "0.7")


def _cell(row: dict, target: str) -> str:
    return f"{100 * float(row['saving@' + target]):.1f}% / {float(row['c@' + target]):.2f}"


def rewrite(line: str, rows: dict) -> str:
    """`line` with its numbers from `rows`, if it is a row of the table."""
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    if not line.startswith("| ") or len(cells) != 7:
        return line
    setting, mode, policy, *_, paper = cells
    if setting not in SETTINGS or mode not in MODES:
        return line
    row = rows[(SETTINGS[setting], MODES[mode], policy)]
    if policy.startswith("fixed"):  # a fixed policy ignores the target: one cell
        values = [_cell(row, TARGETS[0]), "(same)", "(same)"]
    else:
        values = [_cell(row, t) for t in TARGETS]
    return "| " + " | ".join([setting, mode, policy, *values, paper]) + " |"


def main(readme: str, table: str) -> None:
    records = csv.DictReader(Path(table).read_text().splitlines())
    rows = {(r["setting"], r["mode"], r["policy"]): r for r in records}
    lines = Path(readme).read_text().split("\n")
    Path(readme).write_text("\n".join(rewrite(line, rows) for line in lines))


if __name__ == "__main__":
    main(*sys.argv[1:3])
