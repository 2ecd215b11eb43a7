"""Where the warm Kirsch 1994 study's wall time goes, phase by phase, and what one trial costs.

Usage::

    python benchmarks/bench_study_phases.py [--repeats 3]

Each repeat runs ``vexatlab study kirsch1994`` in a fresh interpreter (a subprocess, as a user
runs it) into a fresh temporary folder with a warm numba cache, the study's functions wrapped
with timers: imports and the command line, the reference data, loading the kernels
(``warm_up``), building the waveforms (``preload``), the trials on the worker pool, the
tables, the figures, the report, and the interpreter's exit. Then, in this process, a sample
of the trials runs one by one to split a trial's CPU time into the integrator, the system
identification and the rest, with the integrator's step counts. Prints the median of each
phase over the repeats, the core count and the load average.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

# the study, phase by phase, in a fresh interpreter: prints "phase seconds" lines
_PHASES = r"""
import functools, sys, time
T0 = time.perf_counter()
from vexatlab.cli import main
import reports
import vexatlab.experiments.kirsch1994_study as st
seen = {}
def timed(mod, name, label):
    f = getattr(mod, name)
    @functools.wraps(f)
    def w(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            seen[label] = seen.get(label, 0.0) + time.perf_counter() - t
    setattr(mod, name, w)
timed(st, "read_kirsch1994", "reference data")
timed(st, "warm_up", "kernels loaded (warm_up)")
timed(st.k94, "preload", "waveforms built (preload)")
timed(st, "run_trials", "trials incl. the two above")
timed(reports, "summarise", "summary")
timed(reports, "write_study_outputs", "tables and figures")
timed(reports, "build_report", "report.html")
seen["imports"] = time.perf_counter() - T0
sys.argv = ["vexatlab", "study", "kirsch1994", "--out", sys.argv[1], "--no-progress"]
try:
    main()  # exits non-zero after a failed trial: the benchmark then fails (check=True)
finally:
    seen["in-process total"] = time.perf_counter() - T0
    for k, v in seen.items():
        print(f"{k}\t{v}")
"""


def _phases(repeats: int) -> None:
    runs: list[dict[str, float]] = []
    for _ in range(repeats):
        load = os.getloadavg()
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            done = subprocess.run([sys.executable, "-c", _PHASES, os.path.join(tmp, "k94")],
                                  check=True, capture_output=True, text=True)  # fmt: skip
            wall = time.perf_counter() - t0
        lines = [line.split("\t") for line in done.stdout.splitlines() if "\t" in line]
        row = {key: float(value) for key, value in lines}
        row["trials on the pool"] = (row["trials incl. the two above"]
                                     - row["kernels loaded (warm_up)"]
                                     - row["waveforms built (preload)"])  # fmt: skip
        row["process start and exit"] = wall - row["in-process total"]
        row["command wall"] = wall
        runs.append(row)
        print(f"  run: {wall:.1f} s wall (load before {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})")
    print(f"phases, median of {repeats} (cores: {os.cpu_count()}):")
    for key in ("imports", "reference data", "kernels loaded (warm_up)",
                "waveforms built (preload)", "trials on the pool", "summary",
                "tables and figures", "report.html", "process start and exit",
                "command wall"):  # fmt: skip
        print(f"  {key:28s} {statistics.median(r[key] for r in runs):6.2f} s")


def _one_trial(every: int) -> None:
    """One trial's CPU time split (integrator, system identification, the rest), serially."""
    import sysid
    import vexatlab.simulate as sim
    from vexatlab.experiments import kirsch1994 as k94

    sim.warm_up()
    specs = k94.trial_specs(models=k94.FIT_MODELS, tendons=k94.TENDONS, forces_N=k94.FORCES_N,
                            seed=0, variant="reference")[::every]  # fmt: skip
    k94.preload(specs)
    spent = {"simulate": 0.0, "sysid.analyse": 0.0}
    steps: list[tuple[str, int, float]] = []
    originals = {"simulate": sim.simulate, "sysid.analyse": sysid.analyse}

    def timer(name):
        def w(*a, **k):
            t = time.process_time()
            out = originals[name](*a, **k)
            spent[name] += time.process_time() - t
            if name == "simulate":
                steps.append((f"{a[0]} {k.get('tendon')}", out.solver["n_steps"],
                              time.process_time() - t))  # fmt: skip
            return out

        return w

    sim.simulate, sysid.analyse = timer("simulate"), timer("sysid.analyse")
    try:
        t0 = time.process_time()
        for spec in specs:
            k94.run_trial(spec)
        total = time.process_time() - t0
    finally:
        sim.simulate, sysid.analyse = originals["simulate"], originals["sysid.analyse"]
    n = len(specs)
    print(f"one trial (CPU, mean of {n} of the 368, one process):")
    print(f"  total {total / n * 1e3:.1f} ms: simulate {spent['simulate'] / n * 1e3:.1f} ms, "
          f"sysid {spent['sysid.analyse'] / n * 1e3:.1f} ms, "
          f"rest {(total - sum(spent.values())) / n * 1e3:.1f} ms; "
          f"x 368 trials = {total / n * 368:.1f} CPU s")  # fmt: skip
    by_case: dict[str, list[tuple[int, float]]] = {}
    for case, n_steps, cpu in steps:
        by_case.setdefault(case, []).append((n_steps, cpu))
    for case, rows in by_case.items():
        n_steps = statistics.median(r[0] for r in rows)
        if not n_steps:
            print(f"  {case:14s} no integration (the state is at rest: closed form)")
            continue
        per_step = statistics.median(r[1] / r[0] for r in rows if r[0])
        print(f"  {case:14s} {n_steps:7.0f} steps, {per_step * 1e6:5.1f} us a step")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--every", type=int, default=6, help="trial sample: every N-th of the 368")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}, load average before: {os.getloadavg()}")
    _phases(args.repeats)
    _one_trial(args.every)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
