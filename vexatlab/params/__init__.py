"""Parameter sets: architecture, normalised constants, activation, curves, TOML I/O."""

from vexatlab.params.architecture import Architecture
from vexatlab.params.curves import CURVE_NAMES
from vexatlab.params.muscle import MuscleParameters
from vexatlab.params.sarcomere import ActivationParameters, CurveSettings, SarcomereParameters

__all__ = [
    "CURVE_NAMES",
    "ActivationParameters",
    "Architecture",
    "CurveSettings",
    "MuscleParameters",
    "SarcomereParameters",
    "from_architecture",
]


def from_architecture(
    max_isometric_force_N: float,
    optimal_fiber_length_m: float,
    pennation_angle_rad: float,
    max_contraction_velocity_lo_per_s: float,
    tendon_slack_length_m: float,
    tendon: str = "elastic",
    name: str = "muscle",
) -> MuscleParameters:
    """A VEXAT muscle from the five Hill-model architectural parameters.

    Every normalised parameter (sarcomere, crossbridge, titin, ECM, f^PE, f^V, tendon shape,
    activation) takes the cat-soleus default of Table 1 F–I for the chosen tendon model (the
    Kirsch Fig. 12 crossbridge fit) — the paper's "same number of parameters as a Hill
    model".

    Parameters
    ----------
    max_isometric_force_N : float
        f_o^M, [N].
    optimal_fiber_length_m : float
        ℓ_o^M, [m].
    pennation_angle_rad : float
        α_o, [rad], in [0, π/2).
    max_contraction_velocity_lo_per_s : float
        v_max, [ℓ_o/s].
    tendon_slack_length_m : float
        ℓ_s^T, [m].
    tendon : {"elastic", "rigid"}
        Tendon model (selects the ET or RT cat defaults).
    """
    import dataclasses

    from vexatlab.presets import cat_soleus

    base = cat_soleus(tendon=tendon, fit="fig12", model="vexat")
    arch = dataclasses.replace(
        base.architecture,
        max_isometric_force_N=max_isometric_force_N,
        optimal_fiber_length_m=optimal_fiber_length_m,
        pennation_angle_rad=pennation_angle_rad,
        max_contraction_velocity_lo_per_s=max_contraction_velocity_lo_per_s,
        tendon_slack_length_m=tendon_slack_length_m,
    )
    return dataclasses.replace(base, name=name, architecture=arch, notes="from_architecture")
