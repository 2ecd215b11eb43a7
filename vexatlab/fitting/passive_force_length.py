"""Passive force-length curve f^PE from Herzog & Leonard (2002) (spec (e) step 1, paper Eq. 48).

Data (``getFelineSoleusMusculotendonData``): about ten samples of the passive 0 → 9 mm stretch
F49/L49 of ``dataHerzogLeonard2002Figure6and7A.csv``, from the first sample with L49 > 1 mm to
the force maximum, every ⌊(i_max − i_start)/10⌋ samples. Each musculotendon sample is mapped to
a fibre length and force with the elastic tendon (the reference's older 2019 two-segment f^T,
inverted at F/f_o; see :func:`tendon_force_length_curve_2019`) and the fixed-width
pennation model; 0 mm is the path length with the fibre at the left edge of the plateau,
ℓ_o(1 − L̃_B,half), and the tendon at 1 + e_o^T.

Fit: ``lsqnonlin`` on (x_shift, x_width) of f^PE with k_toe = k_num/x_width, k_num = 2, f_toe = 1,
k_0 = √√eps, curviness 0.75 — here :func:`scipy.optimize.least_squares` (trust-region
reflective, bounded).

References
----------
Herzog W., Leonard T. R. (2002) Force enhancement following stretching of skeletal muscle: a new
mechanism. J. Exp. Biol. 205:1275–1283.
Millard M., Franklin D. W., Herzog W. (2023) eLife 12:RP88344, Eq. 48 and Appendix B.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from vexatlab.provenance import file_record
from vexatlab.refdata import read_format_b, reference_data_root, reference_file

__all__ = [
    "CAT_SOLEUS_ARCHITECTURE",
    "FILES",
    "PassiveForceLengthFit",
    "RigidTendonPassiveFit",
    "fit_passive_force_length",
    "fit_rigid_tendon_passive",
    "herzog_leonard_passive_points",
    "passive_curve",
    "plot_passive_force_length",
]

FILES = {"herzog_leonard_2002_fig6_7a": "herzog-leonard2002/dataHerzogLeonard2002Figure6and7A.csv"}

#: Cat soleus architecture used to map the musculotendon data (spec model.md §5.1).
CAT_SOLEUS_ARCHITECTURE = {
    "max_isometric_force_N": 21.4981342564,
    "optimal_fiber_length_m": 0.027 / 0.63,
    "pennation_angle_rad": math.radians(7.0),
    "tendon_slack_length_m": 0.027 * (0.027 / 0.63) / 0.038,
    "tendon_strain_at_one_norm_force": 1.375 / 30.0,
    "myosin_bare_half_length_norm": 0.0425 / 2.425,
}

SMALL_NONZERO = float(np.sqrt(np.sqrt(np.finfo(float).eps)))
K_LOW = 0.2
K_NUM = 2.0
CURVINESS = 0.75


def passive_curve(length_zero_norm: float, width_norm: float, k_num: float = K_NUM):
    """f^PE with slack ``length_zero_norm``, toe at slack + width, k_toe = k_num/width."""
    from vexatlab.curves.passive_curves import PassiveCurveSettings, fiber_force_length_curve

    s = PassiveCurveSettings(
        length_zero_norm=length_zero_norm,
        length_toe_norm=length_zero_norm + width_norm,
        force_toe_norm=1.0,
        k_zero=SMALL_NONZERO,
        k_low=K_LOW,
        k_toe=k_num / width_norm,
        curviness=CURVINESS,
    )
    return fiber_force_length_curve(s), s


def tendon_force_length_curve_2019(
    strain_at_one_norm_force: float, force_toe_norm: float = 2.0 / 3.0, curviness: float = 0.5
):
    """Two-segment tendon curve of ``createTendonForceLengthCurve2019`` (Millard et al. 2013).

    The reference maps the Herzog & Leonard data through this older tendon curve (zero force
    and slope at slack), not through the model's 2021 curve; it is reproduced here for the data
    mapping only. k_iso = 1.375/e_o; the toe is (f_toe − 1)/k_iso + 1 + e_o; a "foot" at
    1 + (x_toe − 1)/10 sets the mid-toe corner.
    """
    from vexatlab.curves.bezier import BezierCurve, curviness_to_c

    e_o = strain_at_one_norm_force
    k_iso = 1.375 / e_o
    x_iso, y_iso = 1.0 + e_o, 1.0
    x_toe = (force_toe_norm - 1.0) / k_iso + x_iso
    x_foot = 1.0 + (x_toe - 1.0) / 10.0
    y_toe_mid = 0.5 * force_toe_norm
    x_toe_mid = (y_toe_mid - y_iso) / k_iso + x_iso
    dydx_toe_mid = y_toe_mid / (x_toe_mid - x_foot)
    x_ctrl = x_foot + 0.5 * (x_toe_mid - x_foot)
    y_ctrl = dydx_toe_mid * (x_ctrl - x_foot)
    knots = [(1.0, 0.0, 0.0), (x_ctrl, y_ctrl, dydx_toe_mid), (x_toe, force_toe_norm, k_iso)]
    return BezierCurve.from_knots(knots, curviness_to_c(curviness), name="tendon_force_length_2019")


def _check_architecture(arch: dict) -> None:
    for key in (
        "max_isometric_force_N",
        "optimal_fiber_length_m",
        "tendon_slack_length_m",
        "tendon_strain_at_one_norm_force",
    ):
        v = arch[key]
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{key} = {v!r}; allowed range (0, inf)")
    a = arch["pennation_angle_rad"]
    if not 0.0 <= a < math.pi / 2:
        raise ValueError(f"pennation_angle_rad = {a!r}; allowed range [0, pi/2)")


def herzog_leonard_passive_points(
    hl: dict[str, np.ndarray], architecture: dict | None = None, elastic_tendon: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Passive (ℓ̃^M, f̃^M) points from trial F49/L49 (reference's data extraction).

    Returns
    -------
    points : numpy.ndarray, shape (n, 2)
        Normalised fibre length [ℓ_o] and fibre force [f_o^M].
    rows : numpy.ndarray of int
        0-based data rows used.
    """
    arch = dict(CAT_SOLEUS_ARCHITECTURE if architecture is None else architecture)
    _check_architecture(arch)
    lo = arch["optimal_fiber_length_m"]
    alpha_o = arch["pennation_angle_rad"]
    lts = arch["tendon_slack_length_m"]
    e_o = arch["tendon_strain_at_one_norm_force"]
    fiso = arch["max_isometric_force_N"]
    h = lo * math.sin(alpha_o)
    force = hl["F49_N"]
    length_mm = hl["L49_mm"]
    above = np.flatnonzero(length_mm > 1.0)
    if above.size == 0:
        raise ValueError("Herzog & Leonard 2002 L49: no sample above 1 mm")
    i_start = int(above[0])
    i_max = int(np.argmax(force))
    step = (i_max - i_start) // 10
    if step < 1:
        raise ValueError("Herzog & Leonard 2002 F49: too few samples between 1 mm and the maximum")
    rows = np.arange(i_start, i_max + 1, step)
    tendon = tendon_force_length_curve_2019(e_o) if elastic_tendon else None
    lce_left = lo * (1.0 - arch["myosin_bare_half_length_norm"])
    alpha_left = math.asin(h / lce_left)
    path_zero = lce_left * math.cos(alpha_left) + lts * (1.0 + (e_o if elastic_tendon else 0.0))
    out = np.empty((rows.size, 2))
    for j, i in enumerate(rows):
        lt_norm = tendon.x_given_y(force[i] / fiso) if tendon is not None else 1.0
        l_at = path_zero + length_mm[i] / 1000.0 - lt_norm * lts
        lce = math.hypot(l_at, h)
        alpha = math.atan2(h, l_at)
        out[j] = (lce / lo, force[i] / math.cos(alpha) / fiso)
    return out, rows


@dataclass(frozen=True)
class PassiveForceLengthFit:
    """Result of :func:`fit_passive_force_length` (lengths in ℓ_o, force in f_o^M)."""

    length_zero_norm: float
    length_toe_norm: float
    k_toe: float
    points: np.ndarray
    rows: np.ndarray
    residual_rms: float
    optimizer: dict
    architecture: dict
    files: list[dict] = field(default_factory=list)

    def parameter_updates(self) -> dict[str, float]:
        """Fields set by this fit (``MuscleParameters.replace`` names); the titin-actin bond
        threshold ℓ̃_s^M is the f^PE slack length (``createFelineSoleusModel``)."""
        return {
            "passive_length_zero_norm": self.length_zero_norm,
            "passive_length_toe_norm": self.length_toe_norm,
            "passive_k_toe": self.k_toe,
            "titin_actin_bond_min_length_norm": self.length_zero_norm,
        }

    def curve(self):
        return passive_curve(self.length_zero_norm, self.length_toe_norm - self.length_zero_norm)[0]

    def to_dict(self) -> dict:
        return {
            "length_zero_norm": self.length_zero_norm,
            "length_toe_norm": self.length_toe_norm,
            "k_toe": self.k_toe,
            "k_num": K_NUM,
            "k_zero": SMALL_NONZERO,
            "curviness": CURVINESS,
            "residual_rms_norm_force": self.residual_rms,
            "data_points_norm": self.points,
            "data_rows_0_based": self.rows,
            "architecture": self.architecture,
            "optimizer": self.optimizer,
        }


def fit_passive_force_length(
    reference_data: str | Path | None = None,
    architecture: dict | None = None,
    elastic_tendon: bool = True,
    start: tuple[float, float] = (1.0, 0.7),
    bounds: tuple[tuple[float, float], tuple[float, float]] = ((0.6, 1.4), (0.4, 1.5)),
) -> PassiveForceLengthFit:
    """Fit the slack length and toe width of f^PE to the Herzog & Leonard 2002 passive trial.

    Parameters
    ----------
    reference_data : path-like, optional
        Reference-data folder (default: the bundled data).
    architecture : dict, optional
        Musculotendon numbers used for the data mapping (keys of
        :data:`CAT_SOLEUS_ARCHITECTURE`); default: the cat soleus.
    elastic_tendon : bool
        Map the data through the elastic tendon (the reference always does, also for its RT
        model).
    start, bounds
        Start (x_shift, x_width) and box bounds ((lo, hi) for each), [ℓ_o].

    Returns
    -------
    PassiveForceLengthFit
        Expected (spec §4.5): slack 0.871524586, toe 1.386577198, k_toe 3.883098448.
    """
    root = reference_data_root(reference_data)
    path = reference_file(root, FILES["herzog_leonard_2002_fig6_7a"])
    hl = read_format_b(path)
    arch = dict(CAT_SOLEUS_ARCHITECTURE if architecture is None else architecture)
    points, rows = herzog_leonard_passive_points(hl, arch, elastic_tendon)

    def residual(x: np.ndarray) -> np.ndarray:
        curve, _ = passive_curve(float(x[0]), float(x[1]))
        return curve(points[:, 0]) - points[:, 1]

    lo = np.array([bounds[0][0], bounds[1][0]])
    hi = np.array([bounds[0][1], bounds[1][1]])
    sol = least_squares(
        residual,
        np.asarray(start, float),
        bounds=(lo, hi),
        method="trf",
        x_scale=np.array([1.0, 1.0]),
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
        diff_step=1e-7,
    )
    if not sol.success:
        raise RuntimeError(f"passive force-length fit did not converge: {sol.message}")
    x_shift, width = float(sol.x[0]), float(sol.x[1])
    return PassiveForceLengthFit(
        length_zero_norm=x_shift,
        length_toe_norm=x_shift + width,
        k_toe=K_NUM / width,
        points=points,
        rows=rows,
        residual_rms=float(np.sqrt(np.mean(sol.fun**2))),
        optimizer={
            "method": "scipy.optimize.least_squares(trf)",
            "start": list(start),
            "bounds": [list(b) for b in bounds],
            "nfev": int(sol.nfev),
            "status": int(sol.status),
            "message": str(sol.message),
            "active_bounds": sol.active_mask.tolist(),
        },
        architecture=arch,
        files=[file_record(path, root)],
    )


def plot_passive_force_length(fit: PassiveForceLengthFit):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    ax.plot(fit.points[:, 0], fit.points[:, 1], "o", label="Herzog & Leonard 2002 (F49)")
    x = np.linspace(0.8, max(1.45, fit.length_toe_norm + 0.05), 200)
    ax.plot(
        x,
        fit.curve()(x),
        "-",
        label=(
            f"f^PE fit: slack {fit.length_zero_norm:.4f}, toe {fit.length_toe_norm:.4f}, "
            f"k {fit.k_toe:.3f}"
        ),
    )
    ax.set_xlabel("normalised fibre length ℓ̃^M")
    ax.set_ylabel("normalised passive force")
    ax.set_title("Passive force-length (cat soleus)")
    ax.legend(frameon=False, fontsize=7)
    fig.tight_layout()
    return fig


@dataclass(frozen=True)
class RigidTendonPassiveFit:
    """Result of :func:`fit_rigid_tendon_passive` (lengths in ℓ_o)."""

    length_zero_norm: float
    length_toe_norm: float
    k_toe: float
    k_num: float
    residual_rms: float
    optimizer: dict

    def parameter_updates(self) -> dict[str, float]:
        return {
            "passive_length_zero_norm": self.length_zero_norm,
            "passive_length_toe_norm": self.length_toe_norm,
            "passive_k_toe": self.k_toe,
            "titin_actin_bond_min_length_norm": self.length_zero_norm,
        }

    def to_dict(self) -> dict:
        return {
            "length_zero_norm": self.length_zero_norm,
            "length_toe_norm": self.length_toe_norm,
            "k_toe": self.k_toe,
            "k_num": self.k_num,
            "residual_rms_norm_force": self.residual_rms,
            "optimizer": self.optimizer,
        }


def fit_rigid_tendon_passive(
    elastic: PassiveForceLengthFit | tuple[float, float, float],
    architecture: dict | None = None,
    n_samples: int = 100,
) -> RigidTendonPassiveFit:
    """Refit f^PE for the rigid-tendon model (reference
    ``calcRigidToElasticTendonForceLengthCurveError``, spec model.md §4.5).

    The elastic-tendon model's passive force along the tendon, f^PE_ET(ℓ̃) cos α, is sampled at
    100 fibre lengths covering 5–100 % of its [slack, toe] range; each sample's path length
    ℓ^M cos α + ℓ̃^T(f) ℓ_s^T (model tendon curve) is given to the rigid-tendon model
    (ℓ^M_AT = ℓ^P − ℓ_s^T), whose f^PE (slack, width, k_num free; bounds
    [0.8·slack_ET, 0.5, 1.05] – [2, 2, 4]) is fitted so that both give the same force along the
    path. Expected: slack 0.867659554, toe 1.418979465, k_toe 3.558014340.

    Parameters
    ----------
    elastic : PassiveForceLengthFit or (slack, toe, k_toe)
        The elastic-tendon f^PE.
    """
    from vexatlab.curves.passive_curves import PassiveCurveSettings, fiber_force_length_curve
    from vexatlab.curves.tendon_curves import tendon_force_length_curve

    if isinstance(elastic, PassiveForceLengthFit):
        l0, l1, k = elastic.length_zero_norm, elastic.length_toe_norm, elastic.k_toe
    else:
        l0, l1, k = (float(v) for v in elastic)
    arch = dict(CAT_SOLEUS_ARCHITECTURE if architecture is None else architecture)
    _check_architecture(arch)
    lo = arch["optimal_fiber_length_m"]
    lts = arch["tendon_slack_length_m"]
    h = lo * math.sin(arch["pennation_angle_rad"])
    et_curve = fiber_force_length_curve(
        PassiveCurveSettings(l0, l1, 1.0, SMALL_NONZERO, K_LOW, k, CURVINESS)
    )
    tendon = tendon_force_length_curve(arch["tendon_strain_at_one_norm_force"])
    n = np.arange(n_samples) / (n_samples - 1)
    lce_et = l0 + (n * 0.95 + 0.05) * (l1 - l0)
    f_at_et = np.empty(n_samples)
    lce_rt = np.empty(n_samples)
    cos_rt = np.empty(n_samples)
    for i, x in enumerate(lce_et):
        lce = x * lo
        cos_a = math.sqrt(lce * lce - h * h) / lce
        f_at_et[i] = et_curve(x) * cos_a
        lp = lce * cos_a + tendon.x_given_y(f_at_et[i]) * lts
        lat = lp - lts
        lce_r = math.hypot(lat, h)
        lce_rt[i] = lce_r / lo
        cos_rt[i] = abs(lat) / lce_r

    def residual(x: np.ndarray) -> np.ndarray:
        curve, _ = passive_curve(float(x[0]), float(x[1]), float(x[2]))
        return curve(lce_rt) * cos_rt - f_at_et

    lower = np.array([0.8 * l0, 0.5, 1.05])
    upper = np.array([2.0, 2.0, 4.0])
    start = np.clip(np.array([l0, l1 - l0, K_NUM]), lower, upper)
    sol = least_squares(
        residual,
        start,
        bounds=(lower, upper),
        method="trf",
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
        diff_step=1e-7,
    )
    x0, w, kn = (float(v) for v in sol.x)
    return RigidTendonPassiveFit(
        length_zero_norm=x0,
        length_toe_norm=x0 + w,
        k_toe=kn / w,
        k_num=kn,
        residual_rms=float(np.sqrt(np.mean(sol.fun**2))),
        optimizer={
            "method": "scipy.optimize.least_squares(trf)",
            "start": start.tolist(),
            "bounds": [lower.tolist(), upper.tolist()],
            "nfev": int(sol.nfev),
            "message": str(sol.message),
        },
    )
