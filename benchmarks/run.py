"""Run the benchmark suite: ``python benchmarks/run.py [--quick] [--json FILE] [--cases ...]``.

A thin wrapper around ``retrofit bench`` (:mod:`retrofit_control.bench`).
"""

import sys

from retrofit_control.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
