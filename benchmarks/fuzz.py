"""Mutation fuzzing of every parser a peer or a file can reach (tests/fixtures/fuzzing.py):
the glTF reader, scene.json, the wire chunks, the control messages (manifest, request,
hello, ack), the weight bitstream, the codebook files and the mask packets. Prints, per
parser, the cases run, how many the parser accepted, the crashes (an exception other
than its documented error class, or an error without a message; the first one named)
and the slowest case. `--cases` per parser (default 10,000). Prints JSON."""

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
    print_figures({"parsers": run_all(args.cases, args.seed)})


if __name__ == "__main__":
    main()
