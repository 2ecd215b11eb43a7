"""Accuracy measurements of the issue-15 additions to ``sysid`` (never asserted in the tests).

Run::

    python benchmarks/sysid_accuracy.py band        # default band: K, B errors over noise draws
    python benchmarks/sysid_accuracy.py coverage    # 95 % interval coverage, 200 draws
    python benchmarks/sysid_accuracy.py irf STUDY   # IRF vs Welch K, B on a study's traces
                                                    # (STUDY: vexatlab study kirsch1994 --out)
    python benchmarks/sysid_accuracy.py user        # issue 24: the user path's interval
                                                    # coverage and nominal standard errors
    python benchmarks/sysid_accuracy.py irf-coverage  # pointwise coverage of the IRF bounds
    python benchmarks/sysid_accuracy.py sweep       # jackknife on a swept sine
    python benchmarks/sysid_accuracy.py mass-grid   # wrong mass fits, old vs new defaults

The issue-24 measurements use the closed-form recordings of ``tests/_sysid_truth.py``
(``y = K x + B xdot (+ M xddot)`` built bin by bin in the frequency domain). "old" is what
`vexatlab sysid` ran before issue 24 (``sysid.analyse``'s reference defaults: no detrending,
the reference objective, every band bin, y[99] subtracted), "new" its defaults now
(``sysid.analyse_recording``).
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests._sysid_truth import butterworth_input, record  # noqa: E402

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


def _old(r: dict, model: str = "spring-damper", intervals: bool = True):
    """`vexatlab sysid`'s analysis before issue 24."""
    return sysid.analyse(r["x_m"], r["y_N"], r["xdot_m_per_s"], 1000.0, None, model=model,
                         intervals=intervals)  # fmt: skip


def _new(r: dict, model: str = "spring-damper", intervals: bool = True):
    """`vexatlab sysid`'s analysis now."""
    return sysid.analyse_recording(r["x_m"], r["y_N"], 1000.0, model=model, intervals=intervals)


def user(n_draws: int = 100) -> None:
    """Coverage of the true K, B by the 95 % jackknife interval and by +-1.96 nominal standard
    errors, old and new defaults; K 3000 N/m, B 20 N s/m, 1 mm rms Butterworth-2 input
    (cut-off 15 / 40 Hz), 8192 samples at 1 kHz, 20 % white output noise."""
    for cutoff in (15.0, 40.0):
        for name, run in (("old", _old), ("new", _new)):
            ci, nom, est = [], [], []
            for seed in range(n_draws):
                r = record(K_U, B_U, cutoff_hz=cutoff, noise_rel=0.2, seed=seed)
                a = run(r)
                f = a.fit
                p = np.array([f.stiffness_N_per_m, f.damping_Ns_per_m])
                se = np.array([f.stiffness_stderr_N_per_m, f.damping_stderr_Ns_per_m])
                nom.append(np.abs(p - [K_U, B_U]) <= 1.96 * se)
                est.append(p)
                if a.intervals is not None:
                    (k0, k1), (b0, b1) = (
                        a.intervals.stiffness_ci_N_per_m,
                        a.intervals.damping_ci_Ns_per_m,
                    )
                    ci.append((k0 <= K_U <= k1, b0 <= B_U <= b1))
            e = np.asarray(est)
            print(
                f"{name} {cutoff:4.0f} Hz: jackknife coverage K {100 * np.mean(ci, 0)[0]:.1f} %, "
                f"B {100 * np.mean(ci, 0)[1]:.1f} % ({len(ci)} intervals); nominal +-1.96 se K "
                f"{100 * np.mean(nom, 0)[0]:.1f} %, B {100 * np.mean(nom, 0)[1]:.1f} %; bias K "
                f"{100 * (e[:, 0].mean() / K_U - 1):+.2f} %, "
                f"B {100 * (e[:, 1].mean() / B_U - 1):+.2f} %"
            )


def irf_coverage(n_draws: int = 40) -> None:
    """Fraction of lags whose true IRF lies inside the 95 % bounds (automatic MDL order and the
    full order): a known FIR system (a damped 25 Hz oscillation over 30 ms) driven by
    Butterworth-2 noise (cut-off 60 / 150 Hz) at 1 kHz, 10 % white output noise, 8192 samples,
    lags +-50 ms."""
    fs, n = 1000.0, 8192
    lag = np.arange(-50, 51)
    h = np.where(
        lag >= 0, np.exp(-np.clip(lag, 0, None) / 8.0) * np.cos(2 * np.pi * 25 * lag / fs), 0.0
    )
    h = h * 1000.0  # N/(m s)
    for cutoff in (60.0, 150.0):
        for order in (None, "full"):
            cov = []
            for seed in range(n_draws):
                X, f = butterworth_input(n, fs, cutoff, 1e-3, seed=seed)
                x = np.fft.irfft(X, n)
                y = np.convolve(x, h)[50 : 50 + n] / fs  # y(t) = dt sum h(tau) x(t - tau)
                y = y + 0.1 * np.std(y) * np.random.default_rng(seed + 999).standard_normal(n)
                r = sysid.impulse_response(x, y, fs, lags=50, order=101 if order else None)
                cov.append(np.mean((r.lower <= h) & (h <= r.upper)))
            print(f"cut-off {cutoff:5.0f} Hz, order {order or 'MDL'}: pointwise coverage "
                  f"{np.mean(cov):.3f} (draws {np.min(cov):.2f}-{np.max(cov):.2f})")  # fmt: skip


def sweep(n_draws: int = 40) -> None:
    """A 2-60 Hz linear sweep (1 mm, 8192 samples at 1 kHz), 5 % output noise: the realised
    scatter of K over noise draws against the jackknife's half-width (old: reference
    objective; new: withheld when the input is not stationary)."""
    fs, n = 1000.0, 8192
    t = np.arange(n) / fs
    ph = 2 * np.pi * (2.0 * t + 58.0 * t**2 / (2 * t[-1]))
    x = 1e-3 * np.sin(ph)
    v = 1e-3 * np.cos(ph) * 2 * np.pi * (2.0 + 58.0 * t / t[-1])
    y0 = K_U * x + B_U * v
    for name in ("old", "new"):
        ks, half, withheld = [], [], 0
        for seed in range(n_draws):
            y = y0 + 0.05 * np.std(y0) * np.random.default_rng(seed).standard_normal(n)
            r = {"x_m": x, "y_N": y, "xdot_m_per_s": v}
            a = _old(r) if name == "old" else _new(r)
            ks.append(a.fit.stiffness_N_per_m)
            if a.intervals is None:
                withheld += 1
            else:
                lo, hi = a.intervals.stiffness_ci_N_per_m
                half.append((hi - lo) / 2)
        hw = f"median half-width {100 * np.median(half) / K_U:.1f} % of K" if half else "none"
        print(f"{name}: K scatter (sd) {100 * np.std(ks) / K_U:.2f} % of K, bias "
              f"{100 * (np.mean(ks) / K_U - 1):+.2f} %; interval {hw}; withheld "
              f"{withheld} of {n_draws}")  # fmt: skip


def mass_grid(n_seeds: int = 5) -> None:
    """18 systems (K 200 / 1000 / 5000 N/m, B 2 / 20 N s/m, M 0.01 / 0.05 / 0.1 kg... see
    below), noise-free and 5 % noise, Butterworth-2 inputs to 60 / 150 Hz, 4096 samples at
    1 kHz, the spring-damper-mass model: fits with K, B or M more than 10 % off, and how many
    of them came with a warning or without an interval."""
    systems = [(k, b, m) for k in (200.0, 1000.0, 5000.0) for b in (2.0, 20.0)
               for m in (0.01, 0.05, 0.1)]  # fmt: skip
    for name in ("old", "new"):
        n = wrong = silent = failed = 0
        for K0, B0, M0 in systems:
            for cutoff in (60.0, 150.0):
                for seed in range(n_seeds):
                    for noise in (0.0, 0.05):
                        r = record(K0, B0, M0, n=4096, cutoff_hz=cutoff, noise_rel=noise,
                                   seed=seed)  # fmt: skip
                        n += 1
                        try:
                            a = (_old if name == "old" else _new)(r, "spring-damper-mass")
                        except np.linalg.LinAlgError:
                            failed += 1
                            continue
                        f = a.fit
                        if f is None:
                            continue
                        err = np.abs(np.array([f.stiffness_N_per_m / K0, f.damping_Ns_per_m / B0,
                                               f.mass_kg / M0]) - 1)  # fmt: skip
                        if np.any(err > 0.1):
                            wrong += 1
                            silent += not a.warnings
        print(f"{name}: {n} fits, {wrong} with K, B or M > 10 % off ({silent} silent), "
              f"{failed} stopped by LinAlgError")  # fmt: skip


K_U, B_U = 3000.0, 20.0


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "band"
    if what == "band":
        band()
    elif what == "coverage":
        coverage()
    elif what == "irf":
        irf(sys.argv[2])
    elif what in ("user", "irf-coverage", "sweep", "mass-grid"):
        {"user": user, "irf-coverage": irf_coverage, "sweep": sweep, "mass-grid": mass_grid}[what]()
    else:
        raise SystemExit(
            f"unknown measurement {what!r}: band, coverage, irf STUDY, user, irf-coverage, "
            "sweep or mass-grid"
        )
