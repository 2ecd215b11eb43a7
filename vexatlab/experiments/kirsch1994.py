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
    the squared-residual ("quartic") Levenberg-Marquardt fit objective, and the reference's
    greedy halving initialiser for the elastic-tendon VEXAT model (spec model.md §6, §8
    item 23), which at the higher forces locks onto a slack-tendon state and so starts the
    trial with a force transient of about −F in the first few samples (see
    :func:`reference_vexat_initial_state`).
``"paper"``
    The paper's text: uniform [-1, 1] base vector, range scaling, a uniform 1/fs grid, the
    correct spectral derivative, the 4 Hz .. bw band rule and an ordinary least-squares fit on
    the complex frequency response (the paper does not state its objective); every model starts
    in its exact equilibrium (paper Appendix C as intended).

References
----------
Kirsch RF, Boskov D, Rymer WZ (1994). IEEE Trans Biomed Eng 41(8):758-770.
Millard M, Franklin DW, Herzog W (2023). eLife 12:RP88344.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from vexatlab.models import registry
from vexatlab.params.validation import check_plausible_length
from vexatlab.study import TrialResult

NAME = "kirsch1994"
TITLE = "Kirsch, Boskov & Rymer 1994: impedance under stochastic length perturbations (Tables 4, 5)"

FORCES_N: tuple[float, ...] = tuple(2.5 + i for i in range(10))  # 2.5:1:11.5 N
AMPLITUDES_MM: tuple[float, ...] = (0.4, 0.8, 1.6)
BANDWIDTHS_HZ: tuple[float, ...] = (15.0, 35.0, 90.0)
#: Every registered model runs the Kirsch protocol (its own operating point, see
#: :meth:`vexatlab.models.contract.Model.operating_point`).
MODELS: tuple[str, ...] = registry.names()
#: The models of the paper's study (the default run matrix); their cat-soleus presets carry the
#: Kirsch Fig. 12 / Fig. 3 crossbridge fits, so the Fig.-3-fitted trials run for them.
FIT_MODELS: tuple[str, ...] = ("vexat", "hill")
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
#: A trial whose realised force (the tendon force at the last sample) misses its target by
#: more than this fraction is a failed trial: its impedance is not the one at the force asked.
FORCE_TOLERANCE = 0.05

VARIANTS = ("reference", "paper")
#: How the elastic-tendon VEXAT initial state is found: ``"greedy"`` = the reference's halving
#: search (spec model.md §6; may return a spurious slack-tendon state, §8 item 23),
#: ``"equilibrium"`` = the exact equilibrium (vexatlab.models.initialisation.vexat_initial_state).
VEXAT_INITIALISERS = ("greedy", "equilibrium")
GREEDY_ITERATIONS = 100  # reference modelConfig.iterMax

#: What each protocol variant sets, written to the study manifest.
VARIANT_SETTINGS: dict[str, dict[str, str]] = {
    "reference": {
        "waveform_variant": "reference",
        "time_grid": "reference",
        "derivative": "reference",
        "band_rule": "reference",
        "objective": "reference",
        "vexat_initialiser": "greedy",
    },
    "paper": {
        "waveform_variant": "paper",
        "time_grid": "uniform",
        "derivative": "correct",
        "band_rule": "paper",
        "objective": "least-squares",
        "vexat_initialiser": "equilibrium",
    },
}


def protocol_settings(variant: str) -> dict[str, Any]:
    """The protocol constants a trial's result depends on beyond its specification.

    Sampling, padding, analysis band and coherence threshold, the Hill fiber damping, the
    greedy search length and the variant's settings; their hash is part of every trial
    specification (``protocol_sha256``), so the cache is never reused across protocols.
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant = {variant!r}; allowed {', '.join(VARIANTS)}")
    return {
        "fs_hz": FS_HZ,
        "n_samples": N_SAMPLES,
        "padding": PADDING,
        "min_freq_hz": MIN_FREQ_HZ,
        "coherence_threshold": COHERENCE_THRESHOLD,
        "hill_fiber_damping": {"elastic": HILL_FIBER_DAMPING_ELASTIC, "rigid": 0.0},
        "greedy_iterations": GREEDY_ITERATIONS,
        "variant_settings": VARIANT_SETTINGS[variant],
        "force_tolerance": FORCE_TOLERANCE,
    }


def protocol(options: Mapping[str, Any]) -> dict[str, Any]:
    """The protocol settings written to the study manifest (:class:`Experiment` contract): the
    hashed :func:`protocol_settings` of the run's variant and the force normalisation."""
    settings = protocol_settings(options.get("variant", "reference"))
    out = settings | {"normalisation": "F_end = tendon force at the last sample"}
    out["force_tolerance_rule"] = (
        "a trial whose F_end misses its target force by more than "
        f"{100 * FORCE_TOLERANCE:g} % is failed (status failed, the miss in its error)"
    )
    if "models" in options and "forces_N" in options:
        out["forces"] = protocol_forces(
            options["models"],
            options["forces_N"],
            scale=bool(options.get("forces_follow_the_muscle", False)),
            params_file=options.get("params_file"),
            params_files=options.get("params_files"),
        )
    return out


def check_params_file(params_file: str, models: Sequence[str]) -> None:
    """Read a ``--params`` file once, before any trial, and check that it can parameterise
    every requested model: a muscle file serves the models on its schema (the others from its
    architecture), any other file only its own model.

    Raises
    ------
    ValueError
        Naming the file and the model it cannot serve (or the parse error), or a length no
        muscle can have (:func:`vexatlab.models.registry.load_parameters` checks them).
    """
    from vexatlab.params import MuscleParameters

    user = registry.load_parameters(params_file)  # checks every schema's lengths
    own = registry.model_of(user)
    muscle = isinstance(user, MuscleParameters)
    for model in models:
        schema = registry.get(model).parameter_type
        if muscle:
            ok = issubclass(schema, MuscleParameters)
        else:
            ok = model == own
        if not ok:
            raise ValueError(
                f"{params_file}: a {type(user).__name__} file ({own} parameters) cannot "
                f"parameterise model {model!r}; it serves --models "
                + ",".join(registry.names(MuscleParameters) if muscle else (own,))
            )


#: The muscle the Kirsch protocol was written for: the cat soleus presets' maximum isometric
#: force [N] and optimal fibre length [m] (:data:`vexatlab.presets.CAT_SOLEUS_ARCHITECTURE`).
def _cat_architecture():
    from vexatlab.presets import CAT_SOLEUS_ARCHITECTURE

    return CAT_SOLEUS_ARCHITECTURE


def muscle_size(params: Any) -> tuple[float | None, float | None]:
    """(maximum isometric force [N], optimal fibre length [m]) of a parameter set, each None
    where its schema has none (a spring-damper)."""
    arch = getattr(params, "architecture", params)
    force = getattr(arch, "max_isometric_force_N", None)
    length = getattr(arch, "optimal_fiber_length_m", None)
    if length is None:
        length = getattr(arch, "optimal_ce_length_m", None)
    return (
        float(force) if force is not None else None,
        float(length) if length is not None else None,
    )


@functools.lru_cache(maxsize=64)
def force_scale(params_file: str | None, params_sha256: str | None = None) -> float:
    """The factor the protocol's forces take for a model's muscle: its maximum isometric force
    over the cat soleus's, so that every trial holds the same fraction of f_o^M as the cat
    protocol's (2.5:1:11.5 N = 0.116-0.535 f_o^M). 1.0 exactly for the presets (no file) and
    for a file whose schema has no maximum isometric force (a spring-damper: the cat protocol
    as written). ``params_sha256`` keys the cache on the file's content."""
    if not params_file:
        return 1.0
    force, _ = muscle_size(registry.load_parameters(params_file))
    if force is None:
        return 1.0
    cat = _cat_architecture().max_isometric_force_N
    return 1.0 if force == cat else force / cat


def protocol_forces(
    models: Sequence[str],
    forces_N: Sequence[float],
    *,
    scale: bool,
    params_file: str | None = None,
    params_files: Mapping[str, str] | None = None,
) -> dict[str, dict[str, Any]]:
    """What the protocol's forces are for each model (the manifest's ``protocol.forces``).

    ``scale`` False: ``forces_N`` as given (the user's, in N) for every model. True: the cat
    soleus protocol's ``forces_N`` times :func:`force_scale` of the model's file.
    """
    cat = _cat_architecture()
    out: dict[str, dict[str, Any]] = {}
    for model in models:
        file = (params_files or {}).get(model, params_file)
        factor = force_scale(file, file_sha256(file) if file else None) if scale else 1.0
        forces = [float(f) * factor if factor != 1.0 else float(f) for f in forces_N]
        record: dict[str, Any] = {
            "forces_N": forces,
            "rule": (
                "the cat soleus protocol's forces times f_o^M / f_o^M(cat soleus) = "
                f"{factor:.10g} (the same fractions of the maximum isometric force)"
                if scale
                else "as given (--forces-n, N)"
            ),
        }
        if file:
            force, length = muscle_size(registry.load_parameters(file))
            if force is not None:
                record["max_isometric_force_N"] = force
                record["fraction_of_max_isometric_force"] = [f / force for f in forces]
            if length is not None:
                record["optimal_fiber_length_m"] = length
                record["amplitudes_fraction_of_optimal_fiber_length"] = [
                    a * 1e-3 / length for a in AMPLITUDES_MM
                ]
        record["cat_soleus"] = {
            "max_isometric_force_N": cat.max_isometric_force_N,
            "optimal_fiber_length_m": cat.optimal_fiber_length_m,
            "amplitudes_fraction_of_optimal_fiber_length": [
                a * 1e-3 / cat.optimal_fiber_length_m for a in AMPLITUDES_MM
            ],
        }
        out[model] = record
    return out


def not_cat_soleus(
    models: Sequence[str],
    params_file: str | None = None,
    params_files: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """model -> its muscle, for the models whose parameter file is not the cat soleus (a
    maximum isometric force or optimal fibre length other than the presets'); the models on
    a preset, and files without either (a spring-damper), are not listed."""
    cat = _cat_architecture()
    out: dict[str, str] = {}
    for model in models:
        file = (params_files or {}).get(model, params_file)
        if not file:
            continue
        force, length = muscle_size(registry.load_parameters(file))
        if force is None and length is None:
            continue
        if force != cat.max_isometric_force_N or length != cat.optimal_fiber_length_m:
            amps = (
                f"the {'/'.join(f'{a:g}' for a in AMPLITUDES_MM)} mm amplitudes are "
                f"{0.1 * AMPLITUDES_MM[0] / length:.2g}-{0.1 * AMPLITUDES_MM[-1] / length:.2g} "
                "% of its l_o"
                if length is not None
                else ""
            )
            parts = [
                f"f_o^M = {force:.4g} N" if force is not None else "",
                f"l_o = {1e3 * length:.4g} mm" if length is not None else "",
                amps,
            ]
            out[model] = f"{file} ({', '.join(p for p in parts if p)})"
    return out


def muscle_note(
    models: Sequence[str],
    params_file: str | None = None,
    params_files: Mapping[str, str] | None = None,
) -> str:
    """The label of every comparison with the cat soleus data and the paper's numbers when a
    model's muscle is not the cat soleus ("" when every model's is)."""
    other = not_cat_soleus(models, params_file, params_files)
    if not other:
        return ""
    cat = _cat_architecture()
    which = "; ".join(f"{m}: {what}" for m, what in other.items())
    return (
        "Not the cat soleus: the Kirsch et al. (1994) values and the paper's Tables 4/5 are "
        f"cat soleus (f_o^M = {cat.max_isometric_force_N:.4g} N, l_o = "
        f"{1e3 * cat.optimal_fiber_length_m:.4g} mm; the amplitudes "
        f"{0.1 * AMPLITUDES_MM[0] / cat.optimal_fiber_length_m:.2g}-"
        f"{0.1 * AMPLITUDES_MM[-1] / cat.optimal_fiber_length_m:.2g} % of l_o) numbers, and "
        "this study's muscle is "
        f"another ({which}); the errors and ranking against them compare two different "
        "muscles, not a model with its data."
    )


def file_sha256(path: str) -> str:
    """sha256 of a file's bytes (64 hex digits)."""
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def trial_specs(
    *,
    models: Sequence[str] = FIT_MODELS,
    tendons: Sequence[str] = TENDONS,
    forces_N: Sequence[float] = FORCES_N,
    amplitudes_mm: Sequence[float] = AMPLITUDES_MM,
    bandwidths_hz: Sequence[float] = BANDWIDTHS_HZ,
    include_fig3: bool = True,
    seed: int = 0,
    variant: str = "reference",
    params_file: str | None = None,
    vexat_initialiser: str | None = None,
    params_files: Mapping[str, str] | None = None,
    scale_forces: bool = False,
) -> list[dict[str, Any]]:
    """The run matrix of spec kirsch1994 §2.1 as JSON-able trial specifications.

    The Fig-12-fitted trials cover every model × tendon × force × amplitude × bandwidth; with
    ``include_fig3`` the Fig-3-fitted VEXAT trials (and the matching Hill trials, whose
    parameters do not depend on the fit) at 5 N, 1.6 mm, 15 and 90 Hz are added: 368 in all
    for the defaults. ``amplitudes_mm`` and ``bandwidths_hz`` may lie off the paper's grid
    (amplitude > 0, bandwidth in (0, fs/2)); each trial builds its own waveform
    (:func:`waveforms`). ``vexat_initialiser`` (default: the variant's) selects how the
    elastic-tendon VEXAT trials are initialised (:data:`VEXAT_INITIALISERS`); it is part of every
    specification, so it also names the cache entries. So are the sha256 of the content of
    ``params_file`` (``params_sha256``) and of :func:`protocol_settings`
    (``protocol_sha256``): an edited parameter file or protocol gives new trials.
    ``params_files`` (model name -> file) gives one model its own file, in place of
    ``params_file`` for that model (``vexatlab compare --params NAME=FILE``).
    ``scale_forces`` True: ``forces_N`` are the cat soleus protocol's and each model's target
    forces are those times :func:`force_scale` of its file (the same fractions of its maximum
    isometric force); False: ``forces_N`` as given.
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant = {variant!r}; allowed {', '.join(VARIANTS)}")
    if vexat_initialiser is None:
        vexat_initialiser = VARIANT_SETTINGS[variant]["vexat_initialiser"]
    if vexat_initialiser not in VEXAT_INITIALISERS:
        raise ValueError(
            f"vexat_initialiser = {vexat_initialiser!r}; allowed {', '.join(VEXAT_INITIALISERS)}"
        )
    # registry.names(), not MODELS: a --model-file model registered after this import counts
    checks = (("models", models, registry.names()), ("tendons", tendons, TENDONS))
    for name, values, allowed in checks:
        bad = [v for v in values if v not in allowed]
        if bad or not values:
            raise ValueError(f"{name} = {list(values)!r}; allowed a non-empty subset of {allowed}")
    unrunnable = [m for m in models if not set(registry.get(m).tendons) & set(tendons)]
    if unrunnable:
        raise ValueError(
            f"models {unrunnable} support none of the tendons {list(tendons)} (they support "
            + "; ".join(f"{m}: {', '.join(registry.get(m).tendons)}" for m in unrunnable)
            + ")"
        )
    for name, values, lo, hi, unit in (
        ("amplitudes_mm", amplitudes_mm, 0.0, math.inf, "mm"),
        ("bandwidths_hz", bandwidths_hz, 0.0, 0.5 * FS_HZ, "Hz"),
    ):
        bad = [v for v in values if not (math.isfinite(float(v)) and lo < float(v) < hi)]
        if bad or not values:
            raise ValueError(
                f"{name} = {list(values)!r}; each must be a finite number in "
                f"({lo:g}, {hi:g}) {unit}"
            )
    for amp in amplitudes_mm:
        check_plausible_length("perturbation_amplitude_m", float(amp), "amplitudes_mm: ", "mm")
    per_model = dict(params_files or {})
    unknown = sorted(set(per_model) - set(models))
    if unknown:
        raise ValueError(f"params_files names model(s) {unknown} that are not run; run: "
                         f"{', '.join(models)}")  # fmt: skip
    specs: list[dict[str, Any]] = []
    protocol = json.dumps(protocol_settings(variant), sort_keys=True)
    shared = {
        "seed": int(seed),
        "variant": variant,
        "protocol_sha256": hashlib.sha256(protocol.encode()).hexdigest(),
        "vexat_initialiser": vexat_initialiser,
    }
    for tendon in tendons:
        for model in models:
            if tendon not in registry.get(model).tendons:
                continue
            model_file = per_model.get(model, params_file)
            common = {
                "seed": shared["seed"],
                "variant": variant,
                "params_file": model_file,
                "params_sha256": file_sha256(model_file) if model_file else None,
                "protocol_sha256": shared["protocol_sha256"],
                "vexat_initialiser": vexat_initialiser,
            }
            factor = force_scale(model_file, common["params_sha256"]) if scale_forces else 1.0
            for force in forces_N:
                force = float(force) * factor if factor != 1.0 else float(force)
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
            if include_fig3 and model_file is None and model in FIT_MODELS:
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


@functools.lru_cache(maxsize=32)
def waveforms(
    seed: int,
    variant: str,
    amplitudes_mm: tuple[float, ...] = AMPLITUDES_MM,
    bandwidths_hz: tuple[float, ...] = BANDWIDTHS_HZ,
):
    """The Kirsch waveforms of a protocol variant (cached per process).

    Parameters
    ----------
    seed : int
        Seed of the shared base vector.
    variant : {"reference", "paper"}
        Protocol variant (:data:`VARIANT_SETTINGS`).
    amplitudes_mm, bandwidths_hz : tuple of float, optional
        The grid to build; by default the nine waveforms of the paper (0.4/0.8/1.6 mm ×
        15/35/90 Hz). Every waveform depends only on the seed, the variant and its own
        amplitude and bandwidth, so a waveform is the same whichever grid it is built in.

    Returns
    -------
    perturbations.WaveformSet
    """
    import perturbations

    vs = VARIANT_SETTINGS[variant]
    return perturbations.reference_waveforms(
        seed=seed,
        fs_hz=FS_HZ,
        n_samples=N_SAMPLES,
        padding=PADDING,
        amplitudes_mm=tuple(amplitudes_mm),
        bandwidths_hz=tuple(bandwidths_hz),
        variant=vs["waveform_variant"],
        time_grid_kind=vs["time_grid"],
        derivative=vs["derivative"],
    )


@functools.lru_cache(maxsize=16)
def parameters(
    model: str,
    tendon: str,
    fit: str,
    params_file: str | None = None,
    params_sha256: str | None = None,
):
    """The parameter set of one trial: a preset, or one derived from a user TOML file.

    A user file is used exactly as written for its own model and tendon. For the other
    model/tendon combinations of the study, the set is the file's muscle with that model's and
    tendon's normalised cat soleus defaults (:func:`vexatlab.fitting.architecture.
    muscle_from_architecture` on the file's five architectural numbers, activation time
    constants and tendon strain), and then every value of the file that differs from the
    defaults of its own model and tendon (its edits, :func:`params_file_use`): all of them for
    the same model with the other tendon, those of ``[architecture]``, ``[activation]`` and
    ``[curve_settings]`` for another model (whose ``[sarcomere]`` defaults are its own; the
    commands warn about the values not used). So one file is one muscle: a file made by
    ``muscle new`` gives each tendon the cat soleus's own fit for that tendon, and a value
    edited in the file is used by every trial it applies to. A file of another schema (De
    Groote, EHTM) serves its own model only; its other tendon takes every value of the file
    (:func:`vexatlab.simulate.for_tendon`: the set then states the tendon that runs). An
    OpenSim muscle (a hill file
    with an ``[opensim]`` table) keeps OpenSim's curves for the Hill model's other tendon.
    With ``params_sha256`` (the trial specification's) the file must still have that content,
    else ``ValueError``: a trial never runs on a file other than the one that named it; the
    hash also keys this function's cache.
    """
    if params_file:
        from vexatlab.params import MuscleParameters
        from vexatlab.simulate import for_tendon

        if params_sha256 is not None and file_sha256(params_file) != params_sha256:
            raise ValueError(
                f"params file {params_file!r} changed after the trial specifications were "
                "built (its sha256 differs); rerun the study"
            )

        user = registry.load_parameters(params_file)
        if not isinstance(user, MuscleParameters):
            # its own model only (check_params_file); the other tendon with every value of
            # the file, and a set that states its tendon says the one that runs
            registry.get(model).check_parameters(user, tendon)
            return for_tendon(user, tendon)[0]
        if user.model == model and user.tendon == tendon:
            return user
        if user.opensim is not None and model == "hill":
            # an OpenSim muscle keeps OpenSim's curves with the other tendon (OpenSim's
            # parameter updates for that tendon follow from the [opensim] table)
            return user.replace(tendon=tendon, name=f"{user.name} ({tendon} tendon)")
        if not issubclass(registry.get(model).parameter_type, MuscleParameters):
            raise ValueError(
                f"{params_file}: a muscle parameter file cannot parameterise model {model!r}"
            )
        derived, carried, _unused = _muscle_for(user, model, tendon)
        return _with_values(derived, carried)
    spec = registry.get(model)
    if model in FIT_MODELS:
        from vexatlab.presets import cat_soleus

        return cat_soleus(tendon=tendon, fit=fit, model=model)
    return spec.default_parameters(tendon)


#: The tables of a muscle file whose edits carry over to another model's set (the
#: ``[sarcomere]`` defaults differ between the VEXAT and the Hill sets, so its edits do not).
SHARED_SECTIONS = ("architecture", "activation", "curve_settings")
MUSCLE_SECTIONS = ("architecture", "sarcomere", "activation", "curve_settings")
_MUSCLE_FLAGS = ("use_calibrated_curves", "use_wlc_titin")


def _from_architecture(user, model: str, tendon: str, name: str):
    from vexatlab.fitting.architecture import muscle_from_architecture

    arch, act = user.architecture, user.activation
    return muscle_from_architecture(
        arch.max_isometric_force_N,
        arch.optimal_fiber_length_m,
        arch.pennation_angle_rad,
        arch.max_contraction_velocity_lo_per_s,
        arch.tendon_slack_length_m,
        tendon=tendon,
        model=model,
        name=name,
        activation_time_constant_s=act.activation_time_constant_s,
        deactivation_time_constant_s=act.deactivation_time_constant_s,
        tendon_strain_at_one_norm_force=arch.tendon_strain_at_one_norm_force,
    )


def _edits(user) -> dict[tuple[str, str], tuple[Any, Any]]:
    """(table, key) -> (the file's value, the default of its model and tendon) for every value
    of a muscle file that differs from the normalised cat soleus defaults."""
    import dataclasses

    own = _from_architecture(user, user.model, user.tendon, user.name)
    out: dict[tuple[str, str], tuple[Any, Any]] = {}
    for section in MUSCLE_SECTIONS:
        mine, default = getattr(user, section), getattr(own, section)
        for f in dataclasses.fields(mine):
            a, b = getattr(mine, f.name), getattr(default, f.name)
            if a != b:
                out[(section, f.name)] = (a, b)
    for flag in _MUSCLE_FLAGS:
        if getattr(user, flag) != getattr(own, flag):
            out[("muscle", flag)] = (getattr(user, flag), getattr(own, flag))
    return out


def _muscle_for(user, model: str, tendon: str):
    """The set a muscle file gives (model, tendon) other than its own: (the defaults' set, the
    edits carried over, the edits not used); see :func:`parameters`."""
    derived = _from_architecture(
        user, model, tendon, f"{user.name} ({model}, {tendon} tendon, from the file)"
    )
    edits = _edits(user)
    if model == user.model:
        return derived, edits, {}
    carried = {k: v for k, v in edits.items() if k[0] in SHARED_SECTIONS}
    unused = {k: v for k, v in edits.items() if k[0] not in SHARED_SECTIONS}
    return derived, carried, unused


def _with_values(params, values: Mapping[tuple[str, str], tuple[Any, Any]]):
    import dataclasses

    top: dict[str, Any] = {}
    per_section: dict[str, dict[str, Any]] = {}
    for (section, key), (value, _default) in values.items():
        if section == "muscle":
            top[key] = value
        else:
            per_section.setdefault(section, {})[key] = value
    for section, kw in per_section.items():
        top[section] = dataclasses.replace(getattr(params, section), **kw)
    return dataclasses.replace(params, **top) if top else params


def params_file_use(params_file: str, models: Sequence[str], tendons: Sequence[str]) -> list[str]:
    """What a muscle file gives the trials of the models and tendons other than its own, one
    line each (the commands print them before any trial runs): which of its edited values
    (those that differ from the cat soleus defaults of its model and tendon) are used there,
    and which are not, and why. A file of another schema serves only its own model: a note
    for its other tendon (every value used); an OpenSim muscle keeps its curves (no line). A
    warning when no trial runs the file's own model and tendon (``--quick``'s elastic tendon
    on a rigid-tendon file)."""
    from vexatlab.params import MuscleParameters

    user = registry.load_parameters(params_file)
    own, stated = registry.model_of(user), getattr(user, "tendon", None)
    lines = []
    if stated is not None and own in models and stated not in tendons:
        lines.append(
            f"warning: {params_file} is a {own} {stated}-tendon set, and no {stated}-tendon "
            f"trial runs (tendons: {', '.join(tendons)}): no trial uses the file as written "
            f"(give --tendons {stated} to run it)"
        )
    if not isinstance(user, MuscleParameters):
        # its own model only: the other tendon takes every value of the file
        others = [t for t in tendons if t != stated] if stated and own in models else []
        lines.extend(
            f"note: {own} {t}-tendon trials: {params_file} is a {stated}-tendon set; they run "
            f"the {t} tendon with every other value of the file"
            for t in others
            if t in registry.get(own).tendons
        )
        return lines
    if user.opensim is not None:
        return lines
    for model in models:
        spec = registry.get(model)
        if not issubclass(spec.parameter_type, MuscleParameters):
            continue
        for tendon in tendons:
            if tendon not in spec.tendons or (model, tendon) == (user.model, user.tendon):
                continue
            _derived, carried, unused = _muscle_for(user, model, tendon)
            if not carried and not unused:
                continue  # an unedited file: the cat soleus defaults of that model and tendon
            where = f"{model} {tendon}-tendon trials"
            named = ", ".join(f"{k} = {v[0]!r}" for (_s, k), v in carried.items())
            lines.append(
                f"note: {where}: {params_file}'s architecture with the cat soleus {model} "
                f"{tendon}-tendon normalised defaults"
                + (f", and its edited values {named}" if named else "")
            )
            if unused:
                names = ", ".join(
                    f"{k} = {v[0]!r} (default {v[1]!r})" for (_s, k), v in unused.items()
                )
                lines.append(
                    f"warning: {where}: {params_file}'s values {names} are NOT used: they are "
                    f"{user.model} values, and the {model} set has its own [sarcomere] defaults "
                    f"(give --models {user.model}, or a {model} file, to use them)"
                )
    return lines


def reference_vexat_initial_state(
    params, activation: float, path_length_m: float, iterations: int = GREEDY_ITERATIONS
) -> tuple[np.ndarray, float]:
    """The elastic-tendon VEXAT initial state the reference's greedy search returns.

    Reference ``calcMillard2023VexatMuscleInfo`` with ``initializeState = 1`` (spec model.md
    §6, stage 1): a symmetric halving line-search over the fiber length along the tendon
    ℓ^M_AT, starting at ℓ^P/2 with step ℓ^P/4; each iteration tries best ± step (clamped to
    ℓ_AT,min = √eps), moves to a side only if it is strictly better than the current best and
    not worse than the other side, and halves the step; ``iterations`` halvings, no early exit.
    The objective is the magnitude of the along-tendon force residual with the titin segments
    balanced and the XE at its v̇^S = 0 strain (solved to convergence here; the reference does 2
    fixed-point iterations and a 100-step titin search, a difference of ~1e-10 m in the state
    for the spec's test vectors ET-A and ET-B). Only ℓ̇^P(0) = 0 is supported (the reference
    Kirsch waveforms have x′(0) = 0 exactly), so the inner velocity search has the single
    candidate 0.

    The search is greedy: at the Kirsch operating point it finds the equilibrium up to the 7.5 N
    target (activation ≈0.35) but locks onto the slack-tendon branch (tendon force ≈0.02 N,
    fiber at ≈1.06–1.08 ℓo) from 8.5 N on (spec §8 item 23). The simulation then starts with a
    fast force transient that the time-domain VAF counts.

    Returns
    -------
    (state, residual_N) : tuple
        [ℓ^M, v^S_H, ℓ^S_H, ℓ^1_H] (m, m/s) and the force residual of that state [N].
    """
    from vexatlab.models import vexat as _vx
    from vexatlab.models.initialisation import vexat_candidate

    sysm = _vx.build_vexat_system(params, "elastic")
    if not sysm.elastic_tendon:
        raise ValueError("the greedy reference initialiser is for the elastic-tendon VEXAT model")
    c, bank = sysm.constants, sysm.curves
    a = min(max(float(activation), float(c[_vx.C_AMIN])), 1.0)
    lp = float(path_length_m)
    lat_min = math.sqrt(np.finfo(float).eps)
    x = np.empty(4)

    def err(lat: float) -> float:
        return abs(vexat_candidate(max(lat, lat_min), a, lp, 0.0, c, bank, x))

    best, step = 0.5 * lp, 0.25 * lp
    e_best = err(best)
    for _ in range(int(iterations)):
        left, right = max(best - step, lat_min), best + step
        e_left, e_right = err(left), err(right)
        if e_left < e_best and e_left <= e_right:
            best, e_best = left, e_left
        elif e_right < e_best and e_right <= e_left:
            best, e_best = right, e_right
        step *= 0.5
    r = vexat_candidate(best, a, lp, 0.0, c, bank, x)
    return x.copy(), float(r * c[_vx.C_FISO])


def preload(specs: Iterable[Mapping[str, Any]]) -> None:
    """Import what a trial imports and build the specs' waveforms in this process.

    Called before a pool of worker processes forks (``run_trials(warm_up=...)``): the workers
    then inherit both, where each of them would otherwise import ``sysid`` (about 2 s) and
    build the same waveforms again.
    """
    import sysid  # noqa: F401

    keys = {(int(s["seed"]), str(s["variant"]), float(s["amplitude_mm"]),
             float(s["bandwidth_hz"])) for s in specs}  # fmt: skip
    if len(keys) > waveforms.cache_info().maxsize:
        return  # a seed ensemble: the workers' caches could not hold them all either
    for seed, variant, amp, bw in sorted(keys):
        waveforms(seed, variant, (amp,), (bw,))


def run_trial(spec: Mapping[str, Any]) -> TrialResult:
    """Simulate and analyse one trial (module-level so that worker processes can run it)."""
    params = parameters(
        spec["model"], spec["tendon"], spec["fit"], spec.get("params_file"),
        spec.get("params_sha256"),
    )  # fmt: skip
    return run_trial_with(spec, params)


def run_trial_with(spec: Mapping[str, Any], params: Any) -> TrialResult:
    """:func:`run_trial` on a given parameter set (a sweep's point); ``spec`` supplies the
    model, tendon, amplitude, bandwidth, target force, seed and variant."""
    import sysid
    from vexatlab.protocols import operating_point
    from vexatlab.simulate import simulate

    model, tendon = spec["model"], spec["tendon"]
    vs = VARIANT_SETTINGS[spec["variant"]]
    # this trial's own waveform, so that any amplitude/bandwidth grid of trial_specs is served
    amp, bw = float(spec["amplitude_mm"]), float(spec["bandwidth_hz"])
    wave_set = waveforms(int(spec["seed"]), spec["variant"], (amp,), (bw,))
    wave = wave_set.get(amp, bw)
    held = operating_point(model, params, tendon, spec["target_force_N"])
    path0_m, activation = held.path_length_m, held.excitation
    own = getattr(params, "opensim", None)  # an OpenSim muscle runs with its own damping
    if own is not None:
        damping = own.effective_fiber_damping
    else:
        damping = HILL_FIBER_DAMPING_ELASTIC if tendon == "elastic" else 0.0
    initialiser = spec.get("vexat_initialiser", vs["vexat_initialiser"])
    if initialiser not in VEXAT_INITIALISERS:
        raise ValueError(
            f"vexat_initialiser = {initialiser!r}; allowed {', '.join(VEXAT_INITIALISERS)}"
        )
    initial_state, init_residual_N = None, 0.0
    if model == "vexat" and tendon == "elastic" and initialiser == "greedy":
        if wave.velocity_m_per_s[0] != 0.0:
            raise ValueError(
                "the greedy VEXAT initialiser needs a zero path velocity at t = 0; got "
                f"{wave.velocity_m_per_s[0]!r} m/s"
            )
        initial_state, init_residual_N = reference_vexat_initial_state(
            params, activation, path0_m + wave.length_m[0]
        )
    sim = simulate(
        model,
        params,
        wave_set.time_s,
        path0_m + wave.length_m,
        wave.velocity_m_per_s,
        excitation=activation,
        hill_fiber_damping=damping,
        initial_state=initial_state,
        tendon=tendon,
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
    result = _trial_result(force_N, activation, wave, wave_set.time_s, analysis)
    result.row["initial_residual_N"] = float(init_residual_N)
    miss = force_miss(force_N[-1], spec["target_force_N"])
    if miss is not None and result.row["status"] == "ok":
        result.row["status"], result.row["error"] = "failed", miss
    return result


def force_miss(realised_N: float, target_N: float) -> str | None:
    """Why a trial's realised force is not its target (None when it is within
    :data:`FORCE_TOLERANCE`): the impedance of a muscle depends on its force, so a trial that
    holds another force than the one asked measures another operating point."""
    error = abs(float(realised_N) - float(target_N)) / float(target_N)
    if math.isfinite(error) and error <= FORCE_TOLERANCE:
        return None
    return (
        f"the realised force F_end = {float(realised_N):.4g} N misses the target "
        f"{float(target_N):.4g} N by {100.0 * error:.1f} % (allowed "
        f"{100 * FORCE_TOLERANCE:g} %): the model cannot hold this force at the Kirsch "
        "operating point"
    )


def _trial_result(force_N, activation, wave, time_s, analysis) -> TrialResult:
    frf, band, fit = analysis.frf, analysis.band, analysis.fit
    ok = bool(analysis.ok) and fit is not None
    stiffness = fit.stiffness_N_per_m if ok else float("nan")
    damping = fit.damping_Ns_per_m if ok else float("nan")
    if ok and not (math.isfinite(stiffness) and math.isfinite(damping)):
        ok, reason = False, f"the fit returned K = {stiffness!r} N/m, B = {damping!r} N s/m"
    else:
        reason = "" if ok else f"no fit: {analysis.reason}"
    row = {
        "nominal_force_N": float(force_N[-1]),
        "activation": float(activation),
        "stiffness_N_per_m": float(stiffness),
        "damping_Ns_per_m": float(damping),
        "vaf": float(analysis.vaf_time) if ok else float("nan"),
        "band_lo_hz": float(band.lo_hz) if ok else float("nan"),
        "band_hi_hz": float(band.hi_hz) if ok else float("nan"),
        # a trial without a finite K and B is a failed trial (it has no result)
        "status": "ok" if ok else "failed",
        "error": reason,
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
