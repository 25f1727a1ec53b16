"""Mutation fuzzing of every parser a peer or a file can reach (tests/fixtures/fuzzing.py):
the glTF reader, scene.json, scene folders with links, devices and FIFOs, the wire
chunks, the control messages (manifest, request, hello, ack), the weight bitstream, the
codebook files, the mask packets, and MODEL and MASK chunks through a client pipeline.
Prints, per parser, the cases run, how many the parser accepted, the crashes (an
exception other than its documented error class, or an error without a message; the
first one named), the cases over their memory budget (tracemalloc's peak over 64 bytes a
byte of input, at least 8 MiB, at most 256 MB), the largest peak and the slowest case.
`--cases` per parser (default 10,000). Prints JSON; exits 1 on any crash or case over
budget."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

from _timing import print_figures  # noqa: E402
from tests.fixtures.fuzzing import run_all  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    reports = run_all(args.cases, args.seed)
    print_figures({"parsers": reports})
    if any(r["crashes"] or r["over_budget"] for r in reports):
        sys.exit(1)


if __name__ == "__main__":
    main()
