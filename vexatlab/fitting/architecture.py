"""A complete parameter set from the five architectural numbers (paper §2, Table 1 F–I).

The VEXAT model has "the same number of parameters as a Hill model": a user supplies f_o^M,
ℓ_o^M, α_o, v_max and ℓ_s^T; every normalised constant (sarcomere geometry, crossbridge, titin,
ECM, f^PE, f^V, tendon shape, activation) takes the cat soleus value of the paper's fitted set
(Kirsch Fig. 12 crossbridge fit). The curves are normalised, so a muscle built from the cat
soleus's own five numbers *is* the cat soleus preset.

This wraps :func:`vexatlab.presets.cat_soleus` (for both the VEXAT and the Hill flavour of the
set) and optionally takes the activation time constants and the tendon strain at one normalised
force, which OpenSim models carry as well.

References
----------
Millard M., Franklin D. W., Herzog W. (2023) eLife 12:RP88344, Table 1.
"""

from __future__ import annotations

import dataclasses
import math

__all__ = ["muscle_from_architecture"]


def _positive(name: str, value: float, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r}; allowed: a number in (0, inf) {unit}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} = {value!r} is outside the allowed range (0, inf) {unit}")
    return v


def muscle_from_architecture(
    max_isometric_force_N: float,
    optimal_fiber_length_m: float,
    pennation_angle_rad: float,
    max_contraction_velocity_lo_per_s: float,
    tendon_slack_length_m: float,
    *,
    tendon: str = "elastic",
    model: str = "vexat",
    name: str = "muscle",
    activation_time_constant_s: float | None = None,
    deactivation_time_constant_s: float | None = None,
    tendon_strain_at_one_norm_force: float | None = None,
    notes: str = "",
):
    """Build a :class:`~vexatlab.params.MuscleParameters` from the five architectural numbers.

    Parameters
    ----------
    max_isometric_force_N : float
        f_o^M, [N], > 0.
    optimal_fiber_length_m : float
        ℓ_o^M, [m], > 0.
    pennation_angle_rad : float
        α_o, [rad], in [0, π/2).
    max_contraction_velocity_lo_per_s : float
        v_max, [ℓ_o/s], > 0.
    tendon_slack_length_m : float
        ℓ_s^T, [m], > 0 (the path offset also for a rigid tendon).
    tendon : {"elastic", "rigid"}
        Tendon model; selects the cat soleus ET or RT defaults (the RT set has its own f^PE
        and crossbridge fit).
    model : {"vexat", "hill"}
        Which flavour of the defaults: the fitted VEXAT set, or the ``defaultFelineSoleus``
        set used by the Hill model.
    name : str
        Name stored in the set.
    activation_time_constant_s, deactivation_time_constant_s : float, optional
        τ_A, τ_D, [s]; default the cat soleus 0.113 / 0.142 s.
    tendon_strain_at_one_norm_force : float, optional
        e_o^T, [-]; default the cat soleus 1.375/30.

    Raises
    ------
    ValueError
        Naming the field, the value and the allowed range.
    """
    from vexatlab.presets import cat_soleus

    if tendon not in ("elastic", "rigid"):
        raise ValueError(f"tendon = {tendon!r}; allowed values: elastic, rigid")
    from vexatlab.models import registry
    from vexatlab.params import MuscleParameters

    allowed = registry.names(MuscleParameters)
    if model not in allowed:
        raise ValueError(f"model = {model!r}; allowed values: {', '.join(allowed)}")
    f = _positive("max_isometric_force_N", max_isometric_force_N, "N")
    lo = _positive("optimal_fiber_length_m", optimal_fiber_length_m, "m")
    v = _positive("max_contraction_velocity_lo_per_s", max_contraction_velocity_lo_per_s, "lo/s")
    lts = _positive("tendon_slack_length_m", tendon_slack_length_m, "m")
    a = float(pennation_angle_rad)
    if not (math.isfinite(a) and 0.0 <= a < 0.5 * math.pi):
        raise ValueError(
            f"pennation_angle_rad = {pennation_angle_rad!r} is outside the allowed range "
            "[0, pi/2) rad"
        )
    base = cat_soleus(tendon=tendon, fit="fig12", model=model)
    arch_changes = dict(
        max_isometric_force_N=f,
        optimal_fiber_length_m=lo,
        pennation_angle_rad=a,
        max_contraction_velocity_lo_per_s=v,
        tendon_slack_length_m=lts,
    )
    if tendon_strain_at_one_norm_force is not None:
        e = _positive("tendon_strain_at_one_norm_force", tendon_strain_at_one_norm_force, "")
        arch_changes["tendon_strain_at_one_norm_force"] = e
    arch = dataclasses.replace(base.architecture, **arch_changes)
    act_changes = {}
    if activation_time_constant_s is not None:
        act_changes["activation_time_constant_s"] = _positive(
            "activation_time_constant_s", activation_time_constant_s, "s"
        )
    if deactivation_time_constant_s is not None:
        act_changes["deactivation_time_constant_s"] = _positive(
            "deactivation_time_constant_s", deactivation_time_constant_s, "s"
        )
    act = dataclasses.replace(base.activation, **act_changes)
    label = "ET" if tendon == "elastic" else "RT"
    note = (
        f"five architectural parameters + cat soleus {model.upper()} {label} normalised "
        "defaults (Table 1 F-I)"
    )
    return dataclasses.replace(
        base,
        name=name,
        architecture=arch,
        activation=act,
        notes=f"{note}; {notes}" if notes else note,
    )
