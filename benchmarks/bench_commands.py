"""Wall time of whole commands, as a user runs them: `vexatlab compare`, `vexatlab paper`, the
Kirsch study, and the one-off numba compile (``paper``: also each part's own wall time, from
``paper.json``; two parts run at a time, so these overlap).

Usage::

    python benchmarks/bench_commands.py [--repeats 3] [--what compare,paper,study,compile]
    python benchmarks/bench_commands.py --what compile,compile-serial   # the two-process split
    python benchmarks/bench_commands.py --what compare-all --repeats 1  # issue 25 item 6

Each repeat runs the command as a subprocess into a fresh temporary folder (an empty trial
cache, a warm numba cache: the compile is measured separately). ``compile`` runs a fresh
interpreter with an empty ``NUMBA_CACHE_DIR`` and times ``vexatlab.simulate.warm_up()``
(every registered model's kernels), i.e. the one-off cost of a new install, with its
two-process split; ``compile-serial`` the same with ``VEXATLAB_COMPILE_HELPER=0`` (everything in
one process). Prints the median of the repeats with the core count, the load average before
each repeat, and the CPU seconds (user + system, the command and its waited-for children) next
to the wall time: on a shared machine the wall time depends on the other users' load, the CPU
time much less.
"""

from __future__ import annotations

import argparse
import json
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
    # issue 25 item 6: every built-in model on every experiment it can run, one report
    "compare-all": ["compare", "--protocol", "all", "--models",
                    "vexat,hill,ehtm,degroote2016,spring-damper", "--quick", "--no-progress"],
}


def _wall(args: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """(wall s, CPU s of the command and its children)."""
    before = os.times()
    t0 = time.perf_counter()
    subprocess.run(args, check=True, env=env, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = os.times()
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--what", default="compare,paper,study,compile")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}, load average before: {os.getloadavg()}")
    for what in args.what.split(","):
        times, cpus = [], []
        for _ in range(args.repeats):
            load = os.getloadavg()
            with tempfile.TemporaryDirectory() as tmp:
                if what in ("compile", "compile-serial"):
                    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba"))
                    if what == "compile-serial":
                        env["VEXATLAB_COMPILE_HELPER"] = "0"
                    wall, cpu = _wall([sys.executable, "-c",
                                       "from vexatlab.simulate import warm_up; warm_up()"],
                                      env)  # fmt: skip
                else:
                    cmd = [sys.executable, "-m", "vexatlab.cli", *COMMANDS[what],
                           "--out", os.path.join(tmp, "out")]  # fmt: skip
                    wall, cpu = _wall(cmd)
                    bench = os.path.join(tmp, "out", "benchmark", "benchmark.json")
                    if what == "compare-all" and os.path.isfile(bench):
                        with open(bench) as fh:
                            split = json.load(fh)["parts_wall_s"]
                        # the parts run one after another: they add up to the wall time
                        print("    per part: " + ", ".join(
                            f"{k} {v:.1f} s" for k, v in split.items()))  # fmt: skip
                    record = os.path.join(tmp, "out", "paper.json")
                    if what == "paper" and os.path.isfile(record):
                        with open(record) as fh:
                            parts = json.load(fh)["parts"]
                        # parts run two at a time: their walls overlap and add up to more
                        print("    per part: " + ", ".join(
                            f"{k} {v['wall_s']:.1f} s" for k, v in parts.items()))  # fmt: skip
            times.append(wall)
            cpus.append(cpu)
            print(f"  {what}: {wall:.1f} s wall, {cpu:.1f} s CPU "
                  f"(load before {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})")  # fmt: skip
        print(f"{what}: median {statistics.median(times):.1f} s over {len(times)} runs "
              f"(min {min(times):.1f}, max {max(times):.1f}); "
              f"CPU median {statistics.median(cpus):.1f} s")  # fmt: skip
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
