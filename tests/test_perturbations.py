"""Tests of the perturbations package (issue 3; spec kirsch1994 §1)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import perturbations as pt
from perturbations import PerturbationInputError

SPEC_COEFFS = {
    15: ([0.0166123, 0.0332245, 0.0166123], [1, -1.6037408, 0.6701898]),
    35: ([0.0733212, 0.1466424, 0.0733212], [1, -1.1016492, 0.3949340]),
    90: ([0.3312071, 0.6624141, 0.3312071], [1, 0.1493116, 0.1755167]),
}


@pytest.fixture(scope="module")
def ws() -> pt.WaveformSet:
    return pt.reference_waveforms()


@pytest.mark.parametrize("bw", [15, 35, 90])
def test_filter_coefficients_match_spec(bw):
    b, a = pt.butterworth_lowpass(bw, 333.0)
    np.testing.assert_allclose(b, SPEC_COEFFS[bw][0], atol=6e-8)
    np.testing.assert_allclose(a, SPEC_COEFFS[bw][1], atol=6e-8)


def test_nine_waveforms_in_reference_order(ws):
    labels = [w.label for w in ws.waveforms]
    assert labels == [
        "0.4mm_15hz", "0.4mm_35hz", "0.4mm_90hz",
        "0.8mm_15hz", "0.8mm_35hz", "0.8mm_90hz",
        "1.6mm_15hz", "1.6mm_35hz", "1.6mm_90hz",
    ]  # fmt: skip


def test_leading_zeros_and_signed_max(ws):
    for w in ws.waveforms:
        assert w.length_m.shape == (2048,)
        assert np.all(w.length_m[:200] == 0.0)  # x(1:200) = 0 exactly
        assert w.length_m[200] != 0.0
        assert np.max(w.length_m) == pytest.approx(w.amplitude_mm / 1000.0, rel=1e-12)
        assert np.min(w.length_m) < 0.0  # the negative excursion is not scaled


def test_base_vector_padding_and_demeaning():
    xo = pt.base_vector(0)
    assert np.all(xo[:200] == 0.0)
    assert np.all(xo[1847:] == 0.0)  # 201 trailing zeros: MATLAB xo(1848:2048)
    assert xo[1846] != 0.0 and xo[200] != 0.0
    raw = np.random.default_rng(0).standard_normal(2048)
    expected = raw[199:1848] - raw[199:1848].mean()  # MATLAB xo(200:1848)
    np.testing.assert_allclose(xo[200:1847], expected[1:-1])


def test_one_base_vector_for_all_waveforms(ws):
    for bw in (15, 35, 90):
        ref = ws.get(1.6, bw).length_m
        for amp in (0.4, 0.8):
            np.testing.assert_allclose(ws.get(amp, bw).length_m, ref * amp / 1.6, rtol=1e-12)
    b, a = pt.butterworth_lowpass(35)
    x = signal.lfilter(b, a, ws.base)
    np.testing.assert_allclose(ws.get(0.8, 35).length_m, x * 0.8e-3 / x.max())


def test_time_grid_quirk(ws):
    dt = np.diff(ws.time_s)
    assert dt[0] == pytest.approx(6.15015015 / 2047, rel=1e-9)
    assert dt[0] * 1000 == pytest.approx(3.00447, abs=1e-5)
    assert ws.time_s[-1] == pytest.approx(2048 / 333.0)
    uni = pt.reference_waveforms(time_grid_kind="uniform").time_s
    assert np.diff(uni)[0] == pytest.approx(1 / 333.0)


def test_paper_variant_uniform_and_range_scaling():
    ws = pt.reference_waveforms(variant="paper")
    assert ws.settings["noise"] == "uniform" and ws.settings["scaling"] == "range"
    assert 0.9 < np.max(np.abs(ws.base)) < 1.1  # uniform [-1, 1], then demeaned
    assert abs(np.mean(ws.base[200:1847])) < 0.05
    for w in ws.waveforms:
        assert np.max(np.abs(w.length_m)) == pytest.approx(w.amplitude_mm / 1000.0)
        assert np.all(w.length_m[:200] == 0.0)
    mixed = pt.reference_waveforms(variant="reference", scaling="range")
    assert mixed.settings["noise"] == "normal"


def test_seed_changes_waveforms():
    a = pt.reference_waveforms(seed=0).get(1.6, 90).length_m
    b = pt.reference_waveforms(seed=1).get(1.6, 90).length_m
    assert not np.allclose(a, b)
    np.testing.assert_array_equal(a, pt.reference_waveforms(seed=0).get(1.6, 90).length_m)


def test_dataframe_columns_and_get(ws):
    df = ws.to_dataframe()
    assert df.columns[0] == "time_s"
    assert "length_1.6mm_90hz_m" in df.columns
    assert "velocity_0.4mm_15hz_m_per_s" in df.columns
    assert df.shape == (2048, 19)
    with pytest.raises(KeyError):
        ws.get(2.0, 15)


def test_spectral_derivative_correct_on_periodic_sine():
    fs, n = 333.0, 2048
    t = np.arange(n) / fs
    f0 = 20 * fs / n  # exactly on bin 20
    x = np.sin(2 * np.pi * f0 * t)
    xdot = pt.spectral_derivative(x, fs)
    np.testing.assert_allclose(xdot, 2 * np.pi * f0 * np.cos(2 * np.pi * f0 * t), atol=1e-9)


def test_spectral_derivative_reference_is_one_bin_shifted():
    fs, n = 333.0, 2048
    t = np.arange(n) / fs
    m = 20
    x = np.sin(2 * np.pi * m * fs / n * t)
    ref = pt.spectral_derivative(x, fs, variant="reference")
    cor = pt.spectral_derivative(x, fs, variant="correct")
    assert ref[0] == 0.0
    np.testing.assert_allclose(ref[1:], cor[1:] * (m + 1) / m, atol=1e-9)
    # spec §8: irfft(Y[0:1025] * j 2 pi (m+1) fs / N, n=2048), then xdot(1) = 0
    w = pt.reference_waveforms().get(1.6, 15).length_m
    y = np.fft.rfft(w)
    expected = np.fft.irfft(y * 1j * 2 * np.pi * (np.arange(1025) + 1) * fs / n, n=n)
    assert abs(expected[0]) < 1e-3
    expected[0] = 0.0
    np.testing.assert_allclose(pt.spectral_derivative(w, fs, "reference"), expected)


def test_waveform_velocity_uses_requested_derivative():
    a = pt.reference_waveforms(derivative="correct").get(1.6, 35)
    b = pt.reference_waveforms(derivative="reference").get(1.6, 35)
    np.testing.assert_allclose(a.velocity_m_per_s, pt.spectral_derivative(a.length_m, 333.0))
    assert not np.allclose(a.velocity_m_per_s, b.velocity_m_per_s)


def test_amplitude_spectrum_minus_3db_near_bandwidth(ws):
    for bw in (15, 35, 90):
        f, p = pt.amplitude_spectrum(ws.get(1.6, bw).length_m, 333.0)
        assert f.size == 1025 and f[1] == pytest.approx(333 / 2048)
        f3 = pt.minus_3db_frequency(f, p, smooth_bins=51)
        assert 0.6 * bw < f3 < 1.4 * bw
    fr, _ = pt.amplitude_spectrum(np.ones(8) + np.arange(8), 8.0, frequency_axis="reference")
    assert fr[0] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"fs_hz": 0.0}, "fs_hz"),
        ({"fs_hz": float("nan")}, "fs_hz"),
        ({"n_samples": 300}, "n_samples"),
        ({"padding": -1}, "padding"),
        ({"amplitudes_mm": (0.4, -1.0)}, "amplitudes_mm"),
        ({"amplitudes_mm": ()}, "amplitudes_mm"),
        ({"bandwidths_hz": (200.0,)}, "bandwidths_hz"),
        ({"variant": "matlab"}, "variant"),
        ({"seed": -3}, "seed"),
        ({"derivative": "shifted"}, "derivative"),
    ],
)
def test_bad_waveform_parameters(kwargs, field):
    with pytest.raises(PerturbationInputError, match=field):
        pt.reference_waveforms(**kwargs)


def test_bad_derivative_input():
    with pytest.raises(PerturbationInputError, match="x"):
        pt.spectral_derivative([1.0, np.nan, 2.0], 333.0)
    with pytest.raises(PerturbationInputError, match="fs_hz"):
        pt.spectral_derivative([1.0, 2.0, 3.0], -1.0)


def test_plot_waveforms(ws, tmp_path):
    fig = pt.plot_waveforms(ws)
    assert len(fig.axes) == 2
    fig.savefig(tmp_path / "w.png")
    assert (tmp_path / "w.png").stat().st_size > 1000
