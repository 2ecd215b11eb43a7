"""Wall time of one Kirsch trial (6.15 s simulated, 2048 output samples) per model × tendon.

Usage::

    python benchmarks/bench_simulate.py [--repeats 5] [--scipy] [--accuracy] [--output step|dense]
        [--jacobian analytic|finite-difference]

Prints the median (and min/max) wall time of ``vexatlab.simulate.simulate`` with the reference
settings (compiled Rosenbrock, rtol = atol = 1e-6, max step 1 ms) on the 1.6 mm / 90 Hz
waveform at the 5 N operating point, the work counters of the last run (accepted and rejected
steps, vector-field and Jacobian evaluations), the core count and the load average (the box is
shared: read every number next to it). The first call of each variant is timed separately as
"first": it includes numba compilation or loading the on-disk cache, so compilation never enters
the median. ``--scipy`` also runs scipy's ``solve_ivp`` Radau on the same trial at the same
settings and prints the ratio. ``--accuracy`` runs the Radau oracle (rtol 1e-10, atol 1e-12) on
the full trial and prints the largest tendon-force difference of the compiled path at the
reference tolerances and at rtol = atol = 1e-10. ``--output`` selects how the compiled path
produces its samples (``simulate``'s ``output``: ``step``, the default, lands a step on every
output time; ``dense`` steps freely and interpolates with the continuous extension). Speed is
measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

import perturbations
from vexatlab.presets import cat_soleus
from vexatlab.simulate import kirsch_activation, kirsch_operating_point, simulate


def _load() -> str:
    try:
        return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "load average n/a"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scipy", action="store_true", help="time scipy Radau at the same settings")
    ap.add_argument("--accuracy", action="store_true")
    ap.add_argument("--output", choices=("step", "dense"), default="step")
    ap.add_argument("--jacobian", choices=("analytic", "finite-difference"), default="analytic")
    args = ap.parse_args()
    ws = perturbations.reference_waveforms()
    w = ws.get(1.6, 90)
    print(
        f"cpu_count = {os.cpu_count()}; Kirsch trial 1.6 mm / 90 Hz, 5 N, 2048 samples; "
        f"output = {args.output}; jacobian = {args.jacobian}"
    )
    print(f"before: {_load()}")
    print(
        f"{'model':6s} {'tendon':8s} {'first s':>8s} {'median s':>9s} {'min s':>8s} {'max s':>8s}"
        f" {'steps':>6s} {'rejected':>8s} {'f evals':>8s} {'J evals':>7s}"
    )
    for model in ("vexat", "hill"):
        for tendon in ("elastic", "rigid"):
            p = cat_soleus(tendon=tendon, model=model)
            lp0 = kirsch_operating_point(p)
            a = kirsch_activation(p, lp0, 5.0)
            damping = 0.1 if tendon == "elastic" else 0.0
            call = (model, p, ws.time_s, lp0 + w.length_m, w.velocity_m_per_s, a)
            t0 = time.perf_counter()
            kw = {"hill_fiber_damping": damping, "output": args.output, "jacobian": args.jacobian}
            r = simulate(*call, **kw)  # compiles or loads the cache
            first = time.perf_counter() - t0
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                r = simulate(*call, **kw)
                times.append(time.perf_counter() - t0)
            s = r.solver
            med = statistics.median(times)
            print(
                f"{model:6s} {tendon:8s} {first:8.2f} {med:9.3f} {min(times):8.3f} "
                f"{max(times):8.3f} {s['n_steps']:6d} {s['n_rejected']:8d} {s['n_rhs']:8d} "
                f"{s['n_jacobian']:7d}"
            )
            if args.scipy:
                t0 = time.perf_counter()
                o = simulate(*call, hill_fiber_damping=damping, method="scipy")
                t_scipy = time.perf_counter() - t0
                dev = np.max(np.abs(o.tendon_force_N - r.tendon_force_N)) / np.max(
                    np.abs(o.tendon_force_N)
                )
                print(
                    f"       scipy Radau, same settings: {t_scipy:.2f} s = {t_scipy / med:.0f} x "
                    f"the compiled median (max |ΔF|/max|F| between them {dev:.1e})"
                )
            if args.accuracy:
                t0 = time.perf_counter()
                o = simulate(
                    *call, hill_fiber_damping=damping, method="scipy", rtol=1e-10, atol=1e-12
                )
                t_oracle = time.perf_counter() - t0
                tight = simulate(*call, **kw, rtol=1e-10, atol=1e-10)
                scale = np.max(np.abs(o.tendon_force_N))
                e_ref = np.max(np.abs(r.tendon_force_N - o.tendon_force_N)) / scale
                e_tight = np.max(np.abs(tight.tendon_force_N - o.tendon_force_N)) / scale
                print(
                    f"       oracle {t_oracle:.1f} s; max |ΔF|/max|F|: reference settings "
                    f"{e_ref:.2e}, rtol=atol=1e-10 {e_tight:.2e} "
                    f"({tight.solver['wall_time_s']:.3f} s)"
                )
    print(f"after: {_load()}")


if __name__ == "__main__":
    main()
