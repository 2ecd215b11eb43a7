"""CLI tests of `vexatlab perturb` and `vexatlab sysid` (issue 3)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main

FRF_COLUMNS = ["freq_hz", "gain_N_per_m", "phase_deg", "coherence_sq", "gain_lo_N_per_m",
               "gain_hi_N_per_m", "in_band"]  # fmt: skip


@pytest.fixture(scope="module")
def waveform_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("perturb")
    res = CliRunner().invoke(main, ["perturb", "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out


@pytest.fixture(scope="module")
def recording(waveform_dir, tmp_path_factory):
    df = pd.read_csv(waveform_dir / "waveforms.csv")
    x = df["length_1.6mm_35hz_m"].to_numpy()
    v = df["velocity_1.6mm_35hz_m_per_s"].to_numpy()
    rec = pd.DataFrame({"time_s": df["time_s"], "length_m": x, "velocity_m_per_s": v,
                        "force_N": 4460.0 * x + 8.9 * v + 2.0})  # fmt: skip
    path = tmp_path_factory.mktemp("rec") / "rec.csv"
    rec.to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def recording_no_time(recording, tmp_path_factory):
    """The recording without its time column, for --fs (the perturb time grid is the
    reference's (N/fs)/(N-1) step, 332.84 Hz, which disagrees with --fs 333)."""
    path = tmp_path_factory.mktemp("rec_no_time") / "rec.csv"
    pd.read_csv(recording).drop(columns="time_s").to_csv(path, index=False)
    return path


def run(args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_perturb_outputs(waveform_dir):
    df = pd.read_csv(waveform_dir / "waveforms.csv")
    assert df.columns[0] == "time_s"
    assert df.shape == (2048, 19)
    assert "length_0.8mm_35hz_m" in df.columns and "velocity_1.6mm_90hz_m_per_s" in df.columns
    assert np.all(df["length_1.6mm_15hz_m"].to_numpy()[:200] == 0)
    assert df["length_1.6mm_15hz_m"].max() == pytest.approx(1.6e-3, rel=1e-9)
    man = json.loads((waveform_dir / "manifest.json").read_text())
    assert man["variant"] == "reference" and man["seed"] == 0
    assert man["options"]["fs_hz"] == 333.0 and man["options"]["samples"] == 2048
    assert "numpy" in man["versions"] and "scipy" in man["versions"]
    assert (waveform_dir / "waveforms.png").stat().st_size > 10_000


def test_perturb_options(tmp_path):
    res = run(["perturb", "--out", tmp_path, "--seed", 3, "--samples", 1024, "--padding", 100,
               "--amplitudes-mm", "1.0", "--bandwidths-hz", "20,40",
               "--variant", "paper"])  # fmt: skip
    assert res.exit_code == 0, res.output
    df = pd.read_csv(tmp_path / "waveforms.csv")
    assert list(df.columns) == ["time_s", "length_1mm_20hz_m", "velocity_1mm_20hz_m_per_s",
                                "length_1mm_40hz_m", "velocity_1mm_40hz_m_per_s"]  # fmt: skip
    assert df.shape[0] == 1024
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["variant"] == "paper" and man["settings"]["noise"] == "uniform"


@pytest.mark.parametrize(
    "args, text",
    [
        (["--amplitudes-mm", "0.4,abc"], "--amplitudes-mm"),
        (["--bandwidths-hz", "200"], "bandwidths_hz"),
        (["--samples", "100"], "n_samples"),
        (["--fs", "-3"], "fs_hz"),
        (["--variant", "matlab"], "--variant"),
    ],
)
def test_perturb_bad_input(tmp_path, args, text):
    res = run(["perturb", "--out", tmp_path / "o", *args])
    assert res.exit_code == 2
    assert text in res.output
    assert "Traceback" not in res.output


def test_sysid_outputs(recording_no_time, tmp_path):
    res = run(["sysid", recording_no_time, "--input", "length_m", "--output", "force_N",
               "--fs", 333, "--hi-hz", 35, "--out", tmp_path])  # fmt: skip
    assert res.exit_code == 0, res.output
    frf = pd.read_csv(tmp_path / "frf.csv")
    assert list(frf.columns[:7]) == FRF_COLUMNS
    assert frf.shape[0] == 257
    assert frf["in_band"].sum() == 51
    fit = json.loads((tmp_path / "fit.json").read_text())
    assert fit["stiffness_N_per_m"] == pytest.approx(4460.0, rel=1e-3)
    assert fit["damping_Ns_per_m"] == pytest.approx(8.9, rel=2e-3)
    for key in ("stiffness_N_per_m_stderr_nominal", "damping_Ns_per_m_stderr_nominal", "vaf",
                "band_hz",
                "n_segments", "settings"):  # fmt: skip
        assert key in fit
    assert fit["n_segments"] == 7
    assert fit["band_hz"] == pytest.approx([3.251953125, 35.771484375])
    k_lo, k_hi = fit["stiffness_ci95_N_per_m"]
    b_lo, b_hi = fit["damping_ci95_Ns_per_m"]
    assert k_lo < fit["stiffness_N_per_m"] < k_hi and b_lo < fit["damping_Ns_per_m"] < b_hi
    assert "jackknife" in fit["intervals"]["method"] and fit["intervals"]["level"] == 0.95
    s = fit["settings"]
    # issue 24: least squares on the coherent bins with the mean removed, for a user's recording
    assert s["band_rule"] == "reference" and s["objective"] == "least-squares"
    assert s["detrend"] == "mean" and s["fit_bins"] == "coherent" and s["delay"] == "estimate"
    assert s["welch"]["nperseg"] == 455 and "versions" in s
    assert (tmp_path / "bode.png").stat().st_size > 10_000


def test_sysid_options_time_column_mm_mass_paper(recording, tmp_path):
    df = pd.read_csv(recording)
    df["length_mm"] = df["length_m"] * 1000
    path = tmp_path / "mm.csv"
    df.to_csv(path, index=False)
    res = run(["sysid", path, "--input", "length_mm", "--input-unit", "mm", "--output",
               "force_N", "--time-col", "time_s", "--band-rule", "paper", "--hi-hz", 35,
               "--fit", "spring-damper-mass", "--objective", "least-squares",
               "--out", tmp_path / "o"])  # fmt: skip
    assert res.exit_code == 0, res.output
    fit = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert "mass_kg" in fit and "mass_kg_stderr_nominal" in fit
    assert fit["settings"]["band_rule"] == "paper"
    assert fit["settings"]["objective"] == "least-squares"
    assert fit["settings"]["fs_hz"] == pytest.approx(2047 / (2048 / 333))
    assert fit["stiffness_N_per_m"] == pytest.approx(4460.0, rel=0.01)


def test_sysid_no_coherent_band_is_a_flagged_result(recording_no_time, tmp_path):
    df = pd.read_csv(recording_no_time)
    # unrelated noise; with 7 segments a few random bins can still pass 0.67 (P ~ 0.33^6 per
    # independent bin), so the seed is fixed to one whose band holds none
    df["noise_N"] = np.random.default_rng(7).standard_normal(len(df))
    path = tmp_path / "noise.csv"
    df.to_csv(path, index=False)
    res = run(["sysid", path, "--input", "length_m", "--output", "noise_N", "--fs", 333,
               "--hi-hz", 35, "--out", tmp_path / "o"])  # fmt: skip
    assert res.exit_code == 0
    fit = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert fit["ok"] is False and "coherence" in fit["reason"]
    assert "upper limit --hi-hz 35 Hz" in res.stderr
    assert fit["stiffness_N_per_m"] is None
    assert (tmp_path / "o" / "frf.csv").exists()


def _write(tmp_path, name, df):
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def _bad_cases(recording, recording_no_time, tmp_path):
    base = pd.read_csv(recording)
    nan = base.copy()
    nan.loc[50, "force_N"] = np.nan
    inf = base.copy()
    inf.loc[60, "length_m"] = np.inf
    nonuni = base.copy()
    nonuni.loc[500, "time_s"] += 0.002
    noninc = base.copy()
    noninc.loc[700, "time_s"] = noninc.loc[699, "time_s"]
    const = base.copy()
    const["force_N"] = 5.0
    text = base.copy()
    text["force_N"] = text["force_N"].astype(str)
    text.loc[3, "force_N"] = "oops"
    short = base.iloc[:300]
    # the --fs cases read files without a time column (with one, --fs must agree with it)
    nan, inf, text, const, short = (d.drop(columns="time_s") for d in (nan, inf, text, const,
                                                                         short))  # fmt: skip
    rec = recording_no_time
    garbage = tmp_path / "garbage.csv"
    garbage.write_bytes(b"\xff\xfe\x00\x01\x02binary\x00")
    common = ["--input", "length_m", "--output", "force_N"]
    return [
        ([tmp_path / "missing.csv", *common, "--fs", 333], "does not exist"),
        ([rec, "--input", "nope", "--output", "force_N", "--fs", 333], "unknown column"),
        ([rec, "--input", "length_m", "--output", "F", "--fs", 333], "unknown column"),
        ([_write(tmp_path, "nan.csv", nan), *common, "--fs", 333], "NaN/inf"),
        ([_write(tmp_path, "inf.csv", inf), *common, "--fs", 333], "NaN/inf"),
        ([_write(tmp_path, "text.csv", text), *common, "--fs", 333], "NaN/inf"),
        ([_write(tmp_path, "nonuni.csv", nonuni), *common], "non-uniform"),
        ([_write(tmp_path, "noninc.csv", noninc), *common], "not strictly increasing"),
        ([_write(tmp_path, "const.csv", const), *common, "--fs", 333], "constant"),
        ([_write(tmp_path, "short.csv", short), *common, "--fs", 333, "--nperseg", 455],
         "shorter than one Welch segment"),
        ([recording, *common, "--fs", 333, "--time-col", "time_s"], "disagrees"),
        ([recording, *common, "--fs", 1000], "--fs 1000 Hz disagrees with time column"),
        ([rec, *common, "--fs", 0], "--fs"),
        ([garbage, *common, "--fs", 333], "RECORDING"),
        ([rec, *common, "--fs", 333, "--threshold", 2], "threshold"),
    ]  # fmt: skip


def test_sysid_bad_input(recording, recording_no_time, tmp_path):
    for args, text in _bad_cases(recording, recording_no_time, tmp_path):
        res = run(["sysid", *args, "--out", tmp_path / "o"])
        assert res.exit_code == 2, (args, res.output)
        assert text in res.output, (args, res.output)
        assert "Traceback" not in res.output
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1, (args, res.stderr)


# --- issue 15: the default band ends where the input has power ---------------------------

K_SD, B_SD = 3712.0, 13.7  # the spring-damper of issue 15


@pytest.mark.parametrize("bw", [15, 35, 90])
@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_sysid_default_band_is_safe(waveform_dir, tmp_path, bw, noise):
    """No --hi-hz: y = K x + B xdot (xdot the true derivative: the waveform's own velocity
    column), the perturb waveform of each bandwidth, without and with 5 % output noise (rms of
    the noise = 5 % of the rms of y, noise seed 1: seed 0 would replay the waveform's own base
    vector, i.e. noise correlated with the input) -> K and B within 1 %. Before the fix the band
    ran to ~160 Hz and gave K +56 %, B -61 % (15 Hz, no noise)."""
    df = pd.read_csv(waveform_dir / "waveforms.csv")
    x = df[f"length_1.6mm_{bw}hz_m"].to_numpy()
    v = df[f"velocity_1.6mm_{bw}hz_m_per_s"].to_numpy()
    y = K_SD * x + B_SD * v
    y = y + noise * np.std(y) * np.random.default_rng(1).standard_normal(y.size)
    rec = _write(tmp_path, "rec.csv", pd.DataFrame({"time_s": df["time_s"], "length_m": x,
                                                    "force_N": y}))  # fmt: skip
    res = run(["sysid", rec, "--input", "length_m", "--output", "force_N",
               "--out", tmp_path / "o"])  # fmt: skip
    assert res.exit_code == 0, res.output
    fit = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert fit["stiffness_N_per_m"] == pytest.approx(K_SD, rel=0.01)
    assert fit["damping_Ns_per_m"] == pytest.approx(B_SD, rel=0.01)
    # the band used and its rule are printed and recorded
    assert fit["band_upper_limit_source"] == "input-power"
    bw_in = fit["input_bandwidth_hz"]
    assert bw < bw_in < 1.6 * bw
    assert fit["band_hz"][1] <= bw_in + 1.0
    assert "cumulative" in fit["settings"]["input_bandwidth_rule"]
    assert fit["settings"]["hi_hz"] is None and fit["settings"]["hi_hz_used"] == bw_in
    assert f"{fit['band_hz'][1]:.3f} Hz" in res.stdout and "power bandwidth" in res.stdout
    assert "Warning" not in res.stderr


def test_sysid_warns_when_given_band_passes_input_bandwidth(waveform_dir, tmp_path):
    df = pd.read_csv(waveform_dir / "waveforms.csv")
    x = df["length_1.6mm_15hz_m"].to_numpy()
    y = K_SD * x + B_SD * df["velocity_1.6mm_15hz_m_per_s"].to_numpy()
    rec = _write(tmp_path, "rec.csv", pd.DataFrame({"time_s": df["time_s"], "length_m": x,
                                                    "force_N": y}))  # fmt: skip
    common = ["sysid", rec, "--input", "length_m", "--output", "force_N"]
    res = run([*common, "--hi-hz", 90, "--out", tmp_path / "o"])
    assert res.exit_code == 0, res.output
    assert res.stderr.startswith("Warning: the band") and "input's bandwidth" in res.stderr
    fit = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert "extends past" in fit["band_warning"]
    assert fit["band_upper_limit_source"] == "given"
    # the nominal bandwidth is inside the input's power bandwidth: no warning
    ok = run([*common, "--hi-hz", 15, "--out", tmp_path / "o2"])
    assert ok.exit_code == 0 and "Warning" not in ok.stderr
    assert json.loads((tmp_path / "o2" / "fit.json").read_text())["band_warning"] == ""


# --- issue 17: --fs vs the time column, the Welch segment cap, the perturb --samples cap ------


def test_sysid_fs_must_agree_with_time_column(tmp_path):
    """Issue 17: `--fs 1000` on a 333 Hz file with a time column gave K 997 instead of 857 N/m,
    exit 0. Now: exit 2, one line naming both rates; agreeing rates are accepted."""
    import perturbations

    ws = perturbations.reference_waveforms(bandwidths_hz=(35.0,), amplitudes_mm=(1.6,),
                                           time_grid_kind="uniform")  # fmt: skip
    w = ws.waveforms[0]
    assert ws.time_s[1] == pytest.approx(1 / 333.0)
    rec = _write(tmp_path, "r.csv", pd.DataFrame({"time_s": ws.time_s, "length_m": w.length_m,
                 "force_N": 857.0 * w.length_m + 8.9 * w.velocity_m_per_s}))  # fmt: skip
    common = ["sysid", rec, "--input", "length_m", "--output", "force_N"]
    bad = run([*common, "--fs", 1000, "--out", tmp_path / "o"])
    assert bad.exit_code == 2 and "Traceback" not in bad.output
    lines = [ln for ln in bad.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1
    assert "--fs 1000 Hz" in lines[0] and "333 Hz" in lines[0] and "'time_s'" in lines[0]
    assert not (tmp_path / "o").exists()  # nothing written
    for args in (["--fs", 333.0 * (1 + 5e-7)], ["--fs", 333, "--time-col", "time_s"], []):
        ok = run([*common, *args, "--out", tmp_path / "ok"])
        assert ok.exit_code == 0, (args, ok.output)
        fit = json.loads((tmp_path / "ok" / "fit.json").read_text())
        assert fit["stiffness_N_per_m"] == pytest.approx(857.0, rel=1e-3)
    off = run([*common, "--fs", 333.0 * (1 + 2e-6), "--out", tmp_path / "o"])
    assert off.exit_code == 2 and "disagrees" in off.stderr


def test_sysid_default_segment_is_capped(tmp_path):
    """frf.csv does not grow with the record: fix(N/4.5) is capped at 4096 samples."""
    import sysid

    rng = np.random.default_rng(3)
    rows = {}
    for n in (40_000, 80_000):
        x = 1e-3 * rng.standard_normal(n)  # 1 mm rms: a length perturbation in m
        rec = _write(tmp_path, f"r{n}.csv", pd.DataFrame({"length_m": x, "force_N": 2.0 * x}))
        res = run(["sysid", rec, "--input", "length_m", "--output", "force_N", "--fs", 1000,
                   "--out", tmp_path / f"o{n}"])  # fmt: skip
        assert res.exit_code == 0, res.output
        rows[n] = pd.read_csv(tmp_path / f"o{n}" / "frf.csv").shape[0]
        s = json.loads((tmp_path / f"o{n}" / "fit.json").read_text())["settings"]["welch"]
        assert s["nperseg"] == 4096 and "capped at 4096" in s["nperseg_rule"]
    assert rows[40_000] == rows[80_000] == 2049
    long = rng.standard_normal(1_000_000)
    frf = sysid.frequency_response(long, long, 1000.0)
    assert frf.freq_hz.size == 2049 and frf.n_segments == 487
    # short records keep MATLAB's default (the Kirsch protocol's 2048 samples: 455)
    assert sysid.frequency_response(long[:18436], long[:18436], 1.0).settings["nperseg"] == 4096
    assert sysid.frequency_response(long[:18000], long[:18000], 1.0).settings["nperseg"] == 4000
    free = sysid.frequency_response(long[:40_000], long[:40_000], 1.0, max_nperseg=None)
    assert free.settings["nperseg"] == 8888


def test_perturb_samples_cap(tmp_path):
    res = run(["perturb", "--out", tmp_path / "o", "--samples", 10_000_000])
    assert res.exit_code == 2 and "Traceback" not in res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "--samples: got 10000000, at most 1000000" in lines[0]
    assert not (tmp_path / "o").exists()


def test_sysid_method_irf(recording, tmp_path):
    res = run(["sysid", recording, "--input", "length_m", "--output", "force_N",
               "--method", "irf", "--out", tmp_path / "o"])  # fmt: skip
    assert res.exit_code == 0, res.output
    irf = pd.read_csv(tmp_path / "o" / "irf.csv")
    assert list(irf.columns) == ["lag_s", "irf", "lower", "upper"]
    assert len(irf) == 35 and irf["lag_s"].iloc[0] < 0 < irf["lag_s"].iloc[-1]
    assert (irf["lower"] <= irf["irf"]).all() and (irf["irf"] <= irf["upper"]).all()
    fit = json.loads((tmp_path / "o" / "fit.json").read_text())
    assert fit["method"] == "irf" and fit["ok"]
    assert fit["stiffness_N_per_m"] == pytest.approx(4460.0, rel=1e-3)
    assert fit["damping_Ns_per_m"] == pytest.approx(8.9, rel=1e-3)
    assert 1 <= fit["irf_order"] <= 35 and "description length" in fit["settings"]["method"]
    assert fit["settings"]["fit_objective"].startswith("least-squares")
    assert (tmp_path / "o" / "irf.png").stat().st_size > 10_000
    assert not (tmp_path / "o" / "frf.csv").exists()
    assert "IRF: K = " in res.stdout
    res = run(["sysid", recording, "--input", "length_m", "--output", "force_N",
               "--method", "irf", "--irf-lags", 600, "--out", tmp_path / "o2"])  # fmt: skip
    assert res.exit_code == 2 and "lags" in res.stderr and "Traceback" not in res.output
    res = run(["sysid", recording, "--input", "length_m", "--output", "force_N",
               "--irf-lags", 5, "--out", tmp_path / "o3"])  # fmt: skip
    assert res.exit_code == 2 and "--method irf" in res.stderr


def test_sysid_ensemble(tmp_path):
    """Long-format recordings of 60 realisations whose stiffness rises linearly in time."""
    from tests.test_sysid import _ramp_ensemble

    t, x, y, K = _ramp_ensemble(n_real=60, n=400, noise=0.02)
    n_real, n = x.shape
    df = pd.DataFrame({"trial": np.repeat(np.arange(n_real), n), "time_s": np.tile(t, n_real),
                       "length_mm": x.ravel() * 1000.0, "force_N": y.ravel()})  # fmt: skip
    rec = _write(tmp_path, "ens.csv", df)
    res = run(["sysid-ensemble", rec, "--input", "length_mm", "--input-unit", "mm",
               "--output", "force_N", "--realisation-col", "trial",
               "--out", tmp_path / "o"])  # fmt: skip
    assert res.exit_code == 0, res.output
    tv = pd.read_csv(tmp_path / "o" / "time_varying.csv")
    assert list(tv.columns[:4]) == ["time_s", "stiffness_N_per_m", "damping_Ns_per_m", "vaf"]
    assert len(tv) == n
    mid = slice(int(0.1 * n), int(0.9 * n))
    assert np.max(np.abs(tv["stiffness_N_per_m"].to_numpy()[mid] / K[mid] - 1)) < 0.05
    assert np.max(np.abs(tv["damping_Ns_per_m"].to_numpy()[mid] / 10.0 - 1)) < 0.05
    assert (tmp_path / "o" / "time_varying.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "o" / "ensemble.json").read_text())
    assert summary["n_realisations"] == 60 and "least squares" in summary["settings"]["method"]
    # a velocity column and a pooling window
    v = np.gradient(x, t, axis=1)
    df["velocity_mm_per_s"] = v.ravel() * 1000.0
    rec_v = _write(tmp_path, "ens_v.csv", df)
    res = run(["sysid-ensemble", rec_v, "--input", "length_mm", "--input-unit", "mm",
               "--output", "force_N", "--realisation-col", "trial", "--velocity-col",
               "velocity_mm_per_s", "--window-s", 0.005, "--out", tmp_path / "ov"])  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "ov" / "ensemble.json").read_text())
    assert s["window_samples"] == 5 and s["settings"]["velocity"] == "given"
    tv = pd.read_csv(tmp_path / "ov" / "time_varying.csv")
    assert np.max(np.abs(tv["stiffness_N_per_m"].to_numpy()[mid] / K[mid] - 1)) < 0.05
    # bad input: one line, exit 2
    ragged = _write(tmp_path, "ragged.csv", df.iloc[:-1])
    for args, text in [
        ([ragged, "--input", "length_mm", "--output", "force_N", "--realisation-col", "trial"],
         "differ in length"),
        ([rec, "--input", "length_mm", "--output", "force_N", "--realisation-col", "run"],
         "unknown column"),
        ([rec, "--input", "length_mm", "--output", "force_N", "--realisation-col", "trial",
          "--fs", 500], "disagrees"),
    ]:  # fmt: skip
        bad = run(["sysid-ensemble", *args, "--out", tmp_path / "b"])
        assert bad.exit_code == 2 and text in bad.stderr and "Traceback" not in bad.output
        assert len([ln for ln in bad.stderr.splitlines() if ln.strip()]) == 1
