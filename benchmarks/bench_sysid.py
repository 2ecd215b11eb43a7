"""Speed of the per-trial analysis (``sysid.analyse``) and of the waveform generator.

Run: ``python benchmarks/bench_sysid.py``. Never asserted in the tests.
"""

from __future__ import annotations

import time

import numpy as np

import perturbations
import sysid


def _best_of(fn, repeat: int = 20) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), float(np.min(times))


def main() -> None:
    med, best = _best_of(perturbations.reference_waveforms, 10)
    print(f"reference_waveforms (9 waveforms): median {med * 1e3:.1f} ms, best {best * 1e3:.1f} ms")
    ws = perturbations.reference_waveforms()
    rng = np.random.default_rng(0)
    for bw in (15, 35, 90):
        w = ws.get(1.6, bw)
        y = 4460.0 * w.length_m + 8.9 * w.velocity_m_per_s
        y = y + rng.standard_normal(y.size) * np.std(y) / 10
        for objective in ("reference", "least-squares"):
            med, best = _best_of(
                lambda w=w, y=y, bw=bw, objective=objective: sysid.analyse(
                    w.length_m, y, w.velocity_m_per_s, 333.0, bw, objective=objective
                )
            )
            print(
                f"analyse {bw:>2} Hz {objective:<13}: median {med * 1e3:.1f} ms, "
                f"best {best * 1e3:.1f} ms"
            )


if __name__ == "__main__":
    main()
