"""Classic force-length (Fig. 12) and force-velocity (Fig. 11) protocols.

Unit tests use synthetic data; the end-to-end runs use the cheap Hill rigid-tendon model with
the coarse (``--quick``) grids.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.experiments import common
from vexatlab.experiments import force_length as fl
from vexatlab.experiments import force_velocity as fv


def test_target_lengths_contain_one_and_ends():
    x = fl.target_lengths_norm(0.5237, 1.6247, 20)
    assert x.size == 20 and 1.0 in x
    assert x[0] == pytest.approx(0.5237) and x[-1] == pytest.approx(1.6247)
    assert np.all(np.diff(x) > 0)


def test_domain_from_filament_geometry():
    lo, hi = common.sarcomere_zero_force_lengths_norm(common.cat_soleus("hill", "rigid"))
    # spec experiments.md (c): 1.27/2.425 and 3.94/2.425
    assert lo == pytest.approx(1.27 / 2.425, abs=1e-9)
    assert hi == pytest.approx(3.94 / 2.425, abs=1e-9)


@pytest.mark.parametrize("shift", [0.0, 0.0407, -0.03])
def test_fit_shift_recovers_a_known_shift(shift):
    curve = common.cat_soleus("hill", "rigid").curves["active_force_length"]
    x = fl.target_lengths_norm(0.55, 1.6, 20)
    y = curve(x - shift)
    assert fl.fit_shift_norm(x, y, curve) == pytest.approx(shift, abs=1e-5)


def test_interp_extrapolate():
    xs = np.array([1.0, 2.0, 3.0, 4.0])
    ys = np.array([0.0, 1.0, 3.0, 5.0])
    assert fl.interp_extrapolate(2.5, xs, ys) == pytest.approx(2.0)
    assert fl.interp_extrapolate(0.0, xs, ys) == 0.0  # held below the range
    assert fl.interp_extrapolate(5.0, xs, ys, n_end=1) == pytest.approx(7.0)


def test_passive_curve_sorted_and_unique():
    arrays = {"fiber_length_m": np.array([2.0, 1.0, 1.0, 3.0]),
              "fiber_force_N": np.array([4.0, 2.0, 2.0, 6.0])}  # fmt: skip
    x, y = fl.passive_curve(arrays, 1.0, 2.0)
    np.testing.assert_array_equal(x, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(y, [1.0, 2.0, 3.0])


def test_specs_unique_and_complete():
    specs = fl.trial_specs(models=["vexat", "hill"], tendons=["elastic", "rigid"])
    assert len(specs) == 3 * 2 * 21  # 3 configurations x 2 tendons x (20 + 1 passive)
    assert len({s["name"] for s in specs}) == len(specs)
    specs = fv.trial_specs(models=["vexat", "hill"], tendons=["elastic", "rigid"])
    assert len(specs) == 3 * 2 * 20
    assert fv.speeds_lo_per_s(10)[[0, -1]].tolist() == [0.0, 4.0]


def test_fv_ramp_protocol_consistent():
    p = common.cat_soleus("vexat", "elastic")
    p0, p1, speed, t0, t1 = fv.ramp_protocol(p, True, "shortening", 2.0)
    assert p1 < p0 and t0 == fv.RAMP_START_S
    assert (t1 - t0) * speed == pytest.approx(p0 - p1)
    _, cos_ao = common.fiber_geometry(p, 1.0)
    assert speed == pytest.approx(2.0 * p.architecture.optimal_fiber_length_m / cos_ao)


def _run(tmp_path, name, exit_code=0):
    from vexatlab.commands.experiment import command

    out = tmp_path / name
    args = [name, "--out", str(out), "--models", "hill", "--tendons", "rigid", "--quick",
            "--jobs", "1", "--no-progress"]  # fmt: skip
    result = CliRunner().invoke(command, args)
    assert result.exit_code == exit_code, result.output
    return out


def test_force_length_end_to_end(tmp_path):
    out = _run(tmp_path, "force-length")
    metrics = pd.read_csv(out / "metrics.csv")
    assert len(metrics) == fl.QUICK_N_LENGTHS + 1
    assert set(metrics["status"]) == {"ok"}
    active = metrics[metrics["kind"] == "active"]
    # the Hill model's isometric points (passive subtracted) lie on its own f^L
    assert active["deviation_norm"].abs().max() < 0.01
    assert abs(active["fitted_shift_norm"].iloc[0]) < 0.005
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["counts"]["failed"] == 0
    for f in manifest["files"]:
        assert (out / f).is_file(), f
    assert len(list((out / "simulations").glob("*.csv"))) == len(metrics)
    sim = pd.read_csv(out / "simulations" / "fl_hill_rigid_passive.csv")
    assert {"time_s", "tendon_force_N", "fiber_length_m"} <= set(sim.columns)
    assert 'src="force_length.png"' in (out / "section.html").read_text()
    # a rerun resumes from the cache
    result = CliRunner().invoke(
        __import__("vexatlab.commands.experiment", fromlist=["command"]).command,
        ["force-length", "--out", str(out), "--models", "hill", "--tendons", "rigid",
         "--quick", "--jobs", "1", "--no-progress"],
    )  # fmt: skip
    assert result.exit_code == 0 and f"({len(metrics)} cached" in result.output


def test_force_velocity_end_to_end(tmp_path):
    out = _run(tmp_path, "force-velocity")
    metrics = pd.read_csv(out / "metrics.csv")
    assert len(metrics) == 2 * fv.QUICK_N_SPEEDS
    assert set(metrics["status"]) == {"ok"}
    moving = metrics[metrics["speed_lo_per_s"] > 0]
    # shortening points have negative velocity and force < 1, lengthening the opposite
    short = moving[moving["direction"] == "shortening"]
    assert (short["velocity_norm"] < 0).all() and (short["tendon_force_norm"] < 1).all()
    lengthen = moving[moving["direction"] == "lengthening"]
    assert (lengthen["velocity_norm"] > 0).all() and (lengthen["tendon_force_norm"] > 1).all()
    # rigid tendon: measured at the ramp midpoint, where the CE is within 0.1 % of lo
    assert (moving["fiber_length_norm"] - 1.0).abs().max() < 1e-3
    # the Hill model reproduces its f^V (up to fibre damping, passive force and cos(alpha))
    assert metrics["max_abs_deviation_norm"].max() < 0.01
    assert (out / "force_velocity.png").stat().st_size > 0


def test_failing_simulation_is_recorded_and_the_rest_completes(tmp_path, monkeypatch):
    real = common.simulate_arrays

    def flaky(model, params, time_s, path, vel, excitation, **kw):
        if np.ptp(path) > 0:  # the passive ramp
            raise common.SimulationError("synthetic failure")
        return real(model, params, time_s, path, vel, excitation, **kw)

    monkeypatch.setattr(common, "simulate_arrays", flaky)
    out = _run(tmp_path, "force-length", exit_code=3)  # completed, one simulation failed
    metrics = pd.read_csv(out / "metrics.csv", keep_default_na=False)
    failed = metrics[metrics["status"] == "failed"]
    assert list(failed["kind"]) == ["passive"]
    assert "synthetic failure" in failed["error"].iloc[0]
    ok = metrics[metrics["status"] == "ok"]
    assert len(ok) == fl.QUICK_N_LENGTHS
    assert all("no passive subtraction" in e for e in ok["error"])
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["counts"]["failed"] == 1
