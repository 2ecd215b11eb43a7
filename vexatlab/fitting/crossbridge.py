"""Crossbridge (XE) stiffness k̃_o^X and damping β̃_o^X from Kirsch et al. (1994)
(spec experiments.md (e) step 4, model.md §5.4; reference ``updateVexatCrossBridgeParameters``).

1. Target musculotendon impedance at 5 N:

   * Fig. 12 variant: first-order least-squares lines K(F), B(F) through the *soleus* series of
     Kirsch Fig. 12 (±0.8 mm, 35 Hz), evaluated at 5 N (2.475 N/mm, 0.0198 N·s/mm);
   * Fig. 3 variant: a spring-damper H(ω) = k + iωβ fitted to the 1.6 mm / 90 Hz gain and phase,
     linearly interpolated at 4, 5, …, 90 Hz. As in the reference, the residual handed to the
     Levenberg–Marquardt solver is, per frequency, r_i = [((|H_i| − G_i)/G_end)² +
     ((∠H_i − φ_i)/φ_end)²]/N, which the solver squares again: the objective is the quartic
     Σ r_i², not the plain sum of squared errors (two passes with rescaling, as the reference).
2. Operating point: the path with the fibre at ℓ_o under passive tension alone (the Kirsch
   protocol); the activation that makes the initialised tendon force 5 N, found here with a
   bracketed root find on the equilibrium initial state (the reference: a 10-step ±Δ search
   with a 10-iteration initialiser), active titin damping off (initialisation mode).
3. Remove the series tendon (elastic tendon only), treating stiffness and damping as separate
   series springs and dampers: k_fAT = (1/k_mt − 1/k_T)⁻¹, d_fAT = (1/d_mt − 1/d_T)⁻¹, with the
   model's k_T = f_o f^T'/ℓ_s^T and d_T = f_o (U k̂^T + β^ε)/ℓ_s^T.
4. Rotate into the fibre: k_f = (k_fAT cos α + f_f sin α ∂α/∂ℓ)/cos α with f_f = f_T/cos α;
   d_f = d_fAT cos α / (cos α − ℓ sin α ∂α/∂ℓ).
5. Subtract the parallel elements: k_x = k_f − (k_2 + k_ECM), d_x = d_f − d_ECM (titin damping 0).
6. Normalise per half sarcomere: k̃_o^X = 2 k_x/(a f^L)/(f_o/ℓ_o), β̃_o^X likewise.

References
----------
Kirsch R. F., Boskov D., Rymer W. Z. (1994) Muscle stiffness during transient and continuous
movements of cat muscle: perturbation characteristics and physiological relevance. IEEE Trans.
Biomed. Eng. 41:758–770.
Millard M., Franklin D. W., Herzog W. (2023) eLife 12:RP88344, Appendix B.4.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, least_squares

from vexatlab.provenance import file_record
from vexatlab.refdata import (
    ReferenceDataError,
    read_format_a,
    reference_data_root,
    reference_file,
)

__all__ = [
    "EXPECTED",
    "FILES",
    "CrossbridgeFit",
    "crossbridge_from_impedance",
    "fig3_spring_damper",
    "fig12_targets",
    "fit_crossbridge",
    "plot_crossbridge",
    "prefit_parameters",
]

FILES = {
    "fig12_stiffness": "kirsch1994/fig_KirschBoskovRymer1994_Fig12_K.csv",
    "fig12_damping": "kirsch1994/fig_KirschBoskovRymer1994_Fig12_D.csv",
    "fig3_gain": "kirsch1994/fig_KirschBoskovRymer1994_Fig3_gain.csv",
    "fig3_phase": "kirsch1994/fig_KirschBoskovRymer1994_Fig3_phase.csv",
}
#: Nominal tension of the fit, [N] (Kirsch Fig. 3 caption).
NOMINAL_FORCE_N = 5.0
#: Published values (paper Table 1 / spec model.md §5.2): (tendon, figure) -> (k̃x, β̃x).
EXPECTED = {
    ("elastic", "fig12"): (49.11, 0.3466),
    ("rigid", "fig12"): (41.80, 0.3382),
    ("elastic", "fig3"): (74.5, 0.155),
    ("rigid", "fig3"): (59.1, 0.153),
}


def fig12_targets(
    stiffness: np.ndarray, damping: np.ndarray, force_N: float = NOMINAL_FORCE_N
) -> tuple[float, float, dict]:
    """k_mt [N/m], d_mt [N·s/m] at ``force_N`` from lines through the Fig. 12 soleus data."""
    pk = np.polyfit(stiffness[:, 0], stiffness[:, 1], 1)
    pd = np.polyfit(damping[:, 0], damping[:, 1], 1)
    k = float(np.polyval(pk, force_N)) * 1000.0
    d = float(np.polyval(pd, force_N)) * 1000.0
    return k, d, {"stiffness_line_N_per_mm": pk.tolist(), "damping_line_Ns_per_mm": pd.tolist()}


def _sorted(series: np.ndarray) -> np.ndarray:
    return series[np.argsort(series[:, 0], kind="stable")]


def fig3_spring_damper(
    gain: np.ndarray, phase: np.ndarray, freqs_Hz: np.ndarray | None = None
) -> tuple[float, float, dict]:
    """Spring-damper (k [N/m], β [N·s/m]) fitted to one Kirsch Fig. 3 gain/phase series.

    The reference's least-squares problem (spec experiments.md (e) step 4): the residual vector
    has one entry per frequency, r_i = [((|H_i| − G_i)/G_end)² + ((∠H_i − φ_i)/φ_end)²]/N with
    H = k + iωβ, and ``lsqnonlin`` (Levenberg–Marquardt) minimises Σ r_i² — a quartic in the
    normalised errors, whose minimiser differs from that of Σ r_i (the mean squared error)
    because it weights the large-error bins more. It starts from (3000 N/m, 10 N·s/m) scaled to
    (1, 1), then again from the first solution rescaled to (1, 1). Solved to convergence
    (MINPACK LM); an emulation of MATLAB's default stopping rules (FunctionTolerance and
    StepTolerance 1e-6, λ₀ = 0.01) stops within 0.003 % of the same point.
    """
    f = np.arange(4.0, 91.0, 1.0) if freqs_Hz is None else np.asarray(freqs_Hz, float)
    g_s, p_s = _sorted(gain), _sorted(phase)
    for name, s in (("gain", g_s), ("phase", p_s)):
        if f[0] < s[0, 0] or f[-1] > s[-1, 0]:
            raise ValueError(
                f"Kirsch Fig. 3 {name}: frequencies [{f[0]}, {f[-1]}] Hz are outside the "
                f"digitised range [{s[0, 0]}, {s[-1, 0]}] Hz"
            )
    w = 2.0 * np.pi * f
    G = np.interp(f, g_s[:, 0], g_s[:, 1]) * 1000.0
    P = np.radians(np.interp(f, p_s[:, 0], p_s[:, 1]))
    n = len(f)

    def resid(x: np.ndarray, scale: np.ndarray) -> np.ndarray:
        k, b = x * scale
        h = k + 1j * w * b
        return (((np.abs(h) - G) / G[-1]) ** 2 + ((np.angle(h) - P) / P[-1]) ** 2) / n

    scale = np.array([3000.0, 10.0])
    passes = []
    for _ in range(2):
        sol = least_squares(
            resid,
            np.ones(2),
            args=(scale,),
            method="lm",
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
            max_nfev=20000,
        )
        kd = sol.x * scale
        passes.append(
            {
                "k_N_per_m": float(kd[0]),
                "d_Ns_per_m": float(kd[1]),
                "objective": float(np.sum(sol.fun**2)),
                "mean_squared_error": float(np.sum(sol.fun)),
                "nfev": int(sol.nfev),
            }
        )
        scale = np.maximum(np.abs(kd), 1.0)
    return (
        float(kd[0]),
        float(kd[1]),
        {
            "frequencies_Hz": [f[0], f[-1], len(f)],
            "objective": "sum_i r_i^2, r_i = (((|H|-G)/G_end)^2 + ((angle H-phi)/phi_end)^2)/N",
            "passes": passes,
        },
    )


def prefit_parameters(tendon: str = "elastic"):
    """The reference's pre-fit set: ``defaultFelineSoleus`` (XE 47.9 / 0.35) with calibrated
    curves, i.e. the Hill preset's numbers in the VEXAT model."""
    from vexatlab.presets import cat_soleus

    base = cat_soleus(tendon=tendon, model="hill")
    return dataclasses.replace(base, model="vexat", use_calibrated_curves=True)


@dataclass(frozen=True)
class CrossbridgeFit:
    """Result of :func:`fit_crossbridge` / :func:`crossbridge_from_impedance`."""

    crossbridge_stiffness_norm: float
    crossbridge_damping_norm: float
    tendon: str
    figure: str
    target_stiffness_N_per_m: float
    target_damping_Ns_per_m: float
    operating_point: dict
    target_fit: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict, repr=False)
    files: list[dict] = field(default_factory=list)

    def parameter_updates(self) -> dict[str, float]:
        return {
            "crossbridge_stiffness_norm": self.crossbridge_stiffness_norm,
            "crossbridge_damping_norm": self.crossbridge_damping_norm,
        }

    def to_dict(self) -> dict:
        return {
            "crossbridge_stiffness_norm": self.crossbridge_stiffness_norm,
            "crossbridge_damping_norm": self.crossbridge_damping_norm,
            "tendon": self.tendon,
            "figure": self.figure,
            "target_stiffness_N_per_m": self.target_stiffness_N_per_m,
            "target_damping_Ns_per_m": self.target_damping_Ns_per_m,
            "target_fit": self.target_fit,
            "operating_point": self.operating_point,
        }


def _operating_state(params, force_N: float):
    """Path length, activation, initial state and model outputs with f_T = ``force_N``."""
    from vexatlab.models.initialisation import vexat_initial_state
    from vexatlab.models.vexat import build_vexat_system, vexat_derivative
    from vexatlab.simulate import kirsch_activation, kirsch_operating_point

    sysm = build_vexat_system(params, initialization=True)
    lp = kirsch_operating_point(params)
    a_hill = kirsch_activation(params, lp, force_N)

    def state(a: float):
        x = vexat_initial_state(params, a, lp, 0.0, system=sysm)
        _, out = vexat_derivative(params, x, a, lp, 0.0, system=sysm)
        return x, out

    def err(a: float) -> float:
        return state(a)[1]["tendon_force_N"] - force_N

    lo, hi = max(a_hill - 0.1, 1e-4), min(a_hill + 0.1, 1.0)
    k = 0
    while err(lo) > 0 and lo > 1e-4 and k < 20:
        lo, k = max(lo - 0.1, 1e-4), k + 1
    while err(hi) < 0 and hi < 1.0 and k < 40:
        hi, k = min(hi + 0.1, 1.0), k + 1
    if err(lo) * err(hi) > 0:
        raise ValueError(
            f"no activation in [{lo:.4g}, {hi:.4g}] gives a tendon force of {force_N} N at the "
            "Kirsch operating point"
        )
    a = brentq(err, lo, hi, xtol=1e-14, rtol=1e-13, maxiter=200)
    x, out = state(a)
    return lp, a, x, out


def crossbridge_from_impedance(
    params,
    stiffness_N_per_m: float,
    damping_Ns_per_m: float,
    force_N: float = NOMINAL_FORCE_N,
) -> tuple[float, float, dict]:
    """k̃_o^X, β̃_o^X that give the musculotendon ``params`` the target impedance at ``force_N``.

    Returns
    -------
    (k̃x, β̃x, operating_point)
        Normalised per half sarcomere: [f_o^M/ℓ_o] and [f_o^M/(ℓ_o/s)].
    """
    for name, v in (
        ("stiffness_N_per_m", stiffness_N_per_m),
        ("damping_Ns_per_m", damping_Ns_per_m),
    ):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} is outside the allowed range (0, inf)")
    arch, sar, cv = params.architecture, params.sarcomere, params.curves
    lo, fiso = arch.optimal_fiber_length_m, arch.max_isometric_force_N
    lp, a, x, out = _operating_state(params, force_N)
    elastic = params.tendon == "elastic"
    lce = out["fiber_length_m"]
    alpha = out["pennation_angle_rad"]
    cos_a, sin_a = math.cos(alpha), math.sin(alpha)
    dalpha = -sin_a / (cos_a * lce) if sin_a != 0.0 else 0.0
    kt, dt = out["tendon_stiffness_N_per_m"], out["tendon_damping_Ns_per_m"]
    if elastic:
        if not (kt > stiffness_N_per_m and dt > damping_Ns_per_m):
            raise ValueError(
                f"the tendon (k_T = {kt:.6g} N/m, d_T = {dt:.6g} N·s/m) must be stiffer and "
                f"more damped than the target ({stiffness_N_per_m:.6g} N/m, "
                f"{damping_Ns_per_m:.6g} N·s/m)"
            )
        kfat = 1.0 / (1.0 / stiffness_N_per_m - 1.0 / kt)
        dfat = 1.0 / (1.0 / damping_Ns_per_m - 1.0 / dt)
    else:
        kfat, dfat = stiffness_N_per_m, damping_Ns_per_m
    ff = out["tendon_force_N"] / cos_a
    kf = (kfat * cos_a + ff * sin_a * dalpha) / cos_a
    df = dfat * cos_a / (cos_a - lce * sin_a * dalpha)
    # parallel elements at the operating state (fibre level: half-sarcomere values x 0.5)
    l1h = x[3] if elastic else x[2]
    l2hn = (0.5 * lce - (l1h + sar.titin_fixed_length_norm * lo)) / lo
    k2 = 0.5 * fiso * sar.scale_titin_distal * cv["titin_distal"](l2hn, der=1) / lo
    lcehn = 0.5 * lce / lo
    k_ecm = 0.5 * fiso * sar.scale_ecm * cv["ecm_half"](lcehn, der=1) / lo
    f_ecm = sar.scale_ecm * cv["ecm_half"](lcehn)
    d_ecm = 0.5 * fiso * (sar.ecm_damping_norm * f_ecm + arch.numerical_damping) / lo
    kx = kf - (k2 + k_ecm)
    dx = df - d_ecm
    if not (kx > 0 and dx > 0):
        raise ValueError(
            f"the ECM and titin (k = {k2 + k_ecm:.6g} N/m, d = {d_ecm:.6g} N·s/m) exceed the "
            f"target fibre impedance ({kf:.6g} N/m, {df:.6g} N·s/m)"
        )
    afl = a * out["active_force_length_multiplier"]
    scale = fiso / lo
    k_norm = 2.0 * kx / afl / scale
    d_norm = 2.0 * dx / afl / scale
    op = {
        "path_length_m": lp,
        "activation": a,
        "state": list(map(float, x)),
        "tendon_force_N": out["tendon_force_N"],
        "fiber_length_m": lce,
        "pennation_angle_rad": alpha,
        "active_force_length_multiplier": out["active_force_length_multiplier"],
        "tendon_stiffness_N_per_m": kt if elastic else None,
        "tendon_damping_Ns_per_m": dt if elastic else None,
        "fiber_stiffness_along_tendon_N_per_m": kfat,
        "fiber_damping_along_tendon_Ns_per_m": dfat,
        "fiber_stiffness_N_per_m": kf,
        "fiber_damping_Ns_per_m": df,
        "titin_distal_stiffness_N_per_m": k2,
        "ecm_stiffness_N_per_m": k_ecm,
        "ecm_damping_Ns_per_m": d_ecm,
        "crossbridge_stiffness_N_per_m": kx,
        "crossbridge_damping_Ns_per_m": dx,
    }
    return float(k_norm), float(d_norm), op


def fit_crossbridge(
    reference_data: str | Path | None = None,
    tendon: str = "elastic",
    figure: str = "fig12",
    params=None,
    force_N: float = NOMINAL_FORCE_N,
) -> CrossbridgeFit:
    """Fit k̃_o^X and β̃_o^X to Kirsch Fig. 12 (default) or Fig. 3 at 5 N.

    Parameters
    ----------
    reference_data : path-like, optional
        Reference-data folder (default: the bundled data).
    tendon : {"elastic", "rigid"}
    figure : {"fig12", "fig3"}
    params : MuscleParameters, optional
        The model the impedance is matched with; default :func:`prefit_parameters` (the
        reference's ``defaultFelineSoleus``). Its ``tendon`` must equal ``tendon``.
    """
    if figure not in ("fig12", "fig3"):
        raise ValueError(f"figure = {figure!r}; allowed values: fig12, fig3")
    if tendon not in ("elastic", "rigid"):
        raise ValueError(f"tendon = {tendon!r}; allowed values: elastic, rigid")
    root = reference_data_root(reference_data)
    p = prefit_parameters(tendon) if params is None else params
    if p.tendon != tendon:
        p = dataclasses.replace(p, tendon=tendon)
    if figure == "fig12":
        paths = [
            reference_file(root, FILES["fig12_stiffness"]),
            reference_file(root, FILES["fig12_damping"]),
        ]
        ks, ds = (read_format_a(q) for q in paths)
        for q, blocks in zip(paths, (ks, ds), strict=True):
            if "Curve1" not in blocks:
                raise ReferenceDataError(f"{q}: no soleus series 'Curve1' (Kirsch Fig. 12)")
        k_mt, d_mt, info = fig12_targets(ks["Curve1"], ds["Curve1"], force_N)
        data = {"stiffness": ks["Curve1"], "damping": ds["Curve1"]}
    else:
        paths = [
            reference_file(root, FILES["fig3_gain"]),
            reference_file(root, FILES["fig3_phase"]),
        ]
        gs, ps = (read_format_a(q) for q in paths)
        for q, blocks in zip(paths, (gs, ps), strict=True):
            if "Curve1" not in blocks:
                raise ReferenceDataError(f"{q}: no 1.6 mm / 90 Hz series 'Curve1' (Kirsch Fig. 3)")
        k_mt, d_mt, info = fig3_spring_damper(gs["Curve1"], ps["Curve1"])
        data = {"gain": gs["Curve1"], "phase": ps["Curve1"]}
    kx, bx, op = crossbridge_from_impedance(p, k_mt, d_mt, force_N)
    return CrossbridgeFit(
        crossbridge_stiffness_norm=kx,
        crossbridge_damping_norm=bx,
        tendon=tendon,
        figure=figure,
        target_stiffness_N_per_m=k_mt,
        target_damping_Ns_per_m=d_mt,
        operating_point=op,
        target_fit=info,
        data=data,
        files=[file_record(q, root) for q in paths],
    )


def plot_crossbridge(fit: CrossbridgeFit):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.8))
    if fit.figure == "fig12":
        for ax, key, line, target, unit in (
            (
                axes[0],
                "stiffness",
                fit.target_fit["stiffness_line_N_per_mm"],
                fit.target_stiffness_N_per_m / 1000.0,
                "K (N/mm)",
            ),
            (
                axes[1],
                "damping",
                fit.target_fit["damping_line_Ns_per_mm"],
                fit.target_damping_Ns_per_m / 1000.0,
                "B (N·s/mm)",
            ),
        ):
            d = fit.data[key]
            ax.plot(d[:, 0], d[:, 1], "o", ms=3, label="Kirsch 1994 Fig. 12 soleus")
            f = np.linspace(0, max(d[:, 0].max(), 6), 20)
            ax.plot(f, np.polyval(line, f), "-", label="line fit")
            ax.plot([NOMINAL_FORCE_N], [target], "kx", ms=8, label=f"5 N: {target:.4g}")
            ax.set_xlabel("tension (N)")
            ax.set_ylabel(unit)
            ax.legend(frameon=False, fontsize=7)
    else:
        g, ph = _sorted(fit.data["gain"]), _sorted(fit.data["phase"])
        f = np.linspace(1, 100, 200)
        h = fit.target_stiffness_N_per_m + 1j * 2 * np.pi * f * fit.target_damping_Ns_per_m
        axes[0].plot(g[:, 0], g[:, 1], "o", ms=3, label="Kirsch Fig. 3 (1.6 mm, 90 Hz)")
        axes[0].plot(f, np.abs(h) / 1000.0, "-", label="k + iωβ fit")
        axes[0].set_ylabel("gain (N/mm)")
        axes[1].plot(ph[:, 0], ph[:, 1], "o", ms=3)
        axes[1].plot(f, np.degrees(np.angle(h)), "-")
        axes[1].set_ylabel("phase (deg)")
        for ax in axes:
            ax.set_xlabel("frequency (Hz)")
        axes[0].legend(frameon=False, fontsize=7)
    fig.suptitle(
        f"XE fit ({fit.tendon} tendon, Kirsch {fit.figure}): k̃x = "
        f"{fit.crossbridge_stiffness_norm:.4g}, β̃x = {fit.crossbridge_damping_norm:.4g}",
        fontsize=9,
    )
    fig.tight_layout()
    return fig
