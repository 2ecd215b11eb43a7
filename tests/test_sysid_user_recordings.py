"""Issue 24, "Your own recording": `vexatlab sysid` / `sysid-ensemble` on recordings nobody here
tuned to, against closed-form ground truth ``y = K x + B xdot (+ M xddot)`` built in the
frequency domain (tests/_sysid_truth.py), so K, B, M and any delay are known exactly.

Every case exited 0 with wrong numbers before; each test below failed on that code.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import sysid
from tests._sysid_truth import butterworth_input, record
from vexatlab.cli import main

K, B = 3000.0, 20.0


def _run(tmp_path, columns, *args, name="rec.csv"):
    path = tmp_path / name
    pd.DataFrame(columns).to_csv(path, index=False)
    out = tmp_path / (name + ".out")
    res = CliRunner().invoke(
        main, ["sysid", str(path), "--input", "x", "--output", "y", "--out", str(out),
               *map(str, args)],
    )  # fmt: skip
    fit = json.loads((out / "fit.json").read_text()) if (out / "fit.json").exists() else None
    return res, fit


def _cols(r, x=None, y=None):
    return {"time_s": r["time_s"], "x": r["x_m"] if x is None else x,
            "y": r["y_N"] if y is None else y}  # fmt: skip


# 1. an offset on the input -------------------------------------------------------------------


@pytest.mark.parametrize("rms_m", [1e-3, 10e-3])
def test_offset_on_the_input_is_removed_by_default(tmp_path, rms_m):
    """A 100 mm absolute length under the perturbation: K -55 %, B -30 % before (1 mm rms)."""
    r = record(K, B, rms_m=rms_m, noise_rel=0.05)
    res, fit = _run(tmp_path, _cols(r, x=r["x_m"] + 0.1, y=r["y_N"] + 5.0))
    assert res.exit_code == 0, res.output
    assert fit["stiffness_N_per_m"] == pytest.approx(K, rel=0.01)
    assert fit["damping_Ns_per_m"] == pytest.approx(B, rel=0.01)
    d = fit["diagnostics"]["detrend"]
    assert d["record"] == "mean" and d["welch_segments"] == "constant"
    assert d["x_removed"]["mean"] == pytest.approx(0.1, rel=1e-3)
    # the reference's no-detrend path is still there, and is what biased K
    res, none = _run(tmp_path, _cols(r, x=r["x_m"] + 0.1, y=r["y_N"] + 5.0), "--detrend",
                     "none", name="none.csv")  # fmt: skip
    assert res.exit_code == 0 and "detrend" not in none.get("diagnostics", {})
    if rms_m == 1e-3:
        assert abs(none["stiffness_N_per_m"] / K - 1) > 0.1


def test_linear_detrend_removes_a_drift(tmp_path):
    r = record(K, B, noise_rel=0.05)
    drift = 0.1 + 5e-3 * r["time_s"]  # 5 mm/s drift on a 100 mm offset
    res, fit = _run(tmp_path, _cols(r, x=r["x_m"] + drift, y=r["y_N"] + K * drift), "--detrend",
                    "linear")  # fmt: skip
    assert res.exit_code == 0, res.output
    assert fit["diagnostics"]["detrend"]["x_removed"]["slope_per_s"] == pytest.approx(5e-3, 1e-2)
    assert fit["stiffness_N_per_m"] == pytest.approx(K, rel=0.01)
    assert fit["damping_Ns_per_m"] == pytest.approx(B, rel=0.02)


def test_analyse_keeps_the_reference_path_and_analyse_recording_detrends():
    """The public API: sysid.analyse's defaults are the Kirsch parity path (unchanged);
    sysid.analyse_recording is the user path."""
    r = record(K, B, noise_rel=0.05)
    x = r["x_m"] + 0.1
    ref = sysid.analyse(x, r["y_N"], r["xdot_m_per_s"], 1000.0, None)
    assert "detrend" not in ref.settings and ref.settings["objective"] == "reference"
    user = sysid.analyse_recording(x, r["y_N"], 1000.0)
    assert user.stiffness_N_per_m == pytest.approx(K, rel=0.01)
    assert user.damping_Ns_per_m == pytest.approx(B, rel=0.01)
    assert user.settings["detrend"] == "mean" and user.settings["objective"] == "least-squares"


# 2. the default objective on a mass-dominated system ----------------------------------------


def test_mass_dominated_system_default_objective(tmp_path):
    """K 500, B 50, M 0.05, Butterworth-2 to 150 Hz at 1 kHz, noise-free: K 3.35 times the
    truth with the reference objective (the old default), +3 % by least squares."""
    r = record(500.0, 50.0, 0.05, cutoff_hz=150.0, seed=1)
    res, fit = _run(tmp_path, _cols(r), "--fit", "spring-damper-mass")
    assert res.exit_code == 0, res.output
    assert fit["settings"]["objective"] == "least-squares"
    assert fit["stiffness_N_per_m"] == pytest.approx(500.0, rel=0.05)
    assert fit["damping_Ns_per_m"] == pytest.approx(50.0, rel=0.01)
    assert fit["mass_kg"] == pytest.approx(0.05, rel=0.01)
    res, ref = _run(tmp_path, _cols(r), "--fit", "spring-damper-mass", "--objective",
                    "reference", name="ref.csv")  # fmt: skip
    assert res.exit_code == 0 and ref["settings"]["objective"] == "reference"


def test_sub_threshold_band_bins_are_not_fitted():
    """The reference band rule keeps interior bins below the coherence threshold; the user
    path fits only the coherent ones and says how many it dropped."""
    r = record(K, B, noise_rel=0.02, seed=3)
    X, f = butterworth_input(r["y_N"].size, 1000.0, 40.0, 1.0, seed=11)
    X[(f < 18.0) | (f > 24.0)] = 0.0  # output noise concentrated in 18-24 Hz
    burst = np.fft.irfft(X, r["y_N"].size)
    y = r["y_N"] + 2.0 * np.std(r["y_N"]) * burst / np.std(burst)
    a = sysid.analyse_recording(r["x_m"], y, 1000.0)
    coh = a.frf.coherence_sq[a.band.indices]
    assert np.any(coh < 0.67)  # the band holds incoherent interior bins
    bins = a.diagnostics["bins"]
    assert bins["dropped_below_threshold"] == int(np.sum(coh < 0.67)) > 0
    assert a.fit.n_bins == bins["fitted"] == int(np.sum(coh >= 0.67))


# 3. a sensor delay ----------------------------------------------------------------------------


@pytest.mark.parametrize("delay_s", [1e-3, 5e-3])
def test_sensor_delay_is_estimated_and_reported(tmp_path, delay_s):
    """1 ms: B -19 %, K +32 % before; 5 ms: B = -5.6 N s/m with the interval [-5.72, -5.55]."""
    r = record(K, B, delay_s=delay_s, noise_rel=0.05)
    res, fit = _run(tmp_path, _cols(r))
    assert res.exit_code == 0, res.output
    assert fit["stiffness_N_per_m"] == pytest.approx(K, rel=0.01)
    assert fit["damping_Ns_per_m"] == pytest.approx(B, rel=0.02)
    assert fit["delay_s"] == pytest.approx(delay_s, rel=0.02)
    lo, hi = fit["damping_ci95_Ns_per_m"]
    assert lo < B < hi
    d = fit["diagnostics"]["delay"]
    assert d["used_in_fit"] and d["fit_without_delay"]["damping_Ns_per_m"] < 0.9 * B
    assert "delay" in res.stdout and "ms" in res.stdout
    assert any("delay of" in w for w in fit["warnings"]) and "delay of" in res.stderr


def test_negative_damping_is_warned_about_without_delay_estimation(tmp_path):
    r = record(K, B, delay_s=5e-3, noise_rel=0.05)
    res, fit = _run(tmp_path, _cols(r), "--delay", "none")
    assert res.exit_code == 0, res.output
    assert fit["damping_Ns_per_m"] < 0
    assert "negative damping" in res.stderr and "delay" in res.stderr
    assert "linear in frequency" in res.stderr and fit["diagnostics"]["delay"]["significant"]
    assert fit.get("delay_s") is None  # not in the fit


def test_no_delay_is_not_reported_as_one():
    r = record(K, B, noise_rel=0.05, seed=2)
    a = sysid.analyse_recording(r["x_m"], r["y_N"], 1000.0)
    assert a.fit.delay_s is None and not a.diagnostics["delay"]["used_in_fit"]
    assert abs(a.diagnostics["delay"]["delay_s"]) < 1e-4
    assert a.warnings == ()


# 4. clipping ----------------------------------------------------------------------------------


@pytest.mark.parametrize("column", ["y", "x"])
def test_clipping_is_detected_and_named(tmp_path, column):
    """Force or length stuck at the record's extreme: K -13 % / +13 % silently before."""
    r = record(K, B, noise_rel=0.05)
    cols = _cols(r)
    v = np.asarray(cols[column], dtype=float)
    cols[column] = np.clip(v, -np.inf, 1.5 * np.std(v))
    frac = float(np.mean(cols[column] >= 1.5 * np.std(v)))
    res, fit = _run(tmp_path, cols)
    assert res.exit_code == 0, res.output
    clip = fit["diagnostics"]["clipping"]
    assert len(clip) == 1 and clip[0]["signal"] == f"column {column!r}"
    assert clip[0]["side"] == "maximum" and clip[0]["fraction"] == pytest.approx(frac)
    assert f"column {column!r}" in res.stderr and "clipped" in res.stderr
    assert f"{frac:.2%}" in res.stderr


def test_clean_and_quantised_records_are_not_called_clipped():
    r = record(K, B, noise_rel=0.05)
    from sysid.diagnostics import clipping

    assert clipping("x", r["x_m"]) is None and clipping("y", r["y_N"]) is None
    q = np.round(r["y_N"] / (np.ptp(r["y_N"]) / 4096)) * (np.ptp(r["y_N"]) / 4096)  # 12 bit
    assert clipping("y", q) is None


# 5. sysid-ensemble without a velocity column ---------------------------------------------------


def _ensemble(n_real=40, n=600, fs=1000.0):
    """Windows of periodic 40 Hz Butterworth-2 records: not periodic themselves."""
    xs, ys = [], []
    for r in range(n_real):
        d = record(2000.0, 15.0, n=4096, cutoff_hz=40.0, seed=r)
        xs.append(d["x_m"][1000 : 1000 + n])
        ys.append(d["y_N"][1000 : 1000 + n])
    return np.arange(n) / fs, np.array(xs), np.array(ys)


def test_ensemble_velocity_is_exact_in_the_band(tmp_path):
    """np.gradient biased B by +6.7 % for a 40 Hz perturbation at 1 kHz."""
    t, x, y = _ensemble()
    est = sysid.ensemble_impedance(x, y, 1000.0)
    inner = slice(10, -10)
    assert np.median(est.damping[50:-50]) == pytest.approx(15.0, rel=1e-3)
    assert "spectral" in est.settings["velocity"]
    assert np.max(np.abs(est.damping[inner] / 15.0 - 1)) < 0.02
    assert np.max(np.abs(est.stiffness[inner] / 2000.0 - 1)) < 0.03
    n_real, n = x.shape
    df = pd.DataFrame({"trial": np.repeat(np.arange(n_real), n), "time_s": np.tile(t, n_real),
                       "x": x.ravel(), "y": y.ravel()})  # fmt: skip
    df.to_csv(tmp_path / "ens.csv", index=False)
    res = CliRunner().invoke(main, ["sysid-ensemble", str(tmp_path / "ens.csv"), "--input", "x",
                                    "--output", "y", "--realisation-col", "trial", "--out",
                                    str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "o" / "ensemble.json").read_text())
    assert s["damping_Ns_per_m_median"] == pytest.approx(15.0, rel=2e-3)


# 6. a singular jackknife refit ---------------------------------------------------------------


def test_singular_refit_writes_the_fit_and_says_why_no_interval(tmp_path):
    """K 200, B 2, M 0.1 (60 Hz, 2048 samples): LinAlgError in the jackknife, exit 1, no file."""
    r = record(200.0, 2.0, 0.1, cutoff_hz=60.0, n=2048, seed=3)
    a = sysid.analyse(r["x_m"], r["y_N"], r["xdot_m_per_s"], 1000.0, None,
                      model="spring-damper-mass", intervals=True)  # fmt: skip
    assert a.ok and a.intervals is None and "Singular" in a.intervals_reason
    res, fit = _run(tmp_path, _cols(r), "--fit", "spring-damper-mass", "--objective", "reference",
                    "--fit-bins", "band", "--delay", "none", "--detrend", "none")  # fmt: skip
    assert res.exit_code == 0, res.output
    assert fit["mass_ci95_kg"] is None and fit["stiffness_ci95_N_per_m"] is None
    assert "Singular" in fit["intervals_unavailable"] and "point fit" in res.stderr


# 7. intervals ---------------------------------------------------------------------------------


def _sweep(n=8192, fs=1000.0):
    t = np.arange(n) / fs
    f0, f1, T = 2.0, 60.0, t[-1]
    ph = 2 * np.pi * (f0 * t + (f1 - f0) * t**2 / (2 * T))
    x = 1e-3 * np.sin(ph)
    xd = 1e-3 * np.cos(ph) * 2 * np.pi * (f0 + (f1 - f0) * t / T)
    y0 = K * x + B * xd
    return t, x, y0 + 0.05 * np.std(y0) * np.random.default_rng(0).standard_normal(n)


def test_swept_sine_interval_is_withheld_with_the_reason(tmp_path):
    t, x, y = _sweep()
    res, fit = _run(tmp_path, {"time_s": t, "x": x, "y": y})
    assert res.exit_code == 0, res.output
    assert fit["stiffness_N_per_m"] == pytest.approx(K, rel=0.02)
    assert fit["stiffness_ci95_N_per_m"] is None
    assert "not stationary" in fit["intervals_unavailable"]
    assert fit["diagnostics"]["stationarity"]["stationary"] is False
    assert "not stationary" in res.stderr


def test_stationary_noise_keeps_its_interval():
    r = record(K, B, noise_rel=0.05)
    a = sysid.analyse_recording(r["x_m"], r["y_N"], 1000.0)
    assert a.intervals is not None and a.diagnostics["stationarity"]["stationary"] is True
    lo, hi = a.intervals.stiffness_ci_N_per_m
    assert lo < K < hi


def test_analytic_standard_errors_are_labelled_nominal(tmp_path):
    r = record(K, B, noise_rel=0.05)
    res, fit = _run(tmp_path, _cols(r))
    assert "stiffness_N_per_m_stderr" not in fit and "damping_Ns_per_m_stderr" not in fit
    assert fit["stiffness_N_per_m_stderr_nominal"] > 0
    assert "nominal" in fit["stderr_nominal_note"] and "ci95" in fit["stderr_nominal_note"]


def test_irf_bounds_are_labelled_pointwise_nominal(tmp_path):
    r = record(K, B, n=4096, noise_rel=0.05)
    res, fit = _run(tmp_path, _cols(r), "--method", "irf")
    assert res.exit_code == 0, res.output
    assert "pointwise" in fit["irf_bounds"] and "nominal" in fit["irf_bounds"]


# 8. a recording in mm read as m --------------------------------------------------------------


def test_millimetres_read_as_metres_are_refused(tmp_path):
    """K 1000 times too small, exit 0, before."""
    r = record(K, B, noise_rel=0.05)
    res, fit = _run(tmp_path, _cols(r, x=r["x_m"] * 1000.0))
    assert res.exit_code == 2 and fit is None
    assert "--input-unit mm" in res.stderr and "column 'x'" in res.stderr
    assert "Traceback" not in res.output
    res, fit = _run(tmp_path, _cols(r, x=r["x_m"] * 1000.0), "--input-unit", "mm",
                    name="mm.csv")  # fmt: skip
    assert res.exit_code == 0 and fit["stiffness_N_per_m"] == pytest.approx(K, rel=0.01)


def test_metres_declared_as_millimetres_are_warned_about(tmp_path):
    r = record(K, B, rms_m=1e-5, noise_rel=0.05)  # 10 um in m, declared mm: 10 nm
    res, fit = _run(tmp_path, _cols(r), "--input-unit", "mm")
    assert res.exit_code == 0, res.output
    assert "already in metres" in res.stderr and any("metres" in w for w in fit["warnings"])


# 9. --irf-lags bounded by memory -------------------------------------------------------------


def test_irf_lags_capped_by_memory(tmp_path, monkeypatch):
    import sysid.irf

    r = record(K, B, n=20000, noise_rel=0.05)
    with pytest.raises(sysid.SysIdInputError, match=r"at most \d+ lags in all"):
        sysid.impulse_response(r["x_m"], r["y_N"], 1000.0, lags=2000, max_memory_bytes=50e6)
    need = sysid.irf.irf_memory_bytes(4001, 2049)
    m = sysid.irf.max_irf_lags(2049, 50e6)
    assert sysid.irf.irf_memory_bytes(m, 2049) <= 50e6 < sysid.irf.irf_memory_bytes(m + 1, 2049)
    monkeypatch.setattr(sysid.irf, "available_memory_bytes", lambda: int(need))  # half fits
    res, fit = _run(tmp_path, _cols(r), "--method", "irf", "--irf-lags", 2000)
    assert res.exit_code == 2 and fit is None
    assert "2000 negative and 2000 positive (4001 lags in all)" in res.stderr
    assert "at most" in res.stderr and "each side" in res.stderr and "GiB" in res.stderr
    assert "Traceback" not in res.output


def test_ensemble_millimetres_read_as_metres_are_refused(tmp_path):
    t, x, y = _ensemble(n_real=5, n=200)
    n_real, n = x.shape
    df = pd.DataFrame({"trial": np.repeat(np.arange(n_real), n), "time_s": np.tile(t, n_real),
                       "x_mm": 1000.0 * x.ravel(), "y": y.ravel()})  # fmt: skip
    df.to_csv(tmp_path / "ens.csv", index=False)
    args = ["sysid-ensemble", str(tmp_path / "ens.csv"), "--input", "x_mm", "--output", "y",
            "--realisation-col", "trial", "--out", str(tmp_path / "o")]  # fmt: skip
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2 and "--input-unit mm" in res.stderr
    assert not (tmp_path / "o" / "ensemble.json").exists()
    assert CliRunner().invoke(main, [*args, "--input-unit", "mm"]).exit_code == 0


def test_poorly_determined_mass_model_parameters_are_warned_about(tmp_path):
    """A small K next to a large M omega^2 (K 200, B 2, M 0.1, 5 % noise): K came out 52 %
    low, silently (mass grid of benchmarks/sysid_accuracy.py: 153 of 360 fits more than 10 %
    off, all silent, before; 50 off, 1 without a warning, after)."""
    r = record(200.0, 2.0, 0.1, n=4096, cutoff_hz=60.0, noise_rel=0.05, seed=1)
    res, fit = _run(tmp_path, _cols(r), "--fit", "spring-damper-mass")
    assert res.exit_code == 0, res.output
    assert abs(fit["stiffness_N_per_m"] / 200.0 - 1) > 0.1  # the band cannot give K
    lo, hi = fit["stiffness_ci95_N_per_m"]
    assert (hi - lo) / 2 > 0.1 * abs(fit["stiffness_N_per_m"])
    assert "poorly determined" in res.stderr and "K +-" in res.stderr
