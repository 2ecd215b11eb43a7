"""Accuracy measurements of the issue-15 additions to ``sysid`` (never asserted in the tests).

Run::

    python benchmarks/sysid_accuracy.py band        # default band: K, B errors over noise draws
    python benchmarks/sysid_accuracy.py coverage    # 95 % interval coverage, 200 draws
    python benchmarks/sysid_accuracy.py irf STUDY   # IRF vs Welch K, B on a study's traces
                                                    # (STUDY: vexatlab study kirsch1994 --out)
"""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
from scipy import signal

import perturbations
import sysid

FS = 333.0
K, B = 3712.0, 13.7


def band(n_draws: int = 40) -> None:
    """Spring-damper of issue 15, perturb waveforms (seed 0), 5 % output noise (rms), noise
    seeds 1..n_draws (seed 0 would replay the waveform's own base vector)."""
    ws = perturbations.reference_waveforms()
    for bw in (15, 35, 90):
        w = ws.get(1.6, bw)
        x, v = w.length_m, w.velocity_m_per_s
        y0 = K * x + B * v
        a0 = sysid.analyse(x, y0, v, FS, None)
        errs = {"default": [], "hi = bandwidth": []}
        for seed in range(1, n_draws + 1):
            y = y0 + 0.05 * np.std(y0) * np.random.default_rng(seed).standard_normal(y0.size)
            for name, hi in (("default", None), ("hi = bandwidth", float(bw))):
                a = sysid.analyse(x, y, v, FS, hi)
                errs[name].append((a.stiffness_N_per_m / K - 1, a.damping_Ns_per_m / B - 1))
        print(
            f"{bw} Hz: no noise K {100 * (a0.stiffness_N_per_m / K - 1):+.3f} %, "
            f"B {100 * (a0.damping_Ns_per_m / B - 1):+.3f} %, band {a0.band.lo_hz:.2f}-"
            f"{a0.band.hi_hz:.2f} Hz"
        )
        for name, e in errs.items():
            e = np.abs(np.asarray(e)) * 100
            print(
                f"   5 % noise, {name}: rms K {np.sqrt((e[:, 0] ** 2).mean()):.2f} %, "
                f"B {np.sqrt((e[:, 1] ** 2).mean()):.2f} %; both within 1 %: "
                f"{np.mean(e.max(axis=1) < 1):.2f} of {n_draws}"
            )


def _draws(n: int, bw: float, seed: int, n_samples: int = 2048, pad: int = 200):
    rng = np.random.default_rng(seed)
    base = rng.standard_normal((n, n_samples))
    base[:, :pad] = 0.0
    base[:, n_samples - pad - 1 :] = 0.0
    x = signal.lfilter(*perturbations.butterworth_lowpass(bw, FS), base, axis=1)
    x *= 1.6e-3 / x.max(axis=1, keepdims=True)
    s = 2j * np.pi * np.fft.rfftfreq(n_samples, 1.0 / FS)
    s[-1] = 0.0
    v = np.fft.irfft(np.fft.rfft(x, axis=1) * s, n=n_samples, axis=1)
    y = K * x + B * v
    y += rng.standard_normal(y.shape) * y.std(axis=1, keepdims=True) / 10.0  # 20 dB
    return x, y


def coverage(n_draws: int = 200) -> None:
    """200 draws of a new input and 20 dB noise; band 4 Hz to the bandwidth."""
    for objective in ("reference", "least-squares"):
        for bw in (15.0, 35.0, 90.0):
            x, y = _draws(n_draws, bw, 12345)
            hit, ana, est, se = [], [], [], []
            for i in range(n_draws):
                frf = sysid.frequency_response(x[i], y[i], FS)
                b = sysid.select_band(frf, 4.0, bw)
                fit = sysid.fit_spring_damper(frf, b, objective=objective)
                ci = sysid.fit_intervals(x[i], y[i], frf, b, fit)
                (k0, k1), (b0, b1) = ci.stiffness_ci_N_per_m, ci.damping_ci_Ns_per_m
                hit.append((k0 <= K <= k1, b0 <= B <= b1))
                p, s_an = fit.params, [fit.stiffness_stderr_N_per_m, fit.damping_stderr_Ns_per_m]
                ana.append(np.abs(p - [K, B]) <= 1.96 * np.asarray(s_an))
                est.append(p)
                se.append(ci.stderr)
            ratio = np.sqrt(np.mean(np.square(se), axis=0)) / np.std(est, axis=0)
            print(
                f"{objective:13s} {bw:4.0f} Hz: jackknife coverage "
                f"K {100 * np.mean(hit, 0)[0]:.1f} %"
                f", B {100 * np.mean(hit, 0)[1]:.1f} %; analytic +-1.96 se K "
                f"{100 * np.mean(ana, 0)[0]:.1f} %, B {100 * np.mean(ana, 0)[1]:.1f} %; "
                f"rms se / realised sd K {ratio[0]:.2f}, B {ratio[1]:.2f}"
            )


def irf(study: str) -> None:
    """K, B of every trial of a Kirsch study from the IRF and the Welch paths, same band."""
    root = Path(study)
    trials = pd.read_csv(root / "trials.csv")
    rows = []
    for _, t in trials.iterrows():
        p = root / "traces" / f"{t.trial_id}.npz"
        if not p.exists() or t.status != "ok":
            continue
        d = np.load(p)
        idx = np.arange(d["band_index"][0], d["band_index"][1] + 1)
        welch = SimpleNamespace(
            freq_hz=d["freq_hz"], H=d["gain_N_per_m"] * np.exp(1j * d["phase_rad"])
        )
        ls = sysid.fit_spring_damper(welch, idx, objective="least-squares")
        r = sysid.impulse_response(
            d["length_change_m"], d["force_N"], FS, band_hz=(t.band_lo_hz, t.band_hi_hz)
        )
        rows.append(
            {
                "model": t.model,
                "amplitude_mm": t.amplitude_mm,
                "bandwidth_hz": t.bandwidth_hz,
                "force_N": t.target_force_N,
                "coherence_sq_min": float(d["coherence_sq"][idx].min()),
                "dK_irf_vs_welch_ls_pct": 100 * (r.stiffness / ls.stiffness_N_per_m - 1),
                "dB_irf_vs_welch_ls_pct": 100 * (r.damping / ls.damping_Ns_per_m - 1),
                "dK_welch_ls_vs_reference_pct": 100
                * (ls.stiffness_N_per_m / t.stiffness_N_per_m - 1),
            }
        )
    df = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        print(df.round(2).to_string())
    for name, sel in (
        ("all", df.coherence_sq_min >= 0),
        ("min coh^2 >= 0.9", df.coherence_sq_min >= 0.9),
    ):
        s = df[sel]
        both = (s.dK_irf_vs_welch_ls_pct.abs() < 2) & (s.dB_irf_vs_welch_ls_pct.abs() < 2)
        print(
            f"{name}: {int(both.sum())} of {len(s)} trials with K and B within 2 %; max |dK| "
            f"{s.dK_irf_vs_welch_ls_pct.abs().max():.2f} %, max |dB| "
            f"{s.dB_irf_vs_welch_ls_pct.abs().max():.2f} %"
        )


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "band"
    if what == "band":
        band()
    elif what == "coverage":
        coverage()
    elif what == "irf":
        irf(sys.argv[2])
    else:
        raise SystemExit(f"unknown measurement {what!r}: band, coverage or irf STUDY")
