"""Wall time of whole commands, as a user runs them: `vexatlab compare`, `vexatlab paper`, the
Kirsch study, and the one-off numba compile.

Usage::

    python benchmarks/bench_commands.py [--repeats 3] [--what compare,paper,study,compile]

Each repeat runs the command as a subprocess into a fresh temporary folder (an empty trial
cache, a warm numba cache: the compile is measured separately). ``compile`` runs a fresh
interpreter with an empty ``NUMBA_CACHE_DIR`` and times ``vexatlab.simulate.warm_up()``
(every registered model's kernels), i.e. the one-off cost of a new install. Prints the median
of the repeats with the core count and the load average before and after, so a busy machine is
visible in the numbers.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

COMMANDS: dict[str, list[str]] = {
    "compare": ["compare", "--models", "vexat,hill,ehtm", "--no-progress"],
    "paper": ["paper", "--no-progress"],
    "study": ["study", "kirsch1994", "--no-progress"],
}


def _wall(args: list[str], env: dict[str, str] | None = None) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--what", default="compare,paper,study,compile")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}, load average before: {os.getloadavg()}")
    for what in args.what.split(","):
        times = []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                if what == "compile":
                    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba"))
                    times.append(_wall([sys.executable, "-c",
                                        "from vexatlab.simulate import warm_up; warm_up()"],
                                       env))  # fmt: skip
                else:
                    cmd = [sys.executable, "-m", "vexatlab.cli", *COMMANDS[what],
                           "--out", os.path.join(tmp, "out")]  # fmt: skip
                    times.append(_wall(cmd))
            print(f"  {what}: {times[-1]:.1f} s")
        print(f"{what}: median {statistics.median(times):.1f} s over {len(times)} runs "
              f"(min {min(times):.1f}, max {max(times):.1f})")  # fmt: skip
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
