"""Active titin-actin damping β_A^PEVK (and optionally the bond location Q) from Herzog &
Leonard (2002) (spec experiments.md (e) step 3; reference ``fitFelineSoleusPevkActinBondLocation``
/ ``updateActiveTitinParameters``).

Target: Fig. 7B trial 3 — a 9 mm stretch at 9 mm/s of the maximally stimulated cat soleus
(F57). Each cost evaluation simulates the trial with the VEXAT model (13.49 s):

* key points (spec (a) table, reproduced from the data by the reference's filters):
  stimulation 0.99 → 8.52 s, ramp 2.39 → 3.39 s from +0.021 to +9.077 mm, nominal force
  21.72 N; the fibre is at 0.9607448 ℓ_o at 0 mm and the tendon pre-stretched to the nominal
  force (also for the rigid tendon, as the reference);
* solver: ET rtol 1e-5 / atol 1e-6, RT 1e-6 / 1e-7, max step 1 ms;
* cost A = Σ (F_sim − F_exp)² at 10 evenly spaced times over the ramp, cost B = the same over
  ramp end → stimulation off [N²].

The reference fits Q on cost A and then β_A on cost B with a ±Δ coordinate search. Here each
is a bounded scalar minimisation (:func:`scipy.optimize.minimize_scalar`, bounded Brent).
During the reference's fit the titin curves are rebuilt with the trial Q — but the fitted Q
never reaches the final model's curves (spec model.md §8 item 1: they stay at Q = 0.5). The
published β_A = 71.9 is therefore the optimum for Q = 0.625 curves; ``curve_q`` selects the Q
with which the titin curves are built during the fit (default 0.625, the paper's value).

The model is the reference's pre-fit ``defaultFelineSoleus`` (crossbridge 47.9 / 0.35) with
calibrated curves, unless a parameter set is given.

References
----------
Herzog W., Leonard T. R. (2002) Force enhancement following stretching of skeletal muscle: a new
mechanism. J. Exp. Biol. 205:1275–1283.
Millard M., Franklin D. W., Herzog W. (2023) eLife 12:RP88344, §3.2 and Appendix B.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from vexatlab.provenance import file_record
from vexatlab.refdata import read_format_b, reference_data_root, reference_file

__all__ = [
    "FILES",
    "TRIAL",
    "TitinActinFit",
    "TitinActinProblem",
    "fit_titin_actin",
    "plot_titin_actin",
]

FILES = {"herzog_leonard_2002_fig7b": "herzog-leonard2002/dataHerzogLeonard2002Figure7B.csv"}
#: Fig. 7B trial 3 key points (spec experiments.md (a)); times in s, lengths in mm, force in N.
TRIAL = {
    "force_column": "F57_N",
    "stim_on_s": 0.99,
    "stim_off_s": 8.52,
    "ramp_start_s": 2.39,
    "ramp_end_s": 3.39,
    "length_start_mm": 0.021,
    "length_end_mm": 9.077,
    "nominal_force_N": 21.72,
    "t_end_s": 13.49,
    "start_fiber_length_norm": 0.9607448010823296,
}
N_COST_SAMPLES = 10
EXPECTED = {"elastic": 71.9, "rigid": 77.7}


@dataclass
class TitinActinProblem:
    """The simulation-based cost of one parameter set (cached per (Q, β_A))."""

    params: object
    time_exp_s: np.ndarray
    force_exp_N: np.ndarray
    trial: dict = field(default_factory=lambda: dict(TRIAL))
    output_step_s: float = 0.01
    evaluations: list = field(default_factory=list)
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        tr = self.trial
        self.cost_times_a = np.linspace(tr["ramp_start_s"], tr["ramp_end_s"], N_COST_SAMPLES)
        self.cost_times_b = np.linspace(tr["ramp_end_s"], tr["stim_off_s"], N_COST_SAMPLES)
        grid = np.arange(0.0, tr["t_end_s"] + 0.5 * self.output_step_s, self.output_step_s)
        keys = [tr["ramp_start_s"], tr["ramp_end_s"], tr["stim_on_s"], tr["stim_off_s"]]
        self.time_s = np.unique(
            np.round(np.concatenate([grid, self.cost_times_a, self.cost_times_b, keys]), 12)
        )
        self.force_exp_a = np.interp(self.cost_times_a, self.time_exp_s, self.force_exp_N)
        self.force_exp_b = np.interp(self.cost_times_b, self.time_exp_s, self.force_exp_N)

    def parameters(self, q: float, beta: float):
        """The parameter set with titin curves at Q = ``q`` and β_A = ``beta``."""
        if not 0.0 < q < 1.0:
            raise ValueError(f"Q = {q!r} is outside the allowed range (0, 1)")
        if not beta > 0.0:
            raise ValueError(f"beta_A = {beta!r} is outside the allowed range (0, inf)")
        return self.params.replace(
            titin_curves_attachment_point=float(q),
            pevk_actin_attachment_point=float(q),
            titin_actin_damping_active_max=float(beta),
        )

    def path(self, params) -> tuple[np.ndarray, np.ndarray]:
        tr = self.trial
        arch = params.architecture
        lo = arch.optimal_fiber_length_m
        h = lo * math.sin(arch.pennation_angle_rad)
        lce0 = tr["start_fiber_length_norm"] * lo
        lat0 = math.sqrt(lce0 * lce0 - h * h)
        ltn = params.curves["tendon_force_length"].x_given_y(
            tr["nominal_force_N"] / arch.max_isometric_force_N
        )
        p0 = lat0 + tr["length_start_mm"] * 1e-3 + ltn * arch.tendon_slack_length_m
        p1 = p0 + (tr["length_end_mm"] - tr["length_start_mm"]) * 1e-3
        t0, t1 = tr["ramp_start_s"], tr["ramp_end_s"]
        t = self.time_s
        slope = (p1 - p0) / (t1 - t0)
        lp = np.where(t < t0, p0, np.where(t > t1, p1, p0 + (t - t0) * slope))
        v = np.where((t >= t0) & (t <= t1), slope, 0.0)
        return lp, v

    def simulate(self, q: float, beta: float):
        from vexatlab.simulate import StepExcitation, simulate

        p = self.parameters(q, beta)
        lp, v = self.path(p)
        elastic = p.tendon == "elastic"
        tr = self.trial
        return simulate(
            "vexat",
            p,
            self.time_s,
            lp,
            v,
            StepExcitation(1.0, tr["stim_on_s"], tr["stim_off_s"]),
            rtol=1e-5 if elastic else 1e-6,
            atol=1e-6 if elastic else 1e-7,
            max_step_s=1e-3,
        )

    def costs(self, q: float, beta: float) -> tuple[float, float]:
        """(cost A, cost B) [N²] of one simulation."""
        key = (float(q), float(beta))
        if key not in self._cache:
            t0 = time.perf_counter()
            sim = self.simulate(q, beta)
            f = np.asarray(sim.tendon_force_N, dtype=float)
            if not np.all(np.isfinite(f)):
                raise FloatingPointError(f"simulation at Q = {q}, beta_A = {beta} gave NaN forces")
            fa = np.interp(self.cost_times_a, self.time_s, f)
            fb = np.interp(self.cost_times_b, self.time_s, f)
            a = float(np.sum((fa - self.force_exp_a) ** 2))
            b = float(np.sum((fb - self.force_exp_b) ** 2))
            self._cache[key] = (a, b)
            self.evaluations.append(
                {
                    "Q": key[0],
                    "beta_A": key[1],
                    "cost_A_N2": a,
                    "cost_B_N2": b,
                    "wall_s": time.perf_counter() - t0,
                }
            )
        return self._cache[key]


@dataclass(frozen=True)
class TitinActinFit:
    """Result of :func:`fit_titin_actin`."""

    titin_actin_damping_active_max: float
    pevk_actin_attachment_point: float
    tendon: str
    fit_q: bool
    cost_a_N2: float
    cost_b_N2: float
    start_cost_a_N2: float
    start_cost_b_N2: float
    evaluations: list
    optimizer: dict
    trial: dict
    traces: dict = field(default_factory=dict, repr=False)
    files: list[dict] = field(default_factory=list)

    def parameter_updates(self) -> dict[str, float]:
        """β_A and the stored Q; the titin curves of the written set keep their own Q (the
        reference's behaviour, spec §8 item 1)."""
        return {
            "titin_actin_damping_active_max": self.titin_actin_damping_active_max,
            "pevk_actin_attachment_point": self.pevk_actin_attachment_point,
        }

    def to_dict(self) -> dict:
        return {
            "titin_actin_damping_active_max": self.titin_actin_damping_active_max,
            "pevk_actin_attachment_point": self.pevk_actin_attachment_point,
            "tendon": self.tendon,
            "fit_q": self.fit_q,
            "cost_A_N2": self.cost_a_N2,
            "cost_B_N2": self.cost_b_N2,
            "start_cost_A_N2": self.start_cost_a_N2,
            "start_cost_B_N2": self.start_cost_b_N2,
            "n_simulations": len(self.evaluations),
            "optimizer": self.optimizer,
            "trial": self.trial,
            "evaluations": self.evaluations,
        }


def _default_params(tendon: str):
    from vexatlab.fitting.crossbridge import prefit_parameters

    return prefit_parameters(tendon)


def fit_titin_actin(
    reference_data: str | Path | None = None,
    tendon: str = "elastic",
    params=None,
    curve_q: float = 0.625,
    fit_q: bool = False,
    beta_bounds: tuple[float, float] = (1.0, 400.0),
    q_bounds: tuple[float, float] = (0.05, 0.95),
    beta_start: float = 65.0,
    xatol_beta: float = 0.05,
    xatol_q: float = 1e-3,
) -> TitinActinFit:
    """Fit β_A^PEVK (and with ``fit_q`` the bond location Q first) to Herzog & Leonard 2002
    Fig. 7B trial 3.

    Parameters
    ----------
    reference_data : path-like, optional
        Reference-data folder (default: the bundled data).
    tendon : {"elastic", "rigid"}
    params : MuscleParameters, optional
        Model to fit (default: the reference's pre-fit ``defaultFelineSoleus``).
    curve_q : float
        Q with which the titin curves are built while β_A is fitted (when ``fit_q`` is False).
    fit_q : bool
        Fit Q on cost A first (bounded), then β_A on cost B at that Q.
    beta_bounds, q_bounds : (float, float)
        Search intervals.
    beta_start : float
        β_A of the start cost (reported, as the reference's "starting error").

    Returns
    -------
    TitinActinFit
        Paper: β_A = 71.9 (ET), 77.7 (RT), Q = 0.625.
    """
    if tendon not in ("elastic", "rigid"):
        raise ValueError(f"tendon = {tendon!r}; allowed values: elastic, rigid")
    if not 0 < beta_bounds[0] < beta_bounds[1]:
        raise ValueError(f"beta_bounds = {beta_bounds!r}; need 0 < low < high")
    root = reference_data_root(reference_data)
    path = reference_file(root, FILES["herzog_leonard_2002_fig7b"])
    hl = read_format_b(path)
    col = TRIAL["force_column"]
    if col not in hl:
        raise ValueError(f"Herzog & Leonard 2002 Fig. 7B: column {col!r} missing")
    p = _default_params(tendon) if params is None else params
    if p.tendon != tendon:
        p = dataclasses.replace(p, tendon=tendon)
    prob = TitinActinProblem(p, hl["time_s"], hl[col])
    q0 = float(p.sarcomere.titin_curves_attachment_point) if fit_q else float(curve_q)
    a0, b0 = prob.costs(q0, beta_start)
    opt: dict = {
        "method": "scipy.optimize.minimize_scalar(bounded)",
        "beta_bounds": list(beta_bounds),
        "beta_start": beta_start,
    }
    q = q0
    if fit_q:
        rq = minimize_scalar(
            lambda x: prob.costs(x, beta_start)[0],
            bounds=q_bounds,
            method="bounded",
            options={"xatol": xatol_q},
        )
        q = float(rq.x)
        opt["q"] = {
            "bounds": list(q_bounds),
            "x": q,
            "cost_A_N2": float(rq.fun),
            "nfev": int(rq.nfev),
            "objective": "cost A at beta_start",
        }
    rb = minimize_scalar(
        lambda x: prob.costs(q, x)[1],
        bounds=beta_bounds,
        method="bounded",
        options={"xatol": xatol_beta},
    )
    beta = float(rb.x)
    opt["beta"] = {
        "x": beta,
        "cost_B_N2": float(rb.fun),
        "nfev": int(rb.nfev),
        "objective": "cost B",
        "at_bound": bool(min(beta - beta_bounds[0], beta_bounds[1] - beta) < 10 * xatol_beta),
    }
    a1, b1 = prob.costs(q, beta)
    sim = prob.simulate(q, beta)
    sim0 = prob.simulate(q0, beta_start)
    traces = {
        "time_s": prob.time_s,
        "force_fit_N": np.asarray(sim.tendon_force_N),
        "force_start_N": np.asarray(sim0.tendon_force_N),
        "time_exp_s": hl["time_s"],
        "force_exp_N": hl[col],
        "cost_times_a": prob.cost_times_a,
        "cost_times_b": prob.cost_times_b,
    }
    return TitinActinFit(
        titin_actin_damping_active_max=beta,
        pevk_actin_attachment_point=q,
        tendon=tendon,
        fit_q=fit_q,
        cost_a_N2=a1,
        cost_b_N2=b1,
        start_cost_a_N2=a0,
        start_cost_b_N2=b0,
        evaluations=list(prob.evaluations),
        optimizer=opt,
        trial=dict(TRIAL),
        traces=traces,
        files=[file_record(path, root)],
    )


def plot_titin_actin(fit: TitinActinFit):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = fit.traces
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    ax.plot(
        tr["time_exp_s"],
        tr["force_exp_N"],
        "-",
        color="0.6",
        lw=1,
        label="Herzog & Leonard 2002 Fig. 7B trial 3 (F57)",
    )
    ax.plot(tr["time_s"], tr["force_start_N"], ":", color="C1", label="VEXAT, start beta_A")
    ax.plot(
        tr["time_s"],
        tr["force_fit_N"],
        "-",
        color="C0",
        label=f"VEXAT, fitted beta_A = {fit.titin_actin_damping_active_max:.2f} "
        f"(Q = {fit.pevk_actin_attachment_point:.3f})",
    )
    for times, mark, lab in (
        (tr["cost_times_a"], "k^", "cost A samples (ramp)"),
        (tr["cost_times_b"], "kv", "cost B samples (recovery)"),
    ):
        ax.plot(times, np.interp(times, tr["time_exp_s"], tr["force_exp_N"]), mark, ms=4, label=lab)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tendon force (N)")
    ax.set_title(f"Titin-actin damping fit ({fit.tendon} tendon)")
    ax.legend(frameon=False, fontsize=7)
    fig.tight_layout()
    return fig
