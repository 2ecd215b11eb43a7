"""Sweep throughput: trials per second with the local process pool and with a Dask
LocalCluster, and the peak memory of the client and the workers.

Usage::

    python benchmarks/bench_sweep.py [--trials 2000,500] [--workers 2] [--batch 20]

For each size, a Latin-hypercube sweep of the VEXAT elastic-tendon cat soleus (crossbridge
stiffness and damping, 1.6 mm / 90 Hz at 5 N, no sensitivity trials) runs into a fresh folder
once with ``--executor local`` and once with ``--executor dask-local`` (numba's cache warm).
Two sizes show whether the memory grows with the number of trials.
"""

from __future__ import annotations

import argparse
import os
import resource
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




def main() -> None:
    from vexatlab.experiments.sweep import run_sweep
    from vexatlab.simulate import warm_up

    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", default="2000,500")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--batch", type=int, default=20)
    args = ap.parse_args()
    warm_up()
    print(f"cores: {os.cpu_count()}, load average before: {os.getloadavg()}")
    for n in (int(v) for v in args.trials.split(",")):
        with tempfile.TemporaryDirectory() as tmp:
            spec = Path(tmp) / "sweep.toml"
            spec.write_text(SPEC.format(n=n))
            rates = {}
            for executor in ("local", "dask-local"):
                out = Path(tmp) / executor
                t0 = time.perf_counter()
                m = run_sweep(spec, out, executor=executor, jobs=args.workers,
                              workers=args.workers, batch_size=args.batch, progress=False,
                              echo=lambda _m: None)  # fmt: skip
                wall = time.perf_counter() - t0
                rates[executor] = n / wall
                print(f"n={n} {executor}: {wall:.1f} s, {n / wall:.2f} trials/s, "
                      f"{m['counts']['ok']} ok")  # fmt: skip
            client_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
            child_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
            overhead = 100.0 * (rates["local"] / rates["dask-local"] - 1.0)
            print(f"n={n}: Dask overhead {overhead:+.1f} % (time), peak RSS so far: client "
                  f"{client_mb:.0f} MiB, largest child process {child_mb:.0f} MiB")  # fmt: skip
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
