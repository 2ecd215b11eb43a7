"""`vexatlab experiment ramp-impedance` (issue 15): K(t) and B(t) along an active stretch."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from vexatlab.experiments import common
from vexatlab.experiments import ramp_impedance as ri


def test_perturbation_is_band_limited_with_its_exact_velocity():
    x, v = ri.perturbation(3, 2000, ri.RATE_HZ, 0.05, 35.0)
    core = slice(200, 1800)
    assert np.sqrt(np.mean(x[core] ** 2)) * 1e3 > 0.04
    # v is the derivative of x: a central difference agrees up to its own gain error,
    # sin(w dt)/(w dt) - 1 = -3.2 % at the 35 Hz band edge (500 Hz sampling)
    fd = np.gradient(x, 1.0 / ri.RATE_HZ)
    rel = np.sqrt(np.mean((fd - v) ** 2) / np.mean(v**2))
    assert rel < 0.032 and np.corrcoef(fd, v)[0, 1] > 0.999
    spectrum = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(x.size, 1.0 / ri.RATE_HZ)
    assert spectrum[f > 70].sum() < 1e-3 * spectrum.sum()  # nothing far above 35 Hz
    assert x[0] == 0.0 and x[-1] == 0.0  # tapered: starts and ends at rest


def test_ramp_impedance_small_ensemble(tmp_path):
    out = tmp_path / "ramp"
    manifest = common.run_experiment(ri, out, models=["vexat"], tendons=["elastic"], jobs=1,
                                     progress=False,
                                     options={"quick": True, "realisations": 4})  # fmt: skip
    assert manifest["counts"]["ok"] == 4
    course = pd.read_csv(out / "time_varying_vexat_elastic.csv")
    assert list(course.columns[:3]) == ["time_s", "stiffness_N_per_m", "stiffness_se_N_per_m"]
    ramp = course[(course["time_s"] > 2.4) & (course["time_s"] < 3.4)]
    assert np.isfinite(ramp["stiffness_N_per_m"]).all() and (ramp["stiffness_N_per_m"] > 0).all()
    assert ramp["vaf"].median() > 0.5
    metrics = pd.read_csv(out / "metrics.csv")
    assert {"K_start_N_per_mm", "K_middle_N_per_mm", "K_end_N_per_mm"} <= set(metrics.columns)
    assert (out / "ramp_impedance.png").stat().st_size > 10_000
    assert "identified K at the ramp" in (out / "section.html").read_text()


def test_too_few_realisations_is_an_error():
    with pytest.raises(ValueError, match="at least 3"):
        ri.trial_specs(models=["vexat"], realisations=2)
