"""Wall time and peak memory of the whole Kirsch 1994 study (368 trials).

Usage: python benchmarks/bench_kirsch.py [--repeats 3] [--jobs N]

Each repeat runs the study into a fresh temporary folder (empty cache), then once more into the
same folder (full cache). Prints the median of the repeats and the machine's core count. Peak
memory is the maximum resident set size of this process and its worker processes.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

from vexatlab.experiments.kirsch1994_study import run_study


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=os.cpu_count())
    args = ap.parse_args()
    cold, warm = [], []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            m = run_study(Path(tmp), jobs=args.jobs, progress=False)
            cold.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_study(Path(tmp), jobs=args.jobs, progress=False)
            warm.append(time.perf_counter() - t0)
            print(f"  run: {cold[-1]:.1f} s cold, {warm[-1]:.2f} s cached, counts {m['counts']}")
    self_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    child_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(f"cores: {os.cpu_count()}, jobs: {args.jobs}, repeats: {args.repeats}")
    print(f"whole study, empty cache: median {statistics.median(cold):.1f} s")
    print(f"whole study, full cache:  median {statistics.median(warm):.2f} s")
    print(f"peak RSS: parent {self_kb / 1024:.0f} MiB, largest worker {child_kb / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
