"""Sweep throughput: trials per second with the local process pool and with a Dask
LocalCluster, and the peak memory of the client and of a worker.

Usage::

    nice -n 5 python benchmarks/bench_sweep.py [--trials 1000,10000] [--workers 2] [--batch 20]

For each size, a Latin-hypercube sweep of the VEXAT elastic-tendon cat soleus (crossbridge
stiffness and damping, 1.6 mm / 90 Hz at 5 N, no sensitivity trials) runs into a fresh folder
once with ``--executor local`` and once with ``--executor dask-local`` (numba's cache warm).
Every run is its own Python process, so its peak RSS (``ru_maxrss``) is its own: the client's
(for ``dask-local`` it includes the scheduler, which runs in the client process), and the
largest worker's: each worker's own ``ru_maxrss`` (``local``: written by every pool process
after each of its trials, :func:`measured_trial`; ``dask-local``: asked for before the cluster
closes). ``children_peak_rss_MiB`` (``local``) is the client's ``RUSAGE_CHILDREN``, the largest
of *every* child it waited for: the pool's workers but also the compile helper that
:func:`vexatlab.simulate.warm_up` forks, whose RSS counts the client's pages at the fork, so it
is not a worker's figure. A forked worker's RSS also counts the client's pages it shares. Two
sizes show whether the memory grows with the number of trials. The load average (the machine
is shared) is printed before and after each run.

``--fake`` swaps the simulation for a trial that costs nothing (:func:`fake_trial`), to
measure the memory of the client and the workers at 10^4-10^5 trials in minutes::

    nice -n 5 python benchmarks/bench_sweep.py --fake --trials 10000,100000 --batch 100
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = """
model = "vexat"
tendon = "elastic"
[protocol]
amplitude_mm = 1.6
bandwidth_hz = 90.0
force_N = 5.0
[sample]
method = "latin-hypercube"
n = {n}
seed = 1
[sensitivity]
relative_step = 0.0
[parameters]
"sarcomere.crossbridge_stiffness_norm" = {{min = 30.0, max = 70.0}}
"sarcomere.crossbridge_damping_norm" = {{min = 0.2, max = 0.5}}
"""


def fake_trial(spec):
    """A stand-in for the VEXAT trial that costs nothing (``--fake``): the same row fields as
    :func:`vexatlab.experiments.sweep.sweep_trial`, so the runner, the cache and the result
    assembly do all their work, and the client's memory can be measured at 10^5 trials in
    minutes. Its numbers are not a muscle's."""
    from vexatlab.study import TrialResult

    k = 1000.0 * spec["overrides"]["sarcomere.crossbridge_stiffness_norm"]
    b = 10.0 * spec["overrides"]["sarcomere.crossbridge_damping_norm"]
    row = {"stiffness_N_per_m": k, "damping_Ns_per_m": b, "vaf": 0.9, "band_lo_hz": 4.0,
           "band_hi_hz": 90.0, "nominal_force_N": 5.0, "activation": 0.2,
           "norm_stiffness_per_mm": k / 5000.0, "norm_damping_s_per_mm": b / 5000.0,
           "vaf_percent": 90.0}  # fmt: skip
    return TrialResult(row=row)


#: Folder where each local pool worker writes its own peak RSS (:func:`measured_trial`).
PEAK_DIR_ENV = "BENCH_SWEEP_PEAK_DIR"
#: The trial :func:`measured_trial` runs (set by :func:`one_run` before the pool forks).
_TRIAL = None


def measured_trial(spec):
    """The sweep's trial (or :func:`fake_trial`), then this process's own peak RSS
    (``ru_maxrss``, KiB) to ``$BENCH_SWEEP_PEAK_DIR/<pid>``: each local pool worker's own peak.
    The client's ``RUSAGE_CHILDREN`` cannot tell a worker from the other children it forked."""
    result = _TRIAL(spec)
    peak_dir = os.environ.get(PEAK_DIR_ENV)
    if peak_dir:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        Path(peak_dir, str(os.getpid())).write_text(str(peak))
    return result


def one_run(n: int, executor: str, workers: int, batch: int, fake: bool = False) -> dict:
    """One sweep of ``n`` trials in this process; its wall time, rate and peak memory
    (``fake``: with :func:`fake_trial` in place of the simulation)."""
    from vexatlab.experiments import sweep as sw
    from vexatlab.experiments.sweep import run_sweep
    from vexatlab.simulate import warm_up

    global _TRIAL

    _TRIAL = fake_trial if fake else sw.sweep_trial
    sw.sweep_trial = measured_trial  # run_sweep looks the trial function up when it runs
    warm_up()  # numba's cache loaded (compiled on the first run ever), outside the timing
    with tempfile.TemporaryDirectory() as tmp:
        peak_dir = Path(tmp) / "worker-peaks"
        peak_dir.mkdir()
        os.environ[PEAK_DIR_ENV] = str(peak_dir)  # the pool's workers fork with it
        spec = Path(tmp) / "sweep.toml"
        spec.write_text(SPEC.format(n=n))
        load_before = os.getloadavg()
        t0 = time.perf_counter()
        cpu0 = os.times()
        m = run_sweep(spec, Path(tmp) / "out", executor=executor, jobs=workers,
                      workers=workers, batch_size=batch, progress=False,
                      echo=lambda _m: None)  # fmt: skip
        wall_s = time.perf_counter() - t0
        cpu1 = os.times()
        cache_files = len(list((Path(tmp) / "out" / "cache" / "batches").iterdir()))
        # dask-local: the manifest's; local: each pool worker's own (measured_trial)
        workers_mib = m.get("worker_peak_rss_MiB") or {
            f.name: int(f.read_text()) / 1024 for f in peak_dir.iterdir()}  # fmt: skip
    worker_mib = max(workers_mib.values()) if workers_mib else float("nan")
    return {
        "trials": n, "executor": executor, "workers": workers, "batch": batch, "fake": fake,
        "wall_s": round(wall_s, 1), "trials_per_s": round(n / wall_s, 3),
        "ok": m["counts"]["ok"], "cache_files": cache_files,
        "client_cpu_s": round(cpu1.user + cpu1.system - cpu0.user - cpu0.system, 1),
        "client_peak_rss_MiB": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "worker_peak_rss_MiB": round(worker_mib) if workers_mib else None,
        "workers_peak_rss_MiB": sorted(round(v) for v in workers_mib.values()),
        "children_peak_rss_MiB": round(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
                                       / 1024),  # every waited-for child, not only workers
        "load_before": [round(x, 2) for x in load_before],
        "load_after": [round(x, 2) for x in os.getloadavg()],
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", default="1000,10000")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--batch", type=int, default=20)
    ap.add_argument("--executors", default="local,dask-local")
    ap.add_argument("--fake", action="store_true",
                    help="memory only: a trial that costs nothing (fake_trial), e.g. "
                    "--fake --trials 10000,100000 --batch 100")  # fmt: skip
    ap.add_argument("--one", nargs=2, metavar=("N", "EXECUTOR"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        res = one_run(int(args.one[0]), args.one[1], args.workers, args.batch, args.fake)
        print(json.dumps(res), flush=True)
        return
    print(f"cores: {os.cpu_count()}, load average before: {os.getloadavg()}", flush=True)
    rates: dict[tuple[int, str], float] = {}
    for n in (int(v) for v in args.trials.split(",")):
        for executor in args.executors.split(","):
            out = subprocess.run(
                [sys.executable, __file__, "--one", str(n), executor, "--workers",
                 str(args.workers), "--batch", str(args.batch)] + (["--fake"] if args.fake else []),
                check=True, capture_output=True, text=True,
            )  # fmt: skip
            res = json.loads(out.stdout.strip().splitlines()[-1])
            rates[(n, executor)] = res["trials_per_s"]
            print(json.dumps(res), flush=True)
        if (n, "local") in rates and (n, "dask-local") in rates:
            overhead = 100.0 * (rates[(n, "local")] / rates[(n, "dask-local")] - 1.0)
            if not args.fake:
                print(f"n={n}: Dask overhead {overhead:+.1f} % (wall time, dask-local vs local)",
                      flush=True)  # fmt: skip
    print(f"load average after: {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
