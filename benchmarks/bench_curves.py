"""Compiled cost of one curve evaluation (value + slope), in ns.

Times :func:`vexatlab.curves.bezier.curve_eval_pair` inside a numba loop (the simulator's code
path) over 100 000 points spread over each curve's domain and 10 % beyond, reports the median
of 7 runs per curve. Run: ``python benchmarks/bench_curves.py``. Never asserted in tests.
"""

from __future__ import annotations

import os
import time

import numpy as np
from numba import njit

from vexatlab.curves.bezier import curve_eval_pair
from vexatlab.curves.tabulate import curve_domain
from vexatlab.presets import cat_soleus


@njit(cache=True)
def _loop_pair(row, xs):
    acc = 0.0
    for k in range(xs.shape[0]):
        v, s = curve_eval_pair(row, xs[k])
        acc += v + s
    return acc


@njit(cache=True)
def _loop_empty(row, xs):
    acc = 0.0
    for k in range(xs.shape[0]):
        acc += xs[k] * row[1]
    return acc


def _median_ns(fn, row, xs, repeats: int = 7) -> float:
    fn(row, xs[:10])  # compile
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn(row, xs)
        times.append((time.perf_counter_ns() - t0) / xs.shape[0])
    return float(np.median(times))


def main(n_points: int = 100_000) -> None:
    p = cat_soleus("elastic")
    rng = np.random.default_rng(0)
    print(f"vexatlab curve evaluation benchmark (os.cpu_count() = {os.cpu_count()}, "
          f"{n_points} points per run, median of 7 runs)")
    print(f"{'curve':34s} {'segments':>8s} {'value+slope ns/eval':>20s}")
    overhead = None
    for name in ("active_force_length_calibrated", "force_velocity", "fiber_force_length",
                 "titin_proximal", "tendon_force_length", "tendon_stiffness", "compressive"):
        c = p.curves[name]
        xs = rng.permutation(curve_domain(c.x_end, n_points))
        if overhead is None:
            overhead = _median_ns(_loop_empty, c.packed, xs)
        ns = _median_ns(_loop_pair, c.packed, xs) - overhead
        print(f"{name:34s} {c.n_segments:8d} {ns:20.1f}")
    print(f"(loop overhead {overhead:.1f} ns/iteration subtracted)")


if __name__ == "__main__":
    main()
