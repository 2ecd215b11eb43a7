"""The EHTM against its oracles: the numbers behind ``tests/test_ehtm.py``'s tolerances.

Usage::

    python benchmarks/bench_ehtm_oracle.py

Prints

* static: the largest relative difference of the equilibrium tendon force from the paper's own
  MATLAB functions under Octave over the fixture's grid (``tests/fixtures/
  ehtm_octave_oracle.json``; the test allows 1e-9);
* trial: the RMS tendon-force difference from Octave's ode45 solution of the 1.6 mm / 90 Hz
  trial as a percentage of the response RMS (the test allows 0.5 %), for inputs sampled at 10
  and 40 times the fixture's 1 kHz output rate (the simulator interpolates its inputs
  linearly: the difference is that interpolation, shrinking with the square of the spacing);
* hold: the largest force drift of a Kirsch hold of the cat soleus preset at the ten Kirsch
  forces (the test allows 1e-6 f_o), with the study's solver settings.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.interpolate import PPoly

from vexatlab.models import ehtm as E
from vexatlab.simulate import simulate

FIXTURE = Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "ehtm_octave_oracle.json"


def static_force(params: E.EhtmParameters, q: float, lp: float) -> float:
    """The model's static equilibrium tendon force [N] at activity q and path length lp [m]."""
    packed = E.MODEL.pack(params, "elastic")
    (lce,) = E.MODEL.initial_state(params, packed, q, lp, 0.0, "elastic")
    out, dy = np.empty(E.N_OUTPUTS), np.empty(2)
    E.evaluate(np.array([q, lce]), q, lp, 0.0, packed.constants, np.zeros((1, 1)), dy, out,
               np.empty(0), True, 1)  # fmt: skip
    return float(out[0])


def main() -> None:
    d = json.loads(FIXTURE.read_text(encoding="utf-8"))
    p = E.EhtmParameters(**d["parameters"])
    s = d["static"]
    rel = [abs(static_force(p, q, lp) / f - 1.0)
           for lp, q, f in zip(s["path_length_m"], s["activity"], s["tendon_force_N"],
                               strict=True)]  # fmt: skip
    print(f"static: {len(rel)} points, largest relative force difference {max(rel):.3e}")

    tr = d["trial"]
    pp = PPoly(np.asarray(tr["coefficients_m"]).T, np.asarray(tr["breaks_s"]))
    dpp = pp.derivative()
    t_ref, f_ref = np.asarray(tr["time_s"]), np.asarray(tr["tendon_force_N"])
    response = float(np.sqrt(np.mean((f_ref - f_ref[0]) ** 2)))
    for k in (10, 40):
        t = np.linspace(t_ref[0], t_ref[-1], k * (t_ref.size - 1) + 1)
        r = simulate("ehtm", p, t, tr["operating_path_length_m"] + pp(t), dpp(t), tr["activity"],
                     rtol=1e-9, atol=1e-12, max_step_s=1e-4)  # fmt: skip
        err = r.tendon_force_N[::k] - f_ref
        rms = float(np.sqrt(np.mean(err**2)))
        print(f"trial: inputs at {k} x 1 kHz: response RMS {response:.4f} N, difference RMS "
              f"{rms:.4e} N = {100 * rms / response:.4f} % of it, largest "
              f"{np.max(np.abs(err)):.4e} N")  # fmt: skip

    cat = E.cat_soleus_kbr1994()
    t = np.linspace(0.0, 2048 / 333.0, 2048)
    worst = 0.0
    for target in [2.5 + i for i in range(10)]:
        op = E.MODEL.operating_point(cat, "elastic", target)
        r = simulate("ehtm", cat, t, np.full(t.size, op.path_length_m), np.zeros(t.size),
                     op.excitation)  # fmt: skip
        worst = max(worst, float(np.max(np.abs(r.tendon_force_N - target))))
    print(f"hold: cat soleus at 2.5-11.5 N, largest drift {worst:.3e} N = "
          f"{worst / cat.max_isometric_force_N:.3e} f_o")  # fmt: skip


if __name__ == "__main__":
    main()
