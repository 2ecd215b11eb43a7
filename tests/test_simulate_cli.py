"""The ``vexatlab simulate`` command (issue 7): trial.csv with ``length_change_m``, manifest.json,
trial.json (manifest + summary), ``--plot`` → trial.png, ``--force`` with the force reached, the
trial.csv → ``vexatlab sysid`` pipeline, and a one-line error with exit status 2 for each bad
input of the issue's list."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import perturbations
from vexatlab.presets import cat_soleus
from vexatlab.simulate import kirsch_activation, kirsch_operating_point


def _cli(*args):
    from vexatlab.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def waveform_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("wf") / "waveforms.csv"
    perturbations.reference_waveforms().to_dataframe().to_csv(path, index=False)
    return path


def test_default_trial_writes_csv_manifest_summary_and_plot(tmp_path):
    out = tmp_path / "out"
    res = _cli("simulate", "--model", "vexat", "--t-end", "0.2", "--plot", "--out", out)
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out / "trial.csv")
    man = json.loads((out / "manifest.json").read_text())
    trial = json.loads((out / "trial.json").read_text())
    # trial.json = the manifest plus a summary
    for key, value in man.items():
        if key != "versions":
            assert trial[key] == value, key
    s = trial["summary"]
    f = df["tendon_force_N"].to_numpy()
    assert s["initial_tendon_force_N"] == pytest.approx(f[0], rel=1e-10)
    assert s["final_tendon_force_N"] == pytest.approx(f[-1], rel=1e-10)
    assert s["min_tendon_force_N"] == pytest.approx(f.min(), rel=1e-10)
    assert s["max_tendon_force_N"] == pytest.approx(f.max(), rel=1e-10)
    assert s["initial_activation"] == pytest.approx(df["activation"].iloc[0], rel=1e-10)
    assert s["excitation"] == man["excitation"]
    assert s["n_samples"] == len(df) == round(0.2 * 333) + 1  # --fs-hz 333 default
    assert 0 < s["simulation_wall_time_s"] <= s["wall_time_s"]
    assert set(s["files"]) == {"trial.csv", "manifest.json", "trial.json", "trial.png"}
    # length change: the path minus ℓ^P_0, zero on a constant path
    cols = list(df.columns)
    assert cols.index("length_change_m") == cols.index("path_length_m") + 1
    lp0 = man["path_length_operating_point_m"]
    # (trial.csv carries 12 significant digits: 1e-13 m resolution on ℓ^P ≈ 0.07 m)
    np.testing.assert_allclose(df["length_change_m"], df["path_length_m"] - lp0, rtol=0, atol=1e-12)
    assert np.all(df["length_change_m"] == 0.0)
    # 4 stacked panels on a 7 x 8 in figure at 150 dpi
    assert _png_size(out / "trial.png") == (7 * 150, 8 * 150)


def test_no_plot_without_the_flag(tmp_path):
    res = _cli("simulate", "--model", "hill", "--t-end", "0.05", "--out", tmp_path)
    assert res.exit_code == 0, res.output
    assert not (tmp_path / "trial.png").exists()
    assert (tmp_path / "trial.json").is_file() and (tmp_path / "manifest.json").is_file()


@pytest.mark.parametrize("flag", ["--force", "--force-N"])
def test_force_uses_the_closed_form_rule_and_reports_the_force_reached(tmp_path, flag):
    res = _cli("simulate", "--model", "vexat", flag, "5", "--t-end", "0.05", "--out", tmp_path)
    assert res.exit_code == 0, res.output
    trial = json.loads((tmp_path / "trial.json").read_text())
    s = trial["summary"]
    p = cat_soleus(tendon="elastic", fit="fig12", model="vexat")
    lp0 = kirsch_operating_point(p)
    assert trial["path_length_operating_point_m"] == pytest.approx(lp0, rel=1e-15)
    # kirsch1994 §2.2 step 6: the uncalibrated static Hill rule, not a solve
    assert s["excitation"] == pytest.approx(kirsch_activation(p, lp0, 5.0), rel=1e-15)
    df = pd.read_csv(tmp_path / "trial.csv")
    assert s["target_force_N"] == 5.0
    assert s["reached_force_N"] == pytest.approx(df["tendon_force_N"].iloc[0], rel=1e-10)
    # VEXAT runs with the calibrated curves, so the force reached differs from the target
    assert 1e-3 < abs(s["force_error_N"]) < 0.1
    assert s["force_error_N"] == pytest.approx(s["reached_force_N"] - 5.0, abs=1e-12)
    assert f"reached {s['reached_force_N']:.6g} N" in res.output


def test_trial_csv_feeds_sysid_without_dc_offset(tmp_path, waveform_csv):
    out = tmp_path / "sim"
    res = _cli(
        "simulate",
        "--model",
        "vexat",
        "--tendon",
        "rigid",
        "--waveform",
        waveform_csv,
        "--column",
        "length_1.6mm_90hz_m",
        "--out",
        out,
    )
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out / "trial.csv")
    wf = pd.read_csv(waveform_csv)
    # x is the waveform itself (no ℓ^P_0 offset)
    np.testing.assert_allclose(df["length_change_m"], wf["length_1.6mm_90hz_m"], atol=1e-15)
    assert abs(df["length_change_m"].mean()) < 1e-3 * df["length_change_m"].abs().max()
    res = _cli(
        "sysid",
        out / "trial.csv",
        "--input",
        "length_change_m",
        "--output",
        "tendon_force_N",
        "--velocity-col",
        "path_velocity_m_per_s",
        "--hi-hz",
        "90",
        "--out",
        tmp_path / "sysid",
    )
    assert res.exit_code == 0, res.output
    fit = json.loads((tmp_path / "sysid" / "fit.json").read_text())
    assert fit["ok"] and fit["vaf"] > 0.8
    assert fit["stiffness_N_per_m"] > 0 and fit["damping_Ns_per_m"] > 0


# ---- bad input: one line, exit status 2, no traceback -----------------------------------------


def _waveform(tmp_path, time_s, length_m, name="wf.csv"):
    path = tmp_path / name
    pd.DataFrame({"time_s": time_s, "length_x_m": length_m}).to_csv(path, index=False)
    return path


def _assert_one_line_error(res, *needles):
    text = res.output
    assert res.exit_code == 2, text
    assert isinstance(res.exception, SystemExit)
    assert "Traceback" not in text
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("Error: ")
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def _bad_waveform(tmp_path, kind):
    t = np.linspace(0.0, 0.1, 11)
    x = np.zeros_like(t)
    if kind == "nan-length":
        x[4] = np.nan
    elif kind == "inf-length":
        x[4] = np.inf
    elif kind == "inf-time":
        t[5] = np.inf
    elif kind == "non-increasing":
        t[6] = t[5]
    elif kind == "decreasing":
        t = t[::-1]
    elif kind == "one-sample":
        t, x = t[:1], x[:1]
    elif kind == "no-sample":
        t, x = t[:0], x[:0]
    return _waveform(tmp_path, t, x)


@pytest.mark.parametrize(
    ("kind", "needles"),
    [
        ("nan-length", ("--column = 'length_x_m'", "NaN")),
        ("inf-length", ("--column = 'length_x_m'", "inf")),
        ("inf-time", ("--waveform", "time_s", "inf")),
        ("non-increasing", ("--waveform", "time_s", "strictly increasing", "row 6")),
        ("decreasing", ("--waveform", "time_s", "strictly increasing")),
        ("one-sample", ("--waveform", "1 sample", "at least 2")),
        ("no-sample", ("--waveform", "0 sample", "at least 2")),
    ],
)
def test_bad_waveform(tmp_path, kind, needles):
    wf = _bad_waveform(tmp_path, kind)
    res = _cli("simulate", "--model", "vexat", "--waveform", wf, "--out", tmp_path / "o")
    _assert_one_line_error(res, *needles)
    assert not (tmp_path / "o" / "trial.csv").exists()


def test_t_end_leaving_one_sample(tmp_path):
    wf = _waveform(tmp_path, np.linspace(0.0, 0.1, 11), np.zeros(11))
    res = _cli(
        "simulate", "--model", "hill", "--waveform", wf, "--t-end", "0.005", "--out", tmp_path
    )
    _assert_one_line_error(res, "--t-end", "1 waveform sample", "at least 2")


def test_rigid_path_putting_the_fiber_at_90_degrees(tmp_path):
    lts = cat_soleus(tendon="rigid").architecture.tendon_slack_length_m
    for model in ("vexat", "hill"):
        res = _cli(
            "simulate",
            "--model",
            model,
            "--tendon",
            "rigid",
            "--path-length-m",
            f"{0.99 * lts:.9g}",
            "--out",
            tmp_path,
        )
        _assert_one_line_error(res, "α ≥ 90°", "rigid-tendon", "t = 0 s")


def test_rigid_path_reaching_90_degrees_during_the_trial(tmp_path):
    # the operating path is fine; a 5 mm shortening ramp takes ℓ^P below ℓsT at t = 0.5 s
    p = cat_soleus(tendon="rigid")
    lat = p.architecture.optimal_fiber_length_m * math.cos(p.architecture.pennation_angle_rad)
    t = np.linspace(0.0, 1.0, 11)
    x = np.where(t < 0.2, 0.0, -(t - 0.2) / 0.8 * 1.25 * lat)
    wf = _waveform(tmp_path, t, x)
    res = _cli(
        "simulate", "--model", "vexat", "--tendon", "rigid", "--waveform", wf, "--out", tmp_path
    )
    _assert_one_line_error(res, "α ≥ 90°")
    t_bad = float(res.output.split("at t = ")[1].split(" s")[0])
    assert 0.8 < t_bad <= 1.0


@pytest.mark.parametrize(
    ("model", "path_m", "a"), [("vexat", 0.02, 0.2), ("hill", 0.02, 0.2), ("vexat", 0.035, 0.0)]
)
def test_elastic_tendon_too_slack_for_the_model(tmp_path, model, path_m, a):
    res = _cli(
        "simulate",
        "--model",
        model,
        "--path-length-m",
        path_m,
        "--activation",
        a,
        "--out",
        tmp_path,
    )
    _assert_one_line_error(res, "shorter than its slack length", "more than the model tolerates")


@pytest.mark.parametrize("value", ["1.5", "-0.1", "nan", "inf"])
def test_activation_outside_the_unit_interval(tmp_path, value):
    res = _cli("simulate", "--model", "vexat", "--activation", value, "--out", tmp_path)
    _assert_one_line_error(res, f"--activation = {value}", "[0, 1]")


def test_force_needing_activation_above_one(tmp_path):
    res = _cli("simulate", "--model", "vexat", "--force", "30", "--out", tmp_path)
    _assert_one_line_error(res, "--force = 30", "[0, 1]")


def test_unknown_preset(tmp_path):
    res = _cli("simulate", "--model", "vexat", "--preset", "fig99", "--out", tmp_path)
    _assert_one_line_error(res, "--preset = 'fig99'", "fig12", "fig3")


def test_params_file_model_and_tendon_are_not_overridden_by_defaults(tmp_path):
    """A --params file runs as written: its tendon and model, not the command's defaults; an
    explicit --model of another schema is a clear error."""
    rigid = tmp_path / "rigid.toml"
    cat_soleus(tendon="rigid", model="hill").to_toml(rigid)
    r = _cli("simulate", "--params", rigid, "--t-end", 0.05, "--out", tmp_path / "a")
    assert r.exit_code == 0, r.output
    manifest = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert (manifest["model"], manifest["tendon"]) == ("hill", "rigid")

    from vexatlab.models.spring_damper import SpringDamperParameters

    sd = tmp_path / "sd.toml"
    SpringDamperParameters(rest_length_m=0.05).to_toml(sd)
    r = _cli("simulate", "--params", sd, "--t-end", 0.05, "--out", tmp_path / "b")
    assert r.exit_code == 0, r.output
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert (manifest["model"], manifest["tendon"]) == ("spring-damper", "rigid")
    r = _cli("simulate", "--params", sd, "--model", "vexat", "--out", tmp_path / "c")
    assert r.exit_code == 2 and "takes MuscleParameters" in r.output
    # a setting the model does not have is an error, not silently dropped
    r = _cli("simulate", "--model", "vexat", "--hill-fiber-damping", 0.2, "--out", tmp_path / "d")
    assert r.exit_code == 2 and "does not apply to model 'vexat'" in r.output
