"""A small synthetic, schema-correct Kirsch 1994 study directory (the numbers are fake: a
spring-damper plus noise; only the file layout is the study's). Used by the report tests."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd

from reports.summary import TRIAL_COLUMNS

FS_HZ = 333.0
N = 2048
AMPS_MM = (0.4, 0.8, 1.6)
BWS_HZ = (15.0, 35.0, 90.0)
FORCES_N = (2.5, 6.5, 10.5)
#: model -> tendon -> (K/F [1/mm], B/F [s/mm], vaf)
TRUTH = {
    "vexat": {"elastic": (0.30, 0.0050, 0.90), "rigid": (0.31, 0.0045, 0.95)},
    "hill": {"elastic": (0.80, 0.0150, 0.60), "rigid": (0.02, 0.0150, 0.88)},
}


def _waveform(amp_mm: float, bw_hz: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.signal import butter, lfilter

    rng = np.random.default_rng(0)
    base = np.zeros(N)
    base[200 : N - 201] = rng.standard_normal(N - 401)
    b, a = butter(2, bw_hz / (0.5 * FS_HZ))
    x = lfilter(b, a, base)
    x *= amp_mm / 1000.0 / x.max()
    xdot = np.gradient(x, 1.0 / FS_HZ)
    return x, xdot


def _trial_id(*parts: object) -> str:
    return hashlib.sha1("|".join(map(str, parts)).encode()).hexdigest()[:12]


def _write_trace(path: Path, x: np.ndarray, xdot: np.ndarray, k: float, b: float, f: float, bw):
    time_s = np.arange(N) / FS_HZ
    rng = np.random.default_rng(1)
    force = f + k * x + b * xdot + 0.01 * rng.standard_normal(N)
    freq = np.arange(257) * FS_HZ / 512
    h = k + 1j * 2 * np.pi * freq * b
    hi = int(np.flatnonzero(freq <= bw + 1.0)[-1])
    np.savez(
        path,
        time_s=time_s, length_change_m=x, velocity_m_per_s=xdot, force_N=force,
        force_fit_N=k * x + b * xdot + force[-1], freq_hz=freq, gain_N_per_m=np.abs(h),
        phase_rad=np.angle(h), coherence_sq=np.full(257, 0.9), band_index=np.array([5, hi]),
    )  # fmt: skip


def make_study(root: Path, with_fig3: bool = True, with_waveforms: bool = True) -> Path:
    """Write a synthetic study directory under ``root`` and return it."""
    study = root / "study"
    (study / "traces").mkdir(parents=True)
    rows = []
    waves = {}
    for amp in AMPS_MM:
        for bw in BWS_HZ:
            waves[(amp, bw)] = _waveform(amp, bw)
    plan = [("fig12", amp, bw, f) for f in FORCES_N for amp in AMPS_MM for bw in BWS_HZ] + (
        [("fig3", 1.6, bw, 5.0) for bw in (15.0, 90.0)] if with_fig3 else []
    )
    for tendon in ("elastic", "rigid"):
        for model in ("vexat", "hill"):
            kf, bf, vaf = TRUTH[model][tendon]
            for fit, amp, bw, force in plan:
                tid = _trial_id(model, tendon, fit, amp, bw, force)
                f_end = force * 1.02
                k = kf * f_end * 1000.0 * (1 + 0.05 * (force - 6.5) / 4)
                b = bf * f_end * 1000.0
                # one failed trial, one no-band trial, Hill ET 90 Hz band starting at 7 Hz
                status, error = "ok", ""
                if (model, tendon, fit, amp, bw, force) == (
                    "vexat",
                    "elastic",
                    "fig12",
                    0.4,
                    15.0,
                    2.5,
                ):
                    status, error = "failed", "ODE solver: step size too small"
                if (model, tendon, fit, amp, bw, force) == (
                    "hill",
                    "rigid",
                    "fig12",
                    1.6,
                    35.0,
                    10.5,
                ):
                    status, error = "no-band", "no bin with coherence^2 >= 0.67"
                band_lo = 7.15 if (model, tendon, bw) == ("hill", "elastic", 90.0) else 3.252
                band_hi = (
                    float(np.arange(257)[np.arange(257) * FS_HZ / 512 <= bw + 1][-1]) * FS_HZ / 512
                )
                ok = status == "ok"
                rows.append(
                    {
                        "trial_id": tid, "model": model, "tendon": tendon, "fit": fit,
                        "amplitude_mm": amp, "bandwidth_hz": bw, "target_force_N": force,
                        "nominal_force_N": f_end, "activation": 0.1 * force,
                        "stiffness_N_per_m": k if ok else np.nan,
                        "damping_Ns_per_m": b if ok else np.nan,
                        "vaf": vaf - 0.01 * amp if ok else np.nan,
                        "band_lo_hz": band_lo if ok else np.nan,
                        "band_hi_hz": band_hi if ok else np.nan,
                        "status": status, "error": error, "wall_s": 1.5 + 0.1 * force,
                    }
                )  # fmt: skip
                if ok:
                    x, xdot = waves[(amp, bw)]
                    _write_trace(study / "traces" / f"{tid}.npz", x, xdot, k, b, f_end, bw)
    trials = pd.DataFrame(rows, columns=list(TRIAL_COLUMNS))
    trials.to_csv(study / "trials.csv", index=False)
    if with_waveforms:
        cols = {"time_s": np.arange(N) * (N / FS_HZ) / (N - 1)}
        for (amp, bw), (x, xdot) in waves.items():
            cols[f"length_{amp:g}mm_{bw:g}hz_m"] = x
            cols[f"velocity_{amp:g}mm_{bw:g}hz_m_per_s"] = xdot
        pd.DataFrame(cols).to_csv(study / "waveforms.csv", index=False)
    ok = int((trials["status"] == "ok").sum())
    manifest = {
        "command": "vexatlab study kirsch1994 --out study",
        "options": {"jobs": 2, "quick": False, "variant": "reference"},
        "variant": "reference", "seed": 0, "presets": {"vexat": "cat-soleus-fig12"},
        "versions": {"vexatlab": "0.1.0", "numpy": np.__version__},
        "counts": {"total": len(trials), "ok": ok, "failed": len(trials) - ok, "cached": 0},
        "wall_s": 123.4, "started_utc": "2026-12-14T18:00:00Z",
        "finished_utc": "2026-12-14T18:02:03Z",
    }  # fmt: skip
    (study / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return study
