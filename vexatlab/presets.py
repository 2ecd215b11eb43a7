"""Parameter-set presets: cat soleus (elastic/rigid tendon, VEXAT/Hill) and rabbit psoas fibril.

Values are the full-precision dumps of the reference implementation's construction routines
(spec ``parameters/*.csv``, model.md §5). Where the reference code and the paper's tables
disagree, the presets follow the code (see each function's Notes).
"""

from __future__ import annotations

from vexatlab.params.architecture import Architecture
from vexatlab.params.muscle import MuscleParameters
from vexatlab.params.sarcomere import ActivationParameters, CurveSettings, SarcomereParameters

__all__ = [
    "CAT_SOLEUS_ARCHITECTURE",
    "PRESET_NAMES",
    "by_name",
    "cat_soleus",
    "cat_soleus_sarcomere",
    "rabbit_psoas_fibril",
]

# --- cat soleus (parameters/vexat_et.csv etc.) ---------------------------------------------

CAT_SOLEUS_ARCHITECTURE = Architecture(
    max_isometric_force_N=21.498134256437858,
    optimal_fiber_length_m=0.042857142857142858,
    pennation_angle_rad=0.12217304763960307,
    max_contraction_velocity_lo_per_s=4.6500000000000004,
    tendon_slack_length_m=0.030451127819548875,
    tendon_strain_at_one_norm_force=0.04583333333333333,
    tendon_damping_linear_s=0.056500000000000002,
    tendon_damping_constant=0.0,
    numerical_damping=0.0001,
)

_CAT_SARCOMERE_COMMON = dict(
    actin_length_norm=0.46185567010309275,
    myosin_half_length_norm=0.32989690721649489,
    myosin_bare_half_length_norm=0.017525773195876282,
    z_line_length_norm=0.020618556701030931,
    zero_force_length_norm=0.52371134020618559,
    t12_length_norm=0.041237113402061862,
    igd_fixed_length_norm=0.32989690721649489,
    ecm_fraction=0.56000000000000005,
    titin_curves_attachment_point=0.5,
    igp_stretch_rate=0.17664954664797003,
    pevk_stretch_rate=0.26619912943651025,
    igd_free_stretch_rate=0.057151323915519692,
    igp_contour_length_norm=0.62385321100917424,
    pevk_contour_length_norm=0.30316330275229358,
    igd_free_contour_length_norm=0.20183486238532111,
    number_of_igp_domains=60.5137614678899,
    number_of_pevk_residues=1934.6605504587153,
    number_of_igd_domains=19.577981651376145,
    optimal_sarcomere_length_um=2.4249999999999998,
    crossbridge_cycling_damping=1.0,
    sliding_time_constant_s=0.001,
    low_activation_threshold=0.050000000000000003,
    low_activation_gain=1000.0,
    force_velocity_calibration_factor=0.94999999999999996,
    titin_actin_damping_passive=0.10000000000000001,
    titin_activation_threshold=0.10000000000000001,
    smooth_step_radius=0.01,
    ecm_damping_norm=0.0,
    scale_ecm=1.0,
    scale_titin_proximal=1.0,
    scale_titin_distal=1.0,
    titin_failure_force_norm=5.1399999999999997,
)

# crossbridge fits: (tendon, fit) -> (k~x, beta~x)
_CAT_XE = {
    ("elastic", "fig12"): (49.113862541214516, 0.34656281546514817),
    ("rigid", "fig12"): (41.797440079735885, 0.33820429414283265),
    ("elastic", "fig3"): (74.499109420042871, 0.15468125660787946),
    ("rigid", "fig3"): (59.07780950597094, 0.15336331387892668),
}
_CAT_XE_DEFAULT = (47.899999999999999, 0.34999999999999998)  # defaultFelineSoleus (Hill sets)

# f^PE settings: ET from the HL2002 lsqnonlin fit, RT from the rigid-to-elastic refit (dumps)
_CAT_PASSIVE = {
    "elastic": (0.8715245892458412, 1.3865771956724904, 3.883098493328037),
    "rigid": (0.86765955802638928, 1.4189794628323027, 3.558014377507122),
}

_CAT_ACTIVATION = ActivationParameters(
    activation_time_constant_s=0.113, deactivation_time_constant_s=0.14199999999999999
)


#: The two cat soleus sets of :func:`cat_soleus`.
CAT_SETS = ("fitted", "default-feline-soleus")


def _cat_set(model: str, cat_set: str | None) -> str:
    """The set a model gets: ``cat_set`` if given, else ``defaultFelineSoleus`` for the Hill
    model (the set the reference runs it with) and the fitted set for any other."""
    if cat_set is None:
        return "default-feline-soleus" if model == "hill" else "fitted"
    _check("cat_set", cat_set, CAT_SETS)
    return cat_set


def cat_soleus_sarcomere(
    tendon: str = "elastic", fit: str = "fig12", model: str = "vexat", cat_set: str | None = None
) -> SarcomereParameters:
    """Normalised sarcomere constants of the cat soleus presets (see :func:`cat_soleus`)."""
    if _cat_set(model, cat_set) == "default-feline-soleus":
        kx, bx = _CAT_XE_DEFAULT
        beta_a, q = 65.0, 0.5
    else:
        kx, bx = _CAT_XE[(tendon, fit)]
        # dumps: 71.85546875 for both tendons; the paper gives 77.7 for the rigid tendon
        beta_a = 71.85546875 if tendon == "elastic" else 77.7
        q = 0.625
    return SarcomereParameters(
        **_CAT_SARCOMERE_COMMON,
        crossbridge_stiffness_norm=kx,
        crossbridge_damping_norm=bx,
        titin_actin_damping_active_max=beta_a,
        pevk_actin_attachment_point=q,
        titin_actin_bond_min_length_norm=_CAT_PASSIVE[tendon][0],
    )


def _cat_curve_settings(tendon: str) -> CurveSettings:
    zero, toe, k_toe = _CAT_PASSIVE[tendon]
    return CurveSettings(
        fv_at_half_vmax=0.126,
        fv_at_low_eccentric=1.3999999999999999,
        fv_at_max_eccentric=1.5499999999999998,
        passive_length_zero_norm=zero,
        passive_length_toe_norm=toe,
        passive_k_toe=k_toe,
        passive_force_toe_norm=1.0,
        passive_k_zero=0.0001220703125,
        passive_k_low=0.20000000000000001,
        passive_curviness=0.75,
    )


def _title(model: str) -> str:
    """The model's label in a set's name (``VEXAT``, ``Hill``; another model's name as it is)."""
    return {"vexat": "VEXAT", "hill": "Hill"}.get(model, model)


def _check(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} = {value!r}; allowed values: {', '.join(allowed)}")


def cat_soleus(
    tendon: str = "elastic", fit: str = "fig12", model: str = "vexat", cat_set: str | None = None
) -> MuscleParameters:
    """Cat soleus parameter set (spec model.md §5.1–5.2, ``parameters/*.csv``).

    Parameters
    ----------
    tendon : {"elastic", "rigid"}
        Elastic-tendon (ET) or rigid-tendon (RT) model.
    fit : {"fig12", "fig3"}
        Crossbridge (XE) stiffness/damping fitted to Kirsch Fig. 12 (Tables 4/5, Figs 7, 8) or
        Kirsch Fig. 3 (Figs 6, 16). Ignored for the ``default-feline-soleus`` set.
    model : str
        The registered model on this schema the set is for (its ``model`` field).
    cat_set : {"fitted", "default-feline-soleus"}, optional
        The fitted set (the VEXAT's Kirsch crossbridge fit, calibrated curves) or the
        ``defaultFelineSoleus`` / ``_RT`` set (same architecture, tendon and f^PE, uncalibrated
        f^L and f^V, XE defaults k̃x = 47.9, β̃x = 0.35, β_A = 65, Q = 0.5). Default: the set
        the reference runs the model with (``defaultFelineSoleus`` for Hill, else fitted);
        each model states its own (``MuscleModel.cat_soleus_set``).

    Returns
    -------
    MuscleParameters

    Notes
    -----
    Departures from the paper's tables, following the reference code:

    * A_o (titin activation saturation) = 0.1 (Tables 1/6 say 0.05).
    * Titin curves are built with Q = 0.5 although Q = 0.625 is stored (the fitted Q never
      reaches the curves, spec §8 item 1); their toe force is 0.5(1 − P) = 0.22, not 1 − P.
    * β_A^PEVK = 71.85546875 for the elastic tendon (the dump; the paper prints 71.9) and
      77.7 for the rigid tendon (paper §3.2; the dump repeats the ET value).
    * The rigid-tendon f^PE uses the dumped refit values (normLengthZero, normLengthToe,
      kToe of ``vexat_rt.csv``) rather than re-running the ``lsqnonlin`` fit.
    * The tendon stiffness k_iso = 30 is per tendon strain (f_o^M/ℓ_s^T).
    """
    _check("tendon", tendon, ("elastic", "rigid"))
    _check("fit", fit, ("fig12", "fig3"))
    chosen = _cat_set(model, cat_set)
    label = "ET" if tendon == "elastic" else "RT"
    if chosen == "default-feline-soleus":
        name, fit_label = f"cat soleus {_title(model)} {label} (defaultFelineSoleus)", "default"
    else:
        name, fit_label = f"cat soleus {_title(model)} {label} (Kirsch {fit})", fit
    return MuscleParameters(
        name=name,
        tendon=tendon,
        fit=fit_label,
        architecture=CAT_SOLEUS_ARCHITECTURE,
        sarcomere=cat_soleus_sarcomere(tendon, fit, model, chosen),
        activation=_CAT_ACTIVATION,
        curve_settings=_cat_curve_settings(tendon),
        model=model,
        use_calibrated_curves=chosen == "fitted",
        use_wlc_titin=False,
        notes="reference implementation values (branch elife2023); see cat_soleus docstring",
    )


# --- rabbit psoas fibril (spec §5.3) --------------------------------------------------------

_RABBIT_OPT_SARCOMERE_UM = 2.46  # 2 z + 2 actin + 2 bare-half = 0.14 + 2.24 + 0.08
# human soleus titin (Trombitás 1998) reference: domain counts and the normalised stretch rates
# (dimensionless, shared by the proportionally scaled cat titin)
_HUMAN_TITIN_COUNTS = (68.0, 2174.0, 22.0)
_HUMAN_PEVK_STRETCH_RATE = 0.26619912943651025
_RABBIT_TITIN_COUNTS = (45.1, 695.0, 22.0)  # 0.7·(3300 kD) + 0.3·(3400 kD) isoforms
_IG_DOMAIN_LENGTH_UM = 25.0 / 1000.0
_PEVK_RESIDUE_LENGTH_UM = 0.38 / 1000.0


def _rabbit_titin() -> dict[str, float]:
    """Rabbit titin stretch rates and contour lengths, scaled from human soleus titin.

    The PEVK stretch rate scales with the ratio PEVK residues / Ig domains relative to human;
    the Ig remainder (½ − s_PEVK) is split between IgP and IgD by domain counts
    (``scaleTitinElongationFunction``, experiments.md (e)2).
    """
    n_igp, n_pevk, n_igd = _RABBIT_TITIN_COUNTS
    h_igp, h_pevk, h_igd = _HUMAN_TITIN_COUNTS
    s_pevk = _HUMAN_PEVK_STRETCH_RATE * (n_pevk / (n_igp + n_igd)) / (h_pevk / (h_igp + h_igd))
    ig = 0.5 - s_pevk
    lo = _RABBIT_OPT_SARCOMERE_UM
    return dict(
        igp_stretch_rate=ig * n_igp / (n_igp + n_igd),
        pevk_stretch_rate=s_pevk,
        igd_free_stretch_rate=ig * n_igd / (n_igp + n_igd),
        igp_contour_length_norm=n_igp * _IG_DOMAIN_LENGTH_UM / lo,
        pevk_contour_length_norm=n_pevk * _PEVK_RESIDUE_LENGTH_UM / lo,
        igd_free_contour_length_norm=n_igd * _IG_DOMAIN_LENGTH_UM / lo,
        number_of_igp_domains=n_igp,
        number_of_pevk_residues=n_pevk,
        number_of_igd_domains=n_igd,
    )


def rabbit_psoas_fibril(titin: str = "wlc") -> MuscleParameters:
    """Rabbit psoas fibril (Leonard, Joumaa & Herzog 2010), spec model.md §5.3.

    Parameters
    ----------
    titin : {"wlc", "linear"}
        ``"wlc"``: ``rabbitPsoasFibrilWLC`` (titin curves with the worm-like-chain extension,
        β_A = 65); ``"linear"``: ``tunedRabbitPsoasFibril`` (linear titin, β_A = 65 × 15 = 975).

    Notes
    -----
    Following the reference code, not Table 6:

    * The crossbridge values are the *cat rigid-tendon* fit (k̃x = 41.797…, β̃x = 0.338…),
      not 49.1 / 0.347, and the f^L calibration shift is −2/41.797.
    * P = 0.675 (not 0) and Q = 0.675; the titin toe force is 0.5(1 − P) = 0.1625 (Table 6
      0.163). The Leonard 2010 simulations switch the ECM off with ``scale_ecm = 0``
      (use ``p.replace(scale_ecm=0.0)``); the curves are still built with P = 0.675.
    * f^PE: slack 1.0, toe ℓ = 1.709923664 (where a line through Leonard's passive points
      reaches 0.5), f_toe = 1, k_toe = 2/width = 2.817204301 (Table 6: 0.31 and 0.870).
    * A_o = 0.1 (Table 6: 0.05). The architecture is a placeholder (f_o = 1 N, ℓ_o = 1 mm,
      α = 0, ℓ_s^T = 0; rigid tendon only).
    """
    _check("titin", titin, ("wlc", "linear"))
    um = _RABBIT_OPT_SARCOMERE_UM
    sarcomere = SarcomereParameters(
        actin_length_norm=1.12 / um,
        myosin_half_length_norm=0.5 * 1.63 / um,
        myosin_bare_half_length_norm=0.25 * 0.16 / um,
        z_line_length_norm=0.07 / um,
        zero_force_length_norm=1.27 / um,
        t12_length_norm=0.1 / um,
        igd_fixed_length_norm=0.5 * 1.63 / um,
        ecm_fraction=0.675,
        crossbridge_stiffness_norm=41.797440079735885,
        crossbridge_damping_norm=0.33820429414283265,
        titin_actin_damping_active_max=65.0 if titin == "wlc" else 65.0 * 15.0,
        titin_actin_bond_min_length_norm=1.0,
        pevk_actin_attachment_point=0.675,
        titin_curves_attachment_point=0.675,
        optimal_sarcomere_length_um=um,
        **_rabbit_titin(),
    )
    length_toe = 1.0 + (0.5 - 0.0) * (2.86 - 1.0) / (1.31 - 0.0)
    settings = CurveSettings(
        fv_at_half_vmax=0.1,
        fv_at_low_eccentric=1.3,
        fv_at_max_eccentric=1.45,
        passive_length_zero_norm=1.0,
        passive_length_toe_norm=length_toe,
        passive_k_toe=2.0 / (length_toe - 1.0),
    )
    architecture = Architecture(
        max_isometric_force_N=1.0,
        optimal_fiber_length_m=0.001,
        pennation_angle_rad=0.0,
        max_contraction_velocity_lo_per_s=4.5,
        tendon_slack_length_m=0.0,
    )
    name = "rabbitPsoasFibrilWLC" if titin == "wlc" else "tunedRabbitPsoasFibril"
    return MuscleParameters(
        name=f"rabbit psoas fibril ({name})",
        tendon="rigid",
        fit="fibril",
        architecture=architecture,
        sarcomere=sarcomere,
        activation=ActivationParameters(0.01, 0.04),
        curve_settings=settings,
        model="vexat",
        use_calibrated_curves=True,
        use_wlc_titin=titin == "wlc",
        notes="reference implementation values (branch elife2023); see docstring",
    )


#: CLI preset names -> factory.
PRESET_NAMES = (
    "cat-soleus-elastic",
    "cat-soleus-rigid",
    "rabbit-psoas-linear",
    "rabbit-psoas-wlc",
)


def by_name(name: str) -> MuscleParameters:
    """Preset by its CLI name (see :data:`PRESET_NAMES`)."""
    table = {
        "cat-soleus-elastic": lambda: cat_soleus("elastic"),
        "cat-soleus-rigid": lambda: cat_soleus("rigid"),
        "rabbit-psoas-linear": lambda: rabbit_psoas_fibril("linear"),
        "rabbit-psoas-wlc": lambda: rabbit_psoas_fibril("wlc"),
    }
    if name not in table:
        raise ValueError(f"preset = {name!r}; allowed values: {', '.join(PRESET_NAMES)}")
    return table[name]()


