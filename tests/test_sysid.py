"""Tests of the sysid package (issue 3; spec kirsch1994 §3, §4, §8)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy import signal

import perturbations as pt
import sysid
from sysid import SysIdInputError

FS = 333.0
K_FIG4 = 4460.0  # 4.46 N/mm
B_FIG4 = 8.9  # 0.0089 N s/mm


@pytest.fixture(scope="module")
def ws() -> pt.WaveformSet:
    return pt.reference_waveforms()


def spring_damper(ws, bw, amp=1.6, K=K_FIG4, B=B_FIG4):
    w = ws.get(amp, bw)
    return w.length_m, K * w.length_m + B * w.velocity_m_per_s, w.velocity_m_per_s


def add_noise(y, snr_db, seed):
    rng = np.random.default_rng(seed)
    return y + rng.standard_normal(y.size) * np.std(y) / 10 ** (snr_db / 20)


# --- MATLAB parity (spec §3.2, §8) -------------------------------------------------------


def test_matlab_parity_segmentation(ws):
    x, y, _ = spring_damper(ws, 90)
    frf = sysid.frequency_response(x, y, FS)
    assert frf.n_segments == 7
    assert frf.freq_hz.size == 257
    assert frf.df_hz == 0.650390625
    assert frf.freq_hz[1] == pytest.approx(0.650390625)
    s = frf.settings
    assert (s["nperseg"], s["noverlap"], s["nfft"], s["detrend"]) == (455, 227, 512, False)
    assert s["window"] == "hamming" and s["symmetric_window"] is True
    assert s["samples_used"] == 1823
    assert sysid.matlab_welch_defaults(2048) == {"nperseg": 455, "noverlap": 227, "nfft": 512}


def test_h1_equals_csd_over_welch(ws):
    x, y, _ = spring_damper(ws, 35)
    y = add_noise(y, 20, 3)
    frf = sysid.frequency_response(x, y, FS)
    win = signal.windows.hamming(455, sym=True)
    kw = dict(fs=FS, window=win, nperseg=455, noverlap=227, nfft=512, detrend=False)
    _, gxy = signal.csd(x, y, **kw)
    _, gxx = signal.welch(x, **kw)
    _, gyy = signal.welch(y, **kw)
    np.testing.assert_allclose(frf.H, gxy / gxx, rtol=1e-12)
    np.testing.assert_allclose(frf.coherence_sq, np.abs(gxy) ** 2 / (gxx * gyy), rtol=1e-12)
    _, coh = signal.coherence(x, y, **kw)
    np.testing.assert_allclose(frf.coherence_sq, coh, rtol=1e-10)
    # H1 = G_yx/G_xx: a pure delay of y shows up as a phase lag (negative phase)
    lagged = np.roll(x, 3)
    frf_lag = sysid.frequency_response(x, lagged, FS)
    assert frf_lag.phase_rad[20] < 0


@pytest.mark.parametrize(
    "bw, hi_index, hi_hz", [(15, 24, 15.609), (35, 55, 35.771), (90, 139, 90.404)]
)
def test_reference_band_indices(ws, bw, hi_index, hi_hz):
    x, y, _ = spring_damper(ws, bw)
    band = sysid.select_band(sysid.frequency_response(x, y, FS), 4.0, bw)
    assert band.ok and band.reason == ""
    assert band.lo_index == 5 and band.lo_hz == pytest.approx(3.252, abs=1e-3)
    assert band.hi_index == hi_index and band.hi_hz == pytest.approx(hi_hz, abs=1e-3)
    assert band.n_bins == hi_index - 4  # 20 / 51 / 135 bins
    assert (band.search_lo_index, band.search_hi_index) == (5, hi_index)


def _fake_frf(coh):
    coh = np.asarray(coh, dtype=float)
    f = np.arange(coh.size) * 0.650390625
    return SimpleNamespace(freq_hz=f, coherence_sq=coh, H=np.ones(coh.size, complex))


def test_reference_rule_keeps_interior_low_bins_and_paper_rule_drops_them():
    coh = np.full(257, 0.9)
    coh[:8] = 0.3  # below threshold up to k = 7 (4.55 Hz)
    coh[12] = 0.1  # interior dip
    coh[20:] = 0.2  # above 12.4 Hz incoherent
    frf = _fake_frf(coh)
    ref = sysid.select_band(frf, 4.0, 15.0)
    assert (ref.lo_index, ref.hi_index) == (8, 19)
    assert 12 in ref.indices and ref.n_bins == 12
    paper = sysid.select_band(frf, 4.0, 15.0, rule="paper")
    assert 12 not in paper.indices
    assert paper.lo_index == 8 and paper.hi_index == 19
    mask = ref.mask(257)
    assert mask.sum() == 12 and mask[12]


def test_paper_rule_starts_at_lo_hz(ws):
    x, y, _ = spring_damper(ws, 15)
    frf = sysid.frequency_response(x, y, FS)
    band = sysid.select_band(frf, 4.0, 15.0, rule="paper")
    assert band.ok
    assert band.lo_hz >= 4.0 and band.hi_hz <= 15.0
    assert band.lo_index == 7 and band.hi_index == 23


def test_threshold_and_limits_are_parameters():
    coh = np.linspace(0.0, 1.0, 257)
    frf = _fake_frf(coh)
    b1 = sysid.select_band(frf, 4.0, 150.0, threshold=0.5)
    b2 = sysid.select_band(frf, 4.0, 150.0, threshold=0.8)
    assert b1.lo_index < b2.lo_index
    assert b1.threshold == 0.5 and b1.settings["threshold"] == 0.5


def test_no_coherent_band_is_flagged_result():
    frf = _fake_frf(np.full(257, 0.2))
    band = sysid.select_band(frf, 4.0, 35.0)
    assert not band.ok and band.n_bins == 0
    assert "no coherent band" in band.reason and "0.67" in band.reason
    one = np.full(257, 0.2)
    one[30] = 0.9
    narrow = sysid.select_band(_fake_frf(one), 4.0, 35.0)
    assert not narrow.ok and narrow.n_bins == 1 and "too narrow" in narrow.reason
    out = sysid.select_band(frf, 170.0, 200.0)
    assert not out.ok and "no frequency bin" in out.reason


def test_analyse_flags_incoherent_recording():
    rng = np.random.default_rng(7)
    x = pt.reference_waveforms(amplitudes_mm=(1.6,), bandwidths_hz=(35,)).waveforms[0].length_m
    y = rng.standard_normal(x.size)  # unrelated to x
    a = sysid.analyse(x, y, np.gradient(x, 1 / FS), FS, 35.0)
    assert not a.ok and a.fit is None
    assert "coherence" in a.reason
    assert np.isnan(a.vaf_time)
    d = a.to_dict()
    assert d["ok"] is False and d["stiffness_N_per_m"] is None and d["reason"]


# --- fits ------------------------------------------------------------------------------


@pytest.mark.parametrize("bw", [15, 35, 90])
def test_spring_damper_recovered_without_noise(ws, bw):
    x, y, v = spring_damper(ws, bw)
    a = sysid.analyse(x, y + 3.0, v, FS, bw)
    assert a.ok
    assert a.fit.stiffness_N_per_m == pytest.approx(K_FIG4, rel=1e-3)
    assert a.vaf_time > 0.9999
    assert a.fit.stiffness_stderr_N_per_m > 0 and a.fit.damping_stderr_Ns_per_m > 0


_B35_KNOWN = (
    "known deviation: with the reference (quartic, top-bin-normalised) objective the 35 Hz "
    "damping is +0.169 % off (seed 0): the Welch estimate of x' vs j omega X is biased by "
    "segment windowing and this objective weights the biased top bins; the least-squares "
    "objective meets 0.1 % (test below)"
)


@pytest.mark.parametrize(
    "bw", [15, pytest.param(35, marks=pytest.mark.xfail(strict=True, reason=_B35_KNOWN)), 90]
)
def test_spring_damper_damping_within_0p1_percent_without_noise(ws, bw):
    x, y, v = spring_damper(ws, bw)
    a = sysid.analyse(x, y + 3.0, v, FS, bw)
    assert a.fit.damping_Ns_per_m == pytest.approx(B_FIG4, rel=1e-3)


@pytest.mark.parametrize("bw", [15, 35, 90])
def test_least_squares_objective_without_noise(ws, bw):
    x, y, v = spring_damper(ws, bw)
    a = sysid.analyse(x, y, v, FS, bw, objective="least-squares")
    assert a.fit.objective == "least-squares"
    assert a.fit.stiffness_N_per_m == pytest.approx(K_FIG4, rel=1e-3)
    assert a.fit.damping_Ns_per_m == pytest.approx(B_FIG4, rel=1e-3)


@pytest.mark.parametrize("bw", [35, 90])
def test_spring_damper_recovered_with_20db_noise(ws, bw):
    x, y, v = spring_damper(ws, bw)
    ks, bs = [], []
    for seed in range(8):
        a = sysid.analyse(x, add_noise(y, 20.0, 100 + seed), v, FS, bw)
        assert a.ok
        ks.append(a.fit.stiffness_N_per_m)
        bs.append(a.fit.damping_Ns_per_m)
        assert a.fit.stiffness_N_per_m == pytest.approx(K_FIG4, rel=0.01)
        assert 0.985 < a.vaf_time < 0.995  # 20 dB noise caps the VAF at 0.99
    # single realisations of B scatter by ~1.4 % (35 Hz) / 0.8 % (90 Hz) rms at 20 dB
    assert np.mean(ks) == pytest.approx(K_FIG4, rel=0.01)
    assert np.mean(bs) == pytest.approx(B_FIG4, rel=0.01)


def test_fit_standard_errors_scale_with_noise(ws):
    x, y, v = spring_damper(ws, 90)
    lo = sysid.analyse(x, add_noise(y, 40.0, 1), v, FS, 90).fit
    hi = sysid.analyse(x, add_noise(y, 20.0, 1), v, FS, 90).fit
    assert hi.damping_stderr_Ns_per_m > 5 * lo.damping_stderr_Ns_per_m
    assert hi.covariance.shape == (2, 2)


@pytest.mark.parametrize("objective", ["reference", "least-squares"])
def test_mass_fit_recovers_k_b_m(ws, objective):
    K, B, M = 4460.0, 8.9, 0.01
    w = ws.get(1.6, 90)
    x, v = w.length_m, w.velocity_m_per_s
    acc = pt.spectral_derivative(v, FS)
    y = K * x + B * v + M * acc
    a = sysid.analyse(x, y, v, FS, 90, model="spring-damper-mass", objective=objective)
    f = a.fit
    assert f.model == "spring-damper-mass"
    assert f.stiffness_N_per_m == pytest.approx(K, rel=1e-3)
    assert f.damping_Ns_per_m == pytest.approx(B, rel=2e-3)
    assert f.mass_kg == pytest.approx(M, rel=1e-2)
    assert f.mass_stderr_kg > 0
    assert a.vaf_time > 0.9999
    d = a.to_dict()
    assert "mass_kg" in d and "mass_kg_stderr_nominal" in d and "mass_kg_stderr" not in d


def test_fig4_example(ws):
    """Paper Fig. 4: 4.46 N/mm spring || 0.0089 N s/mm damper."""
    x, y, v = spring_damper(ws, 35)
    a = sysid.analyse(x, y, v, FS, 35)
    frf = a.frf
    assert frf.gain[0] / 1000 == pytest.approx(4.46, abs=0.02)  # near 0 Hz
    k35 = int(np.argmin(np.abs(frf.freq_hz - 35.0)))
    assert frf.gain[k35] / 1000 == pytest.approx(4.9, abs=0.05)
    assert frf.phase_deg[k35] == pytest.approx(24.0, abs=1.0)
    fit = a.fit
    assert fit.gain_N_per_m(0.0) / 1000 == pytest.approx(4.46, abs=0.01)
    assert fit.gain_N_per_m(35.0) / 1000 == pytest.approx(4.9, abs=0.05)
    assert np.degrees(fit.phase_rad(35.0)) == pytest.approx(24.0, abs=0.5)


def test_fit_rejects_unusable_band():
    frf = _fake_frf(np.full(257, 0.2))
    band = sysid.select_band(frf, 4.0, 35.0)
    with pytest.raises(SysIdInputError, match="band"):
        sysid.fit_spring_damper(frf, band)
    with pytest.raises(SysIdInputError, match="objective"):
        sysid.fit_spring_damper(frf, [1, 2, 3], objective="quartic")
    with pytest.raises(SysIdInputError, match="needs at least 3"):
        sysid.fit_spring_damper(frf, [4, 5], model="spring-damper-mass")


# --- VAF -------------------------------------------------------------------------------


def test_vaf_definitions(ws):
    y = np.array([1.0, 2.0, 3.0, 4.0])
    assert sysid.vaf(y, y) == 1.0
    assert sysid.vaf(y, y + 10.0) == 1.0  # offsets do not matter
    assert sysid.vaf(y, np.full(4, 2.5)) == pytest.approx(0.0)
    x, f, v = spring_damper(ws, 90)
    a = sysid.analyse(x, f, v, FS, 90)
    assert sysid.vaf_time(f, x, v, a.fit) == pytest.approx(a.vaf_time)
    assert sysid.vaf_gain(a.frf, a.band, a.fit) == pytest.approx(a.vaf_gain)
    assert a.vaf_gain > 0.99 and a.vaf_phase > 0.99
    with pytest.raises(SysIdInputError, match="constant"):
        sysid.vaf(np.ones(4), y)


# --- rich objects ----------------------------------------------------------------------


def test_confidence_bounds(ws):
    x, y, v = spring_damper(ws, 90)
    frf = sysid.frequency_response(x, add_noise(y, 10.0, 5), FS)
    b = frf.bounds
    assert b.level == 0.95 and b.n_d == 7
    band = sysid.select_band(frf, 4.0, 90.0)
    idx = band.indices
    true = K_FIG4 + 1j * 2 * np.pi * frf.freq_hz[idx] * B_FIG4
    assert np.all(b.gain_lo[idx] <= frf.gain[idx]) and np.all(frf.gain[idx] <= b.gain_hi[idx])
    inside = (np.abs(true) >= b.gain_lo[idx]) & (np.abs(true) <= b.gain_hi[idx])
    assert inside.mean() > 0.8
    assert np.all(b.coherence_sq_lo <= b.coherence_sq_hi)
    assert np.all((b.coherence_sq_lo >= 0) & (b.coherence_sq_hi <= 1))
    assert np.all(b.phase_lo_rad[idx] <= frf.phase_rad[idx])
    wider = frf.confidence(0.99)
    assert np.all(wider.gain_hi[idx] >= b.gain_hi[idx])
    # the error shrinks as the coherence rises
    c = sysid.frf_confidence(np.ones(3), [0.5, 0.9, 0.99], 7)
    assert c.gain_rel_error[0] > c.gain_rel_error[1] > c.gain_rel_error[2]
    single = sysid.frf_confidence(np.ones(3), [1.0, 1.0, 1.0], 1)
    assert np.all(np.isnan(single.gain_lo))


def test_to_frd_dataframe_and_plot(ws, tmp_path):
    import control

    x, y, v = spring_damper(ws, 35)
    a = sysid.analyse(x, y, v, FS, 35)
    frd = a.frf.to_frd()
    assert isinstance(frd, control.FrequencyResponseData)
    np.testing.assert_allclose(np.ravel(frd.omega), 2 * np.pi * a.frf.freq_hz)
    resp = np.squeeze(frd.frdata)
    np.testing.assert_allclose(resp, a.frf.H)
    df = a.to_dataframe()
    for col in ("freq_hz", "gain_N_per_m", "phase_deg", "coherence_sq", "gain_lo_N_per_m",
                "gain_hi_N_per_m", "in_band"):  # fmt: skip
        assert col in df.columns
    assert df["in_band"].sum() == a.band.n_bins
    fig = a.plot()
    assert len(fig.axes) == 3
    fig.savefig(tmp_path / "bode.png")
    fig2 = a.frf.plot()
    assert len(fig2.axes) == 3
    d = a.to_dict()
    assert d["settings"]["band_rule"] == "reference" and d["settings"]["objective"] == "reference"
    assert d["n_segments"] == 7 and d["band_hz"][0] == pytest.approx(3.252, abs=1e-3)


def test_analyse_subtracts_reference_sample(ws):
    x, y, v = spring_damper(ws, 35)
    a = sysid.analyse(x, y + 7.5, v, FS, 35)
    assert a.y_offset_N == pytest.approx(7.5)
    b = sysid.analyse(x, y + 7.5, v, FS, 35, reference_index=None)
    assert b.y_offset_N == 0.0




# --- bad input -------------------------------------------------------------------------


def test_bad_input_short_record():
    with pytest.raises(SysIdInputError, match="shorter than one Welch segment"):
        sysid.frequency_response(np.arange(100.0), np.arange(100.0) ** 2, FS, nperseg=455)
    with pytest.raises(SysIdInputError, match="x"):
        sysid.frequency_response([1.0], [2.0], FS)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_bad_input_non_finite(bad):
    x = np.sin(np.arange(2048.0))
    y = x.copy()
    y[10] = bad
    with pytest.raises(SysIdInputError, match=r"y: 1 NaN/inf sample\(s\) \(first at index 10"):
        sysid.frequency_response(x, y, FS)


def test_bad_input_constant_signals():
    x = np.sin(np.arange(2048.0))
    with pytest.raises(SysIdInputError, match="x: constant"):
        sysid.frequency_response(np.full(2048, 3.0), x, FS)
    with pytest.raises(SysIdInputError, match="y: constant"):
        sysid.frequency_response(x, np.zeros(2048), FS)
    with pytest.raises(SysIdInputError, match="y: constant"):
        sysid.analyse(x, np.zeros(2048), x, FS, 35.0)


def test_bad_input_settings():
    x = np.sin(np.arange(2048.0))
    y = np.cos(np.arange(2048.0))
    with pytest.raises(SysIdInputError, match="equal length"):
        sysid.frequency_response(x, y[:-1], FS)
    with pytest.raises(SysIdInputError, match="fs_hz"):
        sysid.frequency_response(x, y, 0.0)
    with pytest.raises(SysIdInputError, match="noverlap"):
        sysid.frequency_response(x, y, FS, noverlap=455)
    with pytest.raises(SysIdInputError, match="nfft"):
        sysid.frequency_response(x, y, FS, nfft=256)
    with pytest.raises(SysIdInputError, match="window"):
        sysid.frequency_response(x, y, FS, window="no-such-window")
    with pytest.raises(SysIdInputError, match="detrend"):
        sysid.frequency_response(x, y, FS, detrend="quadratic")
    with pytest.raises(SysIdInputError, match="band_rule"):
        sysid.analyse(x, y, y, FS, 35.0, band_rule="kirsch")
    with pytest.raises(SysIdInputError, match="reference_index"):
        sysid.analyse(x, y, y, FS, 35.0, reference_index=5000)
    with pytest.raises(SysIdInputError, match="threshold"):
        sysid.select_band(sysid.frequency_response(x, y, FS), threshold=1.5)


def test_fs_from_time():
    t = np.arange(2048) * (2048 / 333) / 2047
    assert sysid.fs_from_time(t) == pytest.approx(2047 / (2048 / 333))
    bad = t.copy()
    bad[100] = bad[99]
    with pytest.raises(SysIdInputError, match="not strictly increasing at index 100"):
        sysid.fs_from_time(bad)
    jitter = t.copy()
    jitter[500] += 0.3 * (t[1] - t[0])
    with pytest.raises(SysIdInputError, match="non-uniform"):
        sysid.fs_from_time(jitter)
    rev = t[::-1]
    with pytest.raises(SysIdInputError, match="increasing"):
        sysid.fs_from_time(rev)


# --- issue 15: default upper band limit from the input auto-spectrum -------------------


def test_input_bandwidth_rule():
    f = np.arange(257) * 0.650390625
    gxx = np.where(f <= 20.0, 1.0, 0.0)  # flat input power up to 20 Hz, none above
    frf = SimpleNamespace(freq_hz=f, G_xx=gxx, coherence_sq=np.ones(257), H=np.ones(257))
    inside = (f >= 4.0) & (f <= 20.0)
    k = np.nonzero(inside)[0]
    expected = f[k[int(np.ceil(0.9 * k.size)) - 1]]  # the bin where 90 % of the power is reached
    assert sysid.input_bandwidth(frf) == expected
    assert sysid.input_bandwidth(frf, power_fraction=1.0) == f[k[-1]]
    assert sysid.input_bandwidth(frf, lo_hz=10.0) > expected  # power below lo_hz is not counted
    with pytest.raises(SysIdInputError, match="power_fraction"):
        sysid.input_bandwidth(frf, power_fraction=0.0)
    with pytest.raises(SysIdInputError, match="G_xx"):
        sysid.input_bandwidth(_fake_frf(np.ones(257)))
    # all input power at lo_hz itself: the default band still reaches the next bin
    low = SimpleNamespace(freq_hz=f, G_xx=np.where(f <= 4.0, 1.0, 0.0), coherence_sq=np.ones(257),
                          H=np.ones(257))  # fmt: skip
    band = sysid.select_band(low, lo_hz=f[6])  # 3.9 Hz: the last bin with input power
    assert sysid.input_bandwidth(low, lo_hz=f[6]) == f[6]
    assert band.hi_limit_hz == f[7] and band.ok
    assert sysid.input_bandwidth(low, lo_hz=f[8]) == f[8]  # no input power above lo_hz


@pytest.mark.parametrize("bw, lo, hi", [(15, 1.3, 1.6), (35, 1.2, 1.35), (90, 1.0, 1.05)])
def test_default_band_ends_at_input_power_bandwidth(ws, bw, lo, hi):
    x, y, v = spring_damper(ws, bw)
    frf = sysid.frequency_response(x, y, FS)
    bw_in = sysid.input_bandwidth(frf)
    assert lo * bw < bw_in < hi * bw  # 2nd-order Butterworth: ~1.4 f_c, Nyquist-limited at 90 Hz
    band = sysid.select_band(frf)
    assert band.hi_source == "input-power" and band.hi_limit_hz == bw_in
    assert band.input_bandwidth_hz == bw_in and band.warning == ""
    assert band.hi_hz <= bw_in + 1.0  # the reference rule's 1 Hz margin
    assert band.settings["hi_hz_source"] == "input-power"
    nyq = sysid.select_band(frf, hi_hz="nyquist")
    assert nyq.hi_source == "nyquist" and nyq.hi_limit_hz == frf.freq_hz[-1]
    assert nyq.hi_hz > 150.0 and "extends past" in nyq.warning  # coherence ~1 up to Nyquist
    a = sysid.analyse(x, y, v, FS, None)
    assert a.fit.stiffness_N_per_m == pytest.approx(K_FIG4, rel=1e-3)
    assert a.fit.damping_Ns_per_m == pytest.approx(B_FIG4, rel=3e-3)
    assert a.to_dict()["band_upper_limit_source"] == "input-power"
    with pytest.raises(SysIdInputError, match="hi_hz"):
        sysid.select_band(frf, hi_hz="half")


def test_given_band_limit_is_unchanged_by_the_default_rule(ws):
    """The study passes its band explicitly: the band of a given hi_hz is what it always was."""
    x, y, _ = spring_damper(ws, 35)
    frf = sysid.frequency_response(x, y, FS)
    band = sysid.select_band(frf, 4.0, 35.0)
    assert band.hi_source == "given" and band.hi_index == 55 and band.warning == ""
    wide = sysid.select_band(frf, 4.0, 80.0)
    assert "extends past the input's bandwidth" in wide.warning


# --- confidence intervals of K and B (issue 15) ------------------------------------------


def _noisy_spring_dampers(n_draws, bw, seed, n=1024, pad=100, snr_db=20.0, K=3712.0, B=13.7):
    """n_draws records: a new Kirsch-style input each (2nd-order Butterworth-filtered normal
    noise, zero padding, 1.6 mm signed max), y = K x + B xdot (spectral derivative) plus white
    output noise at snr_db."""
    rng = np.random.default_rng(seed)
    base = rng.standard_normal((n_draws, n))
    base[:, :pad] = 0.0
    base[:, n - pad - 1 :] = 0.0
    x = signal.lfilter(*pt.butterworth_lowpass(bw, FS), base, axis=1)
    x *= 1.6e-3 / x.max(axis=1, keepdims=True)
    s = 2j * np.pi * np.fft.rfftfreq(n, 1.0 / FS)
    s[-1] = 0.0
    v = np.fft.irfft(np.fft.rfft(x, axis=1) * s, n=n, axis=1)
    y = K * x + B * v
    y += rng.standard_normal(y.shape) * y.std(axis=1, keepdims=True) / 10 ** (snr_db / 20)
    return x, y


def test_fit_intervals_cover_true_k_and_b():
    """95 % intervals of the reference (default) objective cover the true K and B of a known
    noisy spring-damper in 88-99 % of 200 draws (new input and noise per draw)."""
    K, B, bw = 3712.0, 13.7, 35.0
    x, y = _noisy_spring_dampers(200, bw, seed=2024)
    hits = np.zeros((200, 2), dtype=bool)
    for i in range(200):
        frf = sysid.frequency_response(x[i], y[i], FS)
        band = sysid.select_band(frf, 4.0, bw)
        fit = sysid.fit_spring_damper(frf, band)
        ci = sysid.fit_intervals(x[i], y[i], frf, band, fit)
        (k_lo, k_hi), (b_lo, b_hi) = ci.stiffness_ci_N_per_m, ci.damping_ci_Ns_per_m
        assert k_lo < fit.stiffness_N_per_m < k_hi and b_lo < fit.damping_Ns_per_m < b_hi
        hits[i] = (k_lo <= K <= k_hi, b_lo <= B <= b_hi)
    coverage = hits.mean(axis=0)
    assert np.all((0.88 <= coverage) & (coverage <= 0.99)), coverage


def test_fit_intervals_mechanics(ws):
    x, y, v = spring_damper(ws, 35)
    y = add_noise(y, 20.0, 11)
    frf = sysid.frequency_response(x, y, FS)
    band = sysid.select_band(frf, 4.0, 35.0)
    # the per-segment periodograms reproduce the Welch estimate
    from sysid.intervals import refit, segment_periodograms

    S_yx, S_xx = segment_periodograms(x, y, frf)
    np.testing.assert_allclose(S_yx.mean(axis=0), frf.G_yx, rtol=1e-10)
    np.testing.assert_allclose(S_xx.mean(axis=0), frf.G_xx, rtol=1e-10)
    # the vectorised refit finds the optimiser's solution for every objective and model
    f = frf.freq_hz[band.indices]
    S_yx, S_xx = S_yx[:, band.indices], S_xx[:, band.indices]
    H = (S_yx.sum(0) - S_yx) / (S_xx.sum(0) - S_xx)
    for objective in ("reference", "least-squares"):
        for model in ("spring-damper", "spring-damper-mass"):
            fit = sysid.fit_spring_damper(frf, band, objective=objective, model=model)
            fast = refit(f, H, fit)
            slow = [
                sysid.fit_spring_damper(
                    SimpleNamespace(freq_hz=f, H=h), np.arange(f.size), objective, model
                ).params
                for h in H
            ]
            # (MINPACK stops at ftol = 1e-8: on the quartic objective ~1e-5 in K, B)
            np.testing.assert_allclose(fast[:, :2], np.asarray(slow)[:, :2], rtol=1e-4)
    fit = sysid.fit_spring_damper(frf, band)
    ci = sysid.fit_intervals(x, y, frf, band, fit)
    assert ci.n_segments == ci.n_groups == 7 and ci.replicates.shape == (7, 2)
    assert ci.overlap_inflation == pytest.approx(1.108, abs=2e-3)  # Hamming, 50 % overlap
    assert 5.5 < ci.dof < 6.0
    assert set(ci.to_dict()) == {"stiffness_ci95_N_per_m", "damping_ci95_Ns_per_m", "intervals"}
    # no overlap: no correction, G - 1 degrees of freedom
    frf0 = sysid.frequency_response(x, y, FS, noverlap=0)
    band0 = sysid.select_band(frf0, 4.0, 35.0)
    ci0 = sysid.fit_intervals(x, y, frf0, band0, sysid.fit_spring_damper(frf0, band0))
    assert ci0.overlap_inflation == pytest.approx(1.0) and ci0.dof == pytest.approx(3.0)
    # long records: at most max_groups refits
    long_x = np.tile(x, 8)
    long_y = np.tile(y, 8)
    frfl = sysid.frequency_response(long_x, long_y, FS, nperseg=455)
    bandl = sysid.select_band(frfl, 4.0, 35.0)
    cil = sysid.fit_intervals(long_x, long_y, frfl, bandl, sysid.fit_spring_damper(frfl, bandl))
    assert cil.n_segments > 20 and cil.n_groups == 20
    a = sysid.analyse(x, y, v, FS, 35.0, intervals=True)
    d = a.to_dict()
    assert d["stiffness_ci95_N_per_m"] == list(a.intervals.stiffness_ci_N_per_m)
    assert "jackknife" in d["settings"]["intervals"]
    with pytest.raises(SysIdInputError, match="reproduce"):
        sysid.fit_intervals(x[::-1], y, frf, band, fit)
    with pytest.raises(SysIdInputError, match="level"):
        sysid.fit_intervals(x, y, frf, band, fit, level=1.5)
    assert sysid.analyse(x, y, v, FS, 35.0).intervals is None  # off by default (the study)


# --- impulse response (issue 15) ---------------------------------------------------------


def test_impulse_response_of_a_known_filter():
    """White input through a known 2nd-order low-pass (and a 2-sample advance): the estimate
    matches the true IRF, its bounds cover it, the acausal part is ~0, H matches the filter."""
    fs, n = 1000.0, 20_000
    rng = np.random.default_rng(8)
    x = rng.standard_normal(n)
    b, a = signal.butter(2, 100.0 / (fs / 2))
    y_clean = signal.lfilter(b, a, x)
    y = y_clean + 0.1 * y_clean.std() * rng.standard_normal(n)
    r = sysid.impulse_response(x, y, fs, lags=(10, 30))
    true = np.zeros(41)
    true[10:] = signal.lfilter(b, a, np.r_[1.0, np.zeros(30)]) * fs  # h = impulse response / dt
    assert r.lags_s[0] == pytest.approx(-0.010) and r.lags_s[-1] == pytest.approx(0.030)
    assert np.max(np.abs(r.irf - true)) < 0.02 * np.max(np.abs(true))
    inside = (r.lower <= true) & (true <= r.upper)
    assert inside.mean() >= 0.85
    assert np.all(r.lower < r.irf) and np.all(r.irf < r.upper)
    assert r.vaf > 0.98 and 1 <= r.order <= 41 and np.argmin(r.mdl) + 1 == r.order
    _, h_true = signal.freqz(b, a, worN=r.freq_hz, fs=fs)
    sel = r.freq_hz < 200.0
    assert np.max(np.abs(r.H[sel] - h_true[sel])) < 0.02
    np.testing.assert_allclose(r.frequency_response(r.freq_hz), r.H)
    np.testing.assert_allclose(r.predict(x)[100:-100], y_clean[100:-100], atol=0.05 * y.std())
    df = r.to_dataframe()
    assert list(df.columns) == ["lag_s", "irf", "lower", "upper"] and len(df) == 41


@pytest.mark.parametrize("bw", [15, 35, 90])
def test_impulse_response_spring_damper_k_b(ws, bw):
    """A spring-damper driven by the Kirsch waveform: K and B from the IRF within 0.1 %
    without noise; with 20 dB output noise within 3 % and within 2 % of the Welch path (over
    20 noise seeds the IRF's rms errors were 0.2-0.6 % (K), 0.5-1.1 % (B), max 2.5 %; IRF vs
    Welch max 1.7 %). A band-limited input makes the Toeplitz matrix ill-conditioned, which the
    pseudo-inverse handles."""
    x, y, v = spring_damper(ws, bw, K=3712.0, B=13.7)
    clean = sysid.impulse_response(x, y, FS)
    assert clean.fit.stiffness_N_per_m == pytest.approx(3712.0, rel=1e-3)
    assert clean.fit.damping_Ns_per_m == pytest.approx(13.7, rel=1e-3)
    y = add_noise(y, 20.0, 21)
    r = sysid.impulse_response(x, y, FS)
    assert r.fit.stiffness_N_per_m == pytest.approx(3712.0, rel=0.03)
    assert r.fit.damping_Ns_per_m == pytest.approx(13.7, rel=0.03)
    a = sysid.analyse(x, y, v, FS, None)
    assert r.fit.stiffness_N_per_m == pytest.approx(a.stiffness_N_per_m, rel=0.02)
    assert r.fit.damping_Ns_per_m == pytest.approx(a.damping_Ns_per_m, rel=0.02)
    assert r.order < r.irf.size or bw == 90  # MDL drops the directions the input lacks
    assert r.settings["lags_negative"] == r.settings["lags_positive"] == 17  # 50 ms


def test_impulse_response_bad_input():
    x = np.random.default_rng(0).standard_normal(200)
    with pytest.raises(SysIdInputError, match="lags"):
        sysid.impulse_response(x, x, FS, lags=100)
    with pytest.raises(SysIdInputError, match="lags"):
        sysid.impulse_response(x, x, FS, lags=(-1, 3))
    with pytest.raises(SysIdInputError, match="order"):
        sysid.impulse_response(x, x, FS, lags=3, order=8)
    with pytest.raises(SysIdInputError, match="equal"):
        sysid.impulse_response(x, x[:-1], FS, lags=3)
    r = sysid.impulse_response(x, 2 * x, FS, lags=3, order=7)
    assert r.order == 7 and r.settings["order_rule"] == "given"


# --- time-varying impedance by ensemble identification (issue 15) ------------------------


def _ramp_ensemble(n_real=100, n=1000, fs=1000.0, noise=0.05, seed=4):
    """Realisations of a 9 mm/s ramp with a small 30 Hz perturbation; K rises linearly from
    2000 to 6000 N/m along the ramp, B = 10 N s/m; the mean force follows the ramp.

    The perturbation is built in the frequency domain (2nd-order Butterworth magnitude, random
    phases) so that its derivative is exact (``j omega`` bin by bin): built with
    ``numpy.gradient``, as it was, the truth carried that differentiator's bias (issue 24)."""
    from tests._sysid_truth import butterworth_input

    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    spectra = [butterworth_input(n, fs, 30.0, 0.5e-3, seed=seed * 1000 + r)
               for r in range(n_real)]  # fmt: skip
    w = 2j * np.pi * spectra[0][1]
    if n % 2 == 0:
        w[-1] = 0.0
    p = np.array([np.fft.irfft(X, n) for X, _ in spectra])
    pdot = np.array([np.fft.irfft(w * X, n) for X, _ in spectra])
    ramp = 0.009 * t
    K = 2000.0 + 4000.0 * t / t[-1]
    y = 5.0 + 2000.0 * ramp + K * p + 10.0 * pdot
    y += noise * np.std(K * p + 10.0 * pdot) * rng.standard_normal(y.shape)
    return t, ramp + p, y, K


def test_ensemble_impedance_recovers_rising_stiffness():
    t, x, y, K = _ramp_ensemble()
    r = sysid.ensemble_impedance(x, y, 1000.0)
    mid = slice(100, 900)  # the middle 80 % of the record
    assert np.max(np.abs(r.stiffness[mid] / K[mid] - 1.0)) < 0.05
    assert np.max(np.abs(r.damping[mid] / 10.0 - 1.0)) < 0.05
    assert np.all(r.vaf[mid] > 0.99) and np.all(r.stiffness_se[mid] > 0)
    # the spread is honest: the errors are of the size of the standard errors
    z = (r.stiffness[mid] - K[mid]) / r.stiffness_se[mid]
    assert 0.7 < np.std(z) < 1.5
    np.testing.assert_allclose(r.time_s, t)
    pooled = sysid.ensemble_impedance(x, y, 1000.0, window_samples=5)
    assert np.median(pooled.stiffness_se[mid]) < 0.5 * np.median(r.stiffness_se[mid])
    assert np.max(np.abs(pooled.stiffness[mid] / K[mid] - 1.0)) < 0.02
    df = r.to_dataframe()
    assert list(df.columns[:4]) == ["time_s", "stiffness", "damping", "vaf"]
    assert r.units == {"stiffness": "N/m", "damping": "N s/m"}
    fig = r.plot()
    assert len(fig.axes) == 3 and "N/m" in fig.axes[0].get_ylabel()


def test_ensemble_impedance_bad_input():
    x = np.ones((5, 50))
    with pytest.raises(SysIdInputError, match="shape"):
        sysid.ensemble_impedance(x, np.ones((4, 50)), 1000.0)
    with pytest.raises(SysIdInputError, match="realisations, samples"):
        sysid.ensemble_impedance(np.ones(50), np.ones(50), 1000.0)
    with pytest.raises(SysIdInputError, match="realisation"):
        sysid.ensemble_impedance(np.ones((1, 50)), np.ones((1, 50)), 1000.0)
    with pytest.raises(SysIdInputError, match="window_samples"):
        sysid.ensemble_impedance(x, x, 1000.0, window_samples=60)
    bad = x.copy()
    bad[0, 3] = np.nan
    with pytest.raises(SysIdInputError, match="NaN"):
        sysid.ensemble_impedance(bad, x, 1000.0)


def test_fit_to_transfer_function(ws):
    import control

    x, y, v = spring_damper(ws, 90)
    fit = sysid.analyse(x, y, v, FS, 90).fit
    tf = fit.to_transfer_function()
    assert isinstance(tf, control.TransferFunction)
    np.testing.assert_allclose(np.ravel(tf.num[0][0]), [fit.damping_Ns_per_m,
                                                        fit.stiffness_N_per_m])  # fmt: skip
    f = np.array([1.0, 10.0, 50.0])
    np.testing.assert_allclose(tf(2j * np.pi * f), fit.response(f), rtol=1e-12)
    acc = pt.spectral_derivative(v, FS)
    mass = sysid.analyse(x, y + 0.01 * acc, v, FS, 90, model="spring-damper-mass").fit
    tfm = mass.to_transfer_function()
    assert np.ravel(tfm.num[0][0]).size == 3
    np.testing.assert_allclose(tfm(2j * np.pi * f), mass.response(f), rtol=1e-12)


def test_units_are_metadata(ws):
    """Generic use: a joint (x in rad, y in N m); nothing is scaled, names follow the units."""
    x, y, _ = spring_damper(ws, 35)
    frf = sysid.frequency_response(x, y, FS, x_unit="rad", y_unit="N m")
    ref = sysid.frequency_response(x, y, FS)
    assert frf.units == {"x": "rad", "y": "N m", "gain": "N m/rad"}
    assert ref.units["gain"] == "N/m"
    np.testing.assert_array_equal(frf.H, ref.H)
    df = frf.to_dataframe()
    assert "gain_N_m_per_rad" in df.columns and "gain_hi_N_m_per_rad" in df.columns
    assert "gain_N_per_m" in ref.to_dataframe().columns
