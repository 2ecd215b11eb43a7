"""The Kirsch, Boskov & Rymer (1994) stochastic-perturbation study (paper §3.1, App. D).

Cat soleus musculotendon models (VEXAT and Hill, elastic and rigid tendon) are held at a fixed
path length, activated to one of ten nominal forces, and perturbed by nine band-limited
stochastic length waveforms. Each tendon-force response is analysed with Welch cross-spectra
(H1, coherence²), a coherence-gated band and a spring-damper fit; the study table then gives
the paper's Tables 4 and 5.

Two protocol variants (recorded in every output):

``"reference"`` (default)
    What the reference MATLAB code does (spec kirsch1994.md): standard-normal base vector,
    signed-max scaling, the (N/fs)/(N-1) time-grid quirk, the one-bin-shifted spectral
    derivative driving the path velocity and the VAF model, the 3 Hz .. bw+1 Hz band rule and
    the squared-residual ("quartic") Levenberg-Marquardt fit objective.
``"paper"``
    The paper's text: uniform [-1, 1] base vector, range scaling, a uniform 1/fs grid, the
    correct spectral derivative, the 4 Hz .. bw band rule and an ordinary least-squares fit on
    the complex frequency response (the paper does not state its objective).

References
----------
Kirsch RF, Boskov D, Rymer WZ (1994). IEEE Trans Biomed Eng 41(8):758-770.
Millard M, Franklin DW, Herzog W (2023). eLife 12:RP88344.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vexatlab.study import TrialResult

FORCES_N: tuple[float, ...] = tuple(2.5 + i for i in range(10))  # 2.5:1:11.5 N
AMPLITUDES_MM: tuple[float, ...] = (0.4, 0.8, 1.6)
BANDWIDTHS_HZ: tuple[float, ...] = (15.0, 35.0, 90.0)
MODELS: tuple[str, ...] = ("vexat", "hill")
TENDONS: tuple[str, ...] = ("elastic", "rigid")
FS_HZ = 333.0
N_SAMPLES = 2048
PADDING = 200
MIN_FREQ_HZ = 4.0  # main_KirschBoskovRymer1994.m minFreqHz
COHERENCE_THRESHOLD = 0.67
HILL_FIBER_DAMPING_ELASTIC = 0.1  # spec §2.5; rigid-tendon Hill runs without damping
FIG3_FORCE_N = 5.0
FIG3_AMPLITUDE_MM = 1.6
FIG3_BANDWIDTHS_HZ = (15.0, 90.0)

VARIANTS = ("reference", "paper")

#: What each protocol variant sets, written to the study manifest.
VARIANT_SETTINGS: dict[str, dict[str, str]] = {
    "reference": {
        "waveform_variant": "reference",
        "time_grid": "reference",
        "derivative": "reference",
        "band_rule": "reference",
        "objective": "reference",
    },
    "paper": {
        "waveform_variant": "paper",
        "time_grid": "uniform",
        "derivative": "correct",
        "band_rule": "paper",
        "objective": "least-squares",
    },
}


def trial_specs(
    *,
    models: Sequence[str] = MODELS,
    tendons: Sequence[str] = TENDONS,
    forces_N: Sequence[float] = FORCES_N,
    amplitudes_mm: Sequence[float] = AMPLITUDES_MM,
    bandwidths_hz: Sequence[float] = BANDWIDTHS_HZ,
    include_fig3: bool = True,
    seed: int = 0,
    variant: str = "reference",
    params_file: str | None = None,
) -> list[dict[str, Any]]:
    """The run matrix of spec kirsch1994 §2.1 as JSON-able trial specifications.

    The Fig-12-fitted trials cover every model × tendon × force × amplitude × bandwidth; with
    ``include_fig3`` the Fig-3-fitted VEXAT trials (and the matching Hill trials, whose
    parameters do not depend on the fit) at 5 N, 1.6 mm, 15 and 90 Hz are added: 368 in all
    for the defaults.
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant = {variant!r}; allowed {', '.join(VARIANTS)}")
    for name, values, allowed in (("models", models, MODELS), ("tendons", tendons, TENDONS)):
        bad = [v for v in values if v not in allowed]
        if bad or not values:
            raise ValueError(f"{name} = {list(values)!r}; allowed a non-empty subset of {allowed}")
    specs: list[dict[str, Any]] = []
    common = {"seed": int(seed), "variant": variant, "params_file": params_file}
    for tendon in tendons:
        for model in models:
            for force in forces_N:
                for amp in amplitudes_mm:
                    for bw in bandwidths_hz:
                        specs.append(
                            {
                                "model": model,
                                "tendon": tendon,
                                "fit": "fig12",
                                "amplitude_mm": float(amp),
                                "bandwidth_hz": float(bw),
                                "target_force_N": float(force),
                            }
                            | common
                        )
            if include_fig3 and params_file is None:
                for bw in FIG3_BANDWIDTHS_HZ:
                    specs.append(
                        {
                            "model": model,
                            "tendon": tendon,
                            "fit": "fig3",
                            "amplitude_mm": FIG3_AMPLITUDE_MM,
                            "bandwidth_hz": bw,
                            "target_force_N": FIG3_FORCE_N,
                        }
                        | common
                    )
    return specs


@functools.lru_cache(maxsize=4)
def waveforms(seed: int, variant: str):
    """The nine Kirsch waveforms of a protocol variant (cached per process)."""
    import perturbations

    vs = VARIANT_SETTINGS[variant]
    return perturbations.reference_waveforms(
        seed=seed,
        fs_hz=FS_HZ,
        n_samples=N_SAMPLES,
        padding=PADDING,
        variant=vs["waveform_variant"],
        time_grid_kind=vs["time_grid"],
        derivative=vs["derivative"],
    )


@functools.lru_cache(maxsize=16)
def parameters(model: str, tendon: str, fit: str, params_file: str | None = None):
    """The parameter set of one trial: a preset, or a user TOML file."""
    if params_file:
        from vexatlab.params import MuscleParameters

        return MuscleParameters.from_toml(params_file)
    from vexatlab.presets import cat_soleus

    return cat_soleus(tendon=tendon, fit=fit, model=model)


def run_trial(spec: Mapping[str, Any]) -> TrialResult:
    """Simulate and analyse one trial (module-level so that worker processes can run it)."""
    import sysid
    from vexatlab.simulate import kirsch_activation, kirsch_operating_point, simulate

    model, tendon = spec["model"], spec["tendon"]
    vs = VARIANT_SETTINGS[spec["variant"]]
    params = parameters(model, tendon, spec["fit"], spec.get("params_file"))
    wave_set = waveforms(int(spec["seed"]), spec["variant"])
    wave = wave_set.get(spec["amplitude_mm"], spec["bandwidth_hz"])
    path0_m = kirsch_operating_point(params)
    activation = kirsch_activation(params, path0_m, spec["target_force_N"])
    damping = HILL_FIBER_DAMPING_ELASTIC if tendon == "elastic" else 0.0
    sim = simulate(
        model,
        params,
        wave_set.time_s,
        path0_m + wave.length_m,
        wave.velocity_m_per_s,
        excitation=activation,
        hill_fiber_damping=damping,
    )
    force_N = np.asarray(sim.tendon_force_N, dtype=float)
    if not np.all(np.isfinite(force_N)):
        raise FloatingPointError("the simulated tendon force contains NaN or inf")
    analysis = sysid.analyse(
        wave.length_m,
        force_N,
        wave.velocity_m_per_s,
        FS_HZ,
        bandwidth_hz=spec["bandwidth_hz"],
        lo_hz=MIN_FREQ_HZ,
        band_rule=vs["band_rule"],
        objective=vs["objective"],
        threshold=COHERENCE_THRESHOLD,
    )
    return _trial_result(force_N, activation, wave, wave_set.time_s, analysis)


def _trial_result(force_N, activation, wave, time_s, analysis) -> TrialResult:
    frf, band, fit = analysis.frf, analysis.band, analysis.fit
    ok = bool(analysis.ok) and fit is not None
    stiffness = fit.stiffness_N_per_m if ok else float("nan")
    damping = fit.damping_Ns_per_m if ok else float("nan")
    row = {
        "nominal_force_N": float(force_N[-1]),
        "activation": float(activation),
        "stiffness_N_per_m": float(stiffness),
        "damping_Ns_per_m": float(damping),
        "vaf": float(analysis.vaf_time) if ok else float("nan"),
        "band_lo_hz": float(band.lo_hz) if ok else float("nan"),
        "band_hi_hz": float(band.hi_hz) if ok else float("nan"),
        "status": "ok" if ok else "no-band",
        "error": "" if ok else str(analysis.reason),
    }
    arrays = {
        "time_s": np.asarray(time_s, dtype=float),
        "length_change_m": np.asarray(wave.length_m, dtype=float),
        "velocity_m_per_s": np.asarray(wave.velocity_m_per_s, dtype=float),
        "force_N": force_N,
        "freq_hz": np.asarray(frf.freq_hz, dtype=float),
        "gain_N_per_m": np.abs(frf.H),
        "phase_rad": np.angle(frf.H),
        "coherence_sq": np.asarray(frf.coherence_sq, dtype=float),
    }
    if ok:
        arrays["force_fit_N"] = (
            stiffness * arrays["length_change_m"]
            + damping * arrays["velocity_m_per_s"]
            + force_N[-1]
        )
        arrays["band_index"] = np.array([band.indices[0], band.indices[-1]], dtype=int)
    return TrialResult(row=row, arrays=arrays)
