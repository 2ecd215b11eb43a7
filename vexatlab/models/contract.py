"""The model contract: what one model module states about itself.

A model is one module in :mod:`vexatlab.models` that defines a subclass of :class:`Model` (its
Python side: name, tendons, states, outputs, parameter schema, packing, initial state, operating
point) and two numba-compiled kernels with the signatures below (its compiled side), plus one
line in :mod:`vexatlab.models.registry`. The simulator, the experiments, the study runner, the
CLI and the reports take models from the registry only; none of them knows a model's packed
layout or kind number.

Compiled kernels (allocation-free, ``@njit(cache=True, _nrt=False)``)::

    evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off) -> None
    jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp) -> bool

* ``y`` / ``dy``: the whole system state and its derivative; the model's own states start at
  index ``off`` (the activation, if the model has activation dynamics, is ``y[0]``), and a
  model writes only ``dy[off:off + n_states]``;
* ``a``: the activation, already clamped to [a_min, 1] (for a model without activation
  dynamics: the excitation, clamped to [0, 1]);
* ``lp``, ``dlp``: the path length ℓ^P [m] and velocity ℓ̇^P [m/s] at this time;
* ``c``, ``bank``: the packed constants and curve bank of :meth:`Model.pack`;
* ``out``: the outputs of :attr:`Model.output_names`, written only if ``want_outputs``;
* ``cache``: a NaN-initialised scratch array of :attr:`Model.cache_size` slots per trial (or
  empty): curve evaluations and warm starts the model may keep between calls;
* ``jacobian`` writes ∂(dy)/∂(model states) into the model's block of ``J`` (rows and columns
  ``off..``), and ∂(dy)/∂a, ∂(dy)/∂ℓ^P, ∂(dy)/∂ℓ̇^P into ``dfda``, ``dfdlp``, ``dfddlp``;
  returning False means "no analytic Jacobian here" and the integrator uses finite
  differences. A model without an analytic Jacobian returns False always.

The worked example is :mod:`vexatlab.models.spring_damper` (no states, no activation, no
curves).

Capabilities: what experiments ask of a model. A model declares the names of
:data:`CAPABILITIES` it serves in :attr:`Model.capabilities` (``CORE_CAPABILITIES | {...}``)
and implements the methods they name (``muscle_architecture``: ℓo, f_o, v_max, the fibre along
the tendon, the tendon at a force, the isometric fibre force; ``force_length_curve``,
``force_velocity_curve``, ``titin_actin``, ``curve_calibration``, ``architecture_scaling``);
standard outputs it writes under other names are mapped by :attr:`Model.output_aliases`. Each
experiment states what it ``REQUIRES`` (``vexatlab.experiments.*.REQUIRES``):

====================  =====================================================================
experiment            requires (besides the core: path in, tendon force and impedance out)
====================  =====================================================================
kirsch1994            the core only (``operating_point``)
herzog-leonard-2002   activation, muscle_architecture
ramp-impedance        activation, muscle_architecture
force-length          activation, muscle_architecture, fiber_length, fiber_force,
                      force_length_curve (curve_calibration: also run uncalibrated)
force-velocity        activation, muscle_architecture, fiber_length, fiber_velocity,
                      force_velocity_curve (curve_calibration: also run uncalibrated)
leonard-2010          activation, muscle_architecture, fiber_length, fiber_force, a rigid
                      tendon and a fibril set (the MuscleParameters schema or
                      architecture_scaling); optional: titin_actin (slip-off),
                      active_fiber_force (the end of the active force)
====================  =====================================================================

A model without a requirement is listed "not applicable: MODEL has no QUANTITY"
(:func:`not_applicable_reason`); a method it does not implement raises :class:`NotApplicable`.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

#: Unit suffixes of quantity names (``_m`` → m, ...), longest first; used to print units.
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_Ns_per_m", "N·s/m"),
    ("_N_per_m", "N/m"),
    ("_m_per_s2", "m/s²"),
    ("_m_per_s", "m/s"),
    ("_lo_per_s", "ℓo/s"),
    ("_per_s", "1/s"),
    ("_rad", "rad"),
    ("_deg", "deg"),
    ("_norm", "normalised"),
    ("_hz", "Hz"),
    ("_um", "µm"),
    ("_kg", "kg"),
    ("_N", "N"),
    ("_m", "m"),
    ("_s", "s"),
)


def unit_of(name: str) -> str:
    """The unit a quantity name carries in its suffix (``""`` when it has none)."""
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return ""


@dataclass(frozen=True)
class ActivationConstants:
    """Activation dynamics: by default the first-order rule (reference
    ``calcFirstOrderActivationDerivative``); ``rule`` selects another of
    :mod:`vexatlab.models.activation` (``ACTIVATION_DEGROOTE2016``: OpenSim's
    ``DeGrooteFregly2016Muscle`` rule, with ``smoothing`` its tanh steepness)."""

    activation_time_constant_s: float
    deactivation_time_constant_s: float
    minimum_activation: float
    rule: int = 0
    smoothing: float = 0.0


@dataclass(frozen=True)
class PackedModel:
    """What the compiled kernels of one model need for one trial.

    Attributes
    ----------
    constants : numpy.ndarray
        float64[k], the model's packed constants (layout private to the model module).
    curves : numpy.ndarray
        float64[n_curves, packed_size] curve bank (``(0, 1)`` for a model without curves).
    n_states : int
        Number of model states (activation excluded).
    activation : ActivationConstants or None
        The activation dynamics, or None for a model without them.
    activation_dynamics : bool
        False: the activation is the excitation clamped to [a_min, 1] (``activation`` then
        gives only a_min; OpenSim's ``ignore_activation_dynamics``). Default True.
    """

    constants: np.ndarray
    curves: np.ndarray
    n_states: int
    activation: ActivationConstants | None
    activation_dynamics: bool = True

    @property
    def has_activation_state(self) -> bool:
        """Whether y[0] is an activation state."""
        return self.activation is not None and self.activation_dynamics


@dataclass(frozen=True)
class CurveFunction:
    """One of a model's normalised curves, for tables and figures (``vexatlab curves``).

    Attributes
    ----------
    name : str
        The role's name, as the muscle presets name it (``active_force_length``,
        ``fiber_force_length``, ``force_velocity``, ``tendon_force_length``).
    x_label, value_label : str
        Axis labels with units (e.g. ``"ℓ^M/ℓo [1]"``).
    domain : tuple of float
        The x range to tabulate.
    evaluate : Callable[[float], tuple[float, float]]
        x -> (value, d value/d x).
    """

    name: str
    x_label: str
    value_label: str
    domain: tuple[float, float]
    evaluate: Callable[[float], tuple[float, float]]


#: The capabilities every model has by the contract itself (its inputs, its required outputs
#: and :meth:`Model.operating_point`).
CORE_CAPABILITIES: frozenset[str] = frozenset(
    {"path_input", "tendon_force", "impedance", "operating_point"}
)

#: Every capability name an experiment may ask for (:attr:`Model.capabilities`) and what a model
#: that declares it promises. Experiments ask for these, never for model names; a model that
#: lacks one is "not applicable: MODEL has no <QUANTITY>" (:data:`CAPABILITY_QUANTITY`).
CAPABILITIES: Mapping[str, str] = {
    "path_input": "takes the path length ℓ^P [m] and velocity ℓ̇^P [m/s] (every model)",
    "tendon_force": "writes the output tendon_force_N (every model)",
    "impedance": "writes musculotendon_stiffness_N_per_m and musculotendon_damping_Ns_per_m "
    "(every model)",
    "operating_point": "Model.operating_point: a static hold at a target force (every model)",
    "activation": "its force responds to the excitation u(t) (activation dynamics, or a = u)",
    "muscle_architecture": "Model.optimal_fiber_length_m, max_isometric_force_N, "
    "max_contraction_velocity_lo_per_s, fiber_length_along_tendon_m, tendon_length_m and "
    "isometric_fiber_force_norm: the scales and static geometry experiments build paths from",
    "fiber_length": "writes fiber_length_m, the fibre (CE) length ℓ^M (an own output or an "
    "entry of Model.output_aliases)",
    "fiber_velocity": "writes fiber_velocity_m_per_s, the fibre (CE) velocity ℓ̇^M",
    "fiber_force": "writes fiber_force_N, the active + passive fibre force along the fibre",
    "active_fiber_force": "writes active_force_N, the active (contractile) fibre force",
    "force_length_curve": "Model.active_force_length_curve and active_force_length_domain_norm: "
    "the embedded active force-length relation f^L(ℓ^M/ℓo)",
    "force_velocity_curve": "Model.force_velocity_curve: the embedded force-velocity relation "
    "f^V(ℓ̇^M/(ℓo v_max))",
    "titin_actin": "a titin segment state titin1_length_half_m and Model.titin_actin_lengths_norm "
    "(actin and T12 lengths): the titin-actin bond's slip-off",
    "curve_calibration": "Model.uncalibrated(params): the same set with its uncalibrated f^L and "
    "f^V (VEXAT model.md §7)",
    "architecture_scaling": "Model.with_architecture(params, ...): the set rescaled to another "
    "fibre length, maximum force, tendon slack length, pennation and v_max",
}

#: capability -> the quantity a model without it "has no" (the not-applicable reason).
CAPABILITY_QUANTITY: Mapping[str, str] = {
    "path_input": "path-length input",
    "tendon_force": "tendon force output",
    "impedance": "impedance outputs",
    "operating_point": "static operating point",
    "activation": "activation (its force does not respond to the excitation)",
    "muscle_architecture": "muscle architecture (optimal fibre length, maximum force, fibre "
    "geometry, tendon length)",
    "fiber_length": "fibre length output",
    "fiber_velocity": "fibre velocity output",
    "fiber_force": "fibre force output",
    "active_fiber_force": "active fibre force output",
    "force_length_curve": "embedded active force-length curve",
    "force_velocity_curve": "embedded force-velocity curve",
    "titin_actin": "titin-actin bond (titin segment state)",
    "curve_calibration": "calibrated/uncalibrated curve choice",
    "architecture_scaling": "architecture scaling (Model.with_architecture)",
}


class NotApplicable(ValueError):
    """A model cannot serve what is asked of it (the message: "MODEL has no QUANTITY")."""


def missing_capabilities(model: Model, requires: frozenset[str] | set[str]) -> list[str]:
    """The capabilities of ``requires`` that ``model`` does not declare, in sorted order.

    Raises
    ------
    ValueError
        If ``requires`` names a capability that is not in :data:`CAPABILITIES`.
    """
    unknown = sorted(set(requires) - set(CAPABILITIES))
    if unknown:
        allowed = ", ".join(CAPABILITIES)
        raise ValueError(f"unknown capability name(s) {unknown}; allowed: {allowed}")
    return sorted(set(requires) - set(model.capabilities))


def not_applicable_reason(model: Model, requires: frozenset[str] | set[str],
                          tendon: str | None = None) -> str | None:  # fmt: skip
    """``"MODEL has no QUANTITY"`` for the first missing requirement (the tendon variant
    first), or None when ``model`` can serve ``requires`` with ``tendon``."""
    if tendon is not None and tendon not in model.tendons:
        return f"{model.name} has no {tendon} tendon"
    missing = missing_capabilities(model, requires)
    if missing:
        return f"{model.name} has no {'; no '.join(CAPABILITY_QUANTITY[c] for c in missing)}"
    return None


@dataclass(frozen=True)
class OperatingPoint:
    """A static operating point: a path length held at a constant excitation."""

    path_length_m: float
    excitation: float


class Model(abc.ABC):
    """Base class of every registered model (one subclass per model module).

    Class attributes
    ----------------
    name : str
        Registry name (``--model NAME``), lower case with hyphens.
    title : str
        Label for tables and figures.
    description : str
        One line: what the model is, with its reference.
    tendons : tuple of str
        Tendon variants the model supports (``"elastic"``, ``"rigid"``).
    parameter_type : type
        The parameter schema (a frozen dataclass with ``to_toml``/``from_toml``).
    parameter_file_keys : tuple of str
        The top-level keys/tables of its TOML parameter file.
    has_activation_dynamics : bool
        Whether the system state starts with the activation ``a`` (first-order dynamics).
    has_analytic_jacobian : bool
        Whether the compiled ``jacobian`` kernel ever returns True.
    output_names : tuple of str
        Names (with units) of the outputs the ``evaluate`` kernel writes; ``tendon_force_N`` and
        ``musculotendon_stiffness_N_per_m``/``musculotendon_damping_Ns_per_m`` are required.
    cache_size : int
        Scratch slots the kernels use (0: none).
    options : Mapping[str, float]
        Per-simulation model options and their defaults (e.g. the Hill fiber damping).
    presets : Mapping[str, Callable[[], Any]]
        Named parameter sets besides :meth:`default_parameters` (name → factory; ``vexatlab
        simulate --preset NAME``); empty for VEXAT and Hill, whose cat soleus fits are chosen
        by the simulate command's ``--preset fig12|fig3``.
    is_reference : bool
        A reference (known-answer) model, e.g. the spring-damper: rankings list it apart from
        the muscle models, unranked (default False).
    capabilities : frozenset of str
        Names of :data:`CAPABILITIES` the model serves (experiments ask for these).
    output_aliases : Mapping[str, tuple of str]
        Standard output name -> the model's outputs whose sum it is
        (:meth:`standard_outputs`).
    solver_tolerances : Mapping[str, tuple of float]
        The reference implementation's (rtol, atol) per ``"EXPERIMENT/TENDON"`` or
        ``"EXPERIMENT"`` where they depart from the experiments' default.

    The default parameters are the model's cat soleus: the experiments on the cat soleus
    (Herzog & Leonard, force-length, force-velocity, ramp-impedance) run
    :meth:`default_parameters`.
    """

    name: ClassVar[str]
    title: ClassVar[str]
    description: ClassVar[str]
    tendons: ClassVar[tuple[str, ...]]
    parameter_type: ClassVar[type]
    parameter_file_keys: ClassVar[tuple[str, ...]]
    has_activation_dynamics: ClassVar[bool]
    has_analytic_jacobian: ClassVar[bool]
    output_names: ClassVar[tuple[str, ...]]
    cache_size: ClassVar[int] = 0
    options: ClassVar[Mapping[str, float]] = {}
    presets: ClassVar[Mapping[str, Callable[[], Any]]] = {}
    is_reference: ClassVar[bool] = False
    #: What experiments may ask of the model (names of :data:`CAPABILITIES`); a model declares
    #: ``CORE_CAPABILITIES | {...}``.
    capabilities: ClassVar[frozenset[str]] = CORE_CAPABILITIES
    #: Standard output names experiments read (``fiber_length_m``, ``fiber_force_N``, ...) that
    #: the model writes under other names: standard name -> the outputs whose sum it is.
    output_aliases: ClassVar[Mapping[str, tuple[str, ...]]] = {}
    #: The reference implementation's integrator tolerances (rtol, atol) for this model where
    #: they depart from the experiments' default: key ``"EXPERIMENT/TENDON"`` or
    #: ``"EXPERIMENT"``.
    solver_tolerances: ClassVar[Mapping[str, tuple[float, float]]] = {}

    def curve_functions(self, params: Any) -> tuple[CurveFunction, ...]:
        """The model's normalised curves for ``vexatlab curves`` (empty: it has none to show;
        the Bézier-curve models are tabulated from their parameter sets' curve mapping)."""
        return ()

    # ---- states ----------------------------------------------------------------------------
    @abc.abstractmethod
    def state_names(self, tendon: str) -> tuple[str, ...]:
        """Names (with units) of the model states of a tendon variant, activation excluded."""

    # ---- parameters ------------------------------------------------------------------------
    @abc.abstractmethod
    def default_parameters(self, tendon: str) -> Any:
        """The model's default parameter set (a preset) for a tendon variant."""

    def check_parameters(self, params: Any, tendon: str) -> None:
        """Raise ``ValueError`` if ``params`` is not a valid set for this model and tendon."""
        if not isinstance(params, self.parameter_type):
            raise ValueError(
                f"model {self.name!r} takes {self.parameter_type.__name__} parameters; got "
                f"{type(params).__name__}"
            )
        if tendon not in self.tendons:
            raise ValueError(
                f"model {self.name!r}: tendon = {tendon!r}; allowed {', '.join(self.tendons)}"
            )

    def parameter_rows(self, params: Any) -> list[tuple[str, Any, str]]:
        """(name, value, unit) of every field of a parameter set, nested tables dotted."""
        rows: list[tuple[str, Any, str]] = []

        def walk(obj: Any, prefix: str) -> None:
            for f in dataclasses.fields(obj):
                value = getattr(obj, f.name)
                if dataclasses.is_dataclass(value):
                    walk(value, f"{prefix}{f.name}.")
                else:
                    rows.append((prefix + f.name, value, unit_of(f.name)))

        walk(params, "")
        return rows

    # ---- compiled side ---------------------------------------------------------------------
    @abc.abstractmethod
    def pack(self, params: Any, tendon: str, **options: float) -> PackedModel:
        """Pack a parameter set for the compiled kernels (validates ``options``)."""

    @abc.abstractmethod
    def initial_state(
        self,
        params: Any,
        packed: PackedModel,
        activation: float,
        path_length_m: float,
        path_velocity_m_per_s: float,
        tendon: str,
    ) -> np.ndarray:
        """The model's equilibrium state at t₀ (no force or state transient), checked: raise
        :class:`vexatlab.models.ModelError` when none exists or its residual is too large."""

    # ---- protocols -------------------------------------------------------------------------
    @abc.abstractmethod
    def operating_point(self, params: Any, tendon: str, target_force_N: float) -> OperatingPoint:
        """The Kirsch-style static operating point holding ``target_force_N`` (for a muscle:
        the fiber at ℓo under passive force and the excitation reaching the force; spec
        kirsch1994 §2.2)."""

    # ---- capabilities (see CAPABILITIES; a model without one raises NotApplicable) -----------
    def _lacks(self, capability: str) -> NotApplicable:
        return NotApplicable(f"{self.name} has no {CAPABILITY_QUANTITY[capability]}")

    def optimal_fiber_length_m(self, params: Any) -> float:
        """ℓo [m], the length that normalises fibre lengths (``muscle_architecture``)."""
        raise self._lacks("muscle_architecture")

    def max_isometric_force_N(self, params: Any) -> float:
        """f_o [N], the force that normalises forces (``muscle_architecture``)."""
        raise self._lacks("muscle_architecture")

    def max_contraction_velocity_lo_per_s(self, params: Any) -> float:
        """v_max [ℓo/s], the speed that normalises fibre velocities (``muscle_architecture``)."""
        raise self._lacks("muscle_architecture")

    def fiber_length_along_tendon_m(
        self, params: Any, fiber_length_norm: float
    ) -> tuple[float, float]:
        """(ℓ^M cos α [m], cos α) of a fibre at ``fiber_length_norm`` ℓo
        (``muscle_architecture``)."""
        raise self._lacks("muscle_architecture")

    def tendon_length_m(self, params: Any, tendon_force_norm: float, elastic: bool) -> float:
        """Tendon length [m] carrying ``tendon_force_norm`` f_o: the inverse tendon curve if
        ``elastic`` (the slack length at or below zero force), else the slack length
        (``muscle_architecture``)."""
        raise self._lacks("muscle_architecture")

    def isometric_fiber_force_norm(self, params: Any, fiber_length_norm: float) -> float:
        """The static, fully active fibre force along the fibre at ``fiber_length_norm`` ℓo, in
        f_o (f^L + f^PE with the uncalibrated curves; ``muscle_architecture``)."""
        raise self._lacks("muscle_architecture")

    def active_force_length_curve(self, params: Any) -> Callable[[Any], Any]:
        """The embedded active force-length relation: a function ℓ^M/ℓo -> f^L (arrays in,
        arrays out; ``force_length_curve``)."""
        raise self._lacks("force_length_curve")

    def active_force_length_domain_norm(self, params: Any) -> tuple[float, float]:
        """The fibre lengths [ℓo] bounding the active force-length relation, where the active
        force vanishes (``force_length_curve``)."""
        raise self._lacks("force_length_curve")

    def force_velocity_curve(self, params: Any) -> Callable[[Any], Any]:
        """The embedded force-velocity relation: a function ℓ̇^M/(ℓo v_max) -> f^V (arrays in,
        arrays out; ``force_velocity_curve``)."""
        raise self._lacks("force_velocity_curve")

    def titin_actin_lengths_norm(self, params: Any) -> tuple[float, float]:
        """(actin length, titin T12 segment length) [ℓo] of the titin-actin bond
        (``titin_actin``)."""
        raise self._lacks("titin_actin")

    def uncalibrated(self, params: Any) -> Any:
        """The set with its uncalibrated f^L and f^V (``curve_calibration``)."""
        raise self._lacks("curve_calibration")

    def with_architecture(
        self,
        params: Any,
        *,
        optimal_fiber_length_m: float,
        max_isometric_force_N: float,
        tendon_slack_length_m: float,
        pennation_angle_rad: float,
        max_contraction_velocity_lo_per_s: float,
    ) -> Any:
        """The set rescaled to another architecture, its normalised curves unchanged
        (``architecture_scaling``)."""
        raise self._lacks("architecture_scaling")

    def standard_outputs(self, arrays: Mapping[str, Any]) -> dict[str, Any]:
        """The simulator table ``arrays`` with the standard names of :attr:`output_aliases`
        added (each the sum of its outputs); a name the table has already is kept as it is."""
        out = dict(arrays)
        for name, parts in self.output_aliases.items():
            if name not in out and all(p in out for p in parts):
                total = np.asarray(out[parts[0]], dtype=float).copy()
                for p in parts[1:]:
                    total = total + np.asarray(out[p], dtype=float)
                out[name] = total
        return out

    # ---- helpers ---------------------------------------------------------------------------
    def resolve_options(self, given: Mapping[str, float]) -> dict[str, float]:
        """``options`` with the given values; an unknown name is an error naming the allowed."""
        bad = sorted(set(given) - set(self.options))
        if bad:
            allowed = ", ".join(self.options) or "none"
            raise ValueError(f"model {self.name!r}: unknown option(s) {bad}; allowed: {allowed}")
        return {**self.options, **given}


__all__ = [
    "CAPABILITIES",
    "CAPABILITY_QUANTITY",
    "CORE_CAPABILITIES",
    "ActivationConstants",
    "CurveFunction",
    "Model",
    "NotApplicable",
    "OperatingPoint",
    "PackedModel",
    "missing_capabilities",
    "not_applicable_reason",
    "unit_of",
]


class FlatParameterFile:
    """The TOML layout of a model whose parameter schema is one flat frozen dataclass::

        format_version = 1
        model = "NAME"
        [parameters]
        field = value ...

    Mix into the schema (``class P(FlatParameterFile)`` beside ``@dataclass(frozen=True)``) and
    set :attr:`MODEL_NAME`; :attr:`REQUIRE_ALL_KEYS` False lets a file leave fields at their
    defaults. Errors are ``ValueError`` naming the source, the key and what is allowed.
    """

    MODEL_NAME: ClassVar[str] = ""
    FORMAT_VERSION: ClassVar[int] = 1
    REQUIRE_ALL_KEYS: ClassVar[bool] = True

    def check_ranges(self, ranges: Sequence[tuple[str, float, bool, float, bool]]) -> None:
        """``ValueError`` naming the field, the value and the allowed range for the first of
        ``ranges`` — (field, lo, lo_open, hi, hi_open) — whose value is not a finite number in
        its range (call from ``__post_init__``)."""
        import math

        cls = type(self).__name__
        name = getattr(self, "name", "")
        if not isinstance(name, str):
            raise ValueError(f"{cls}.name = {name!r}; allowed: a string")
        for key, lo, lo_open, hi, hi_open in ranges:
            v = getattr(self, key)
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            if ok:
                ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
            if not ok:
                left = "(" if lo_open else "["
                right = ")" if hi_open else "]"
                raise ValueError(f"{cls}.{key} = {v!r} is outside the allowed range "
                                 f"{left}{lo}, {hi}{right}")  # fmt: skip

    def replace(self, **changes: Any) -> Any:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def to_dict(self) -> dict[str, Any]:
        """``{"format_version", "model", "parameters": {...}}`` (the TOML layout)."""
        return {
            "format_version": self.FORMAT_VERSION,
            "model": self.MODEL_NAME,
            "parameters": dataclasses.asdict(self),  # type: ignore[call-overload]
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "parameters") -> Any:
        """Inverse of :meth:`to_dict`; unknown (or, if required, missing) keys raise
        ``ValueError``."""
        known = {"format_version", "model", "parameters"}
        if set(data) - known:
            raise ValueError(f"{source}: unknown key(s) {sorted(set(data) - known)}; allowed "
                             f"{sorted(known)}")  # fmt: skip
        if data.get("format_version", cls.FORMAT_VERSION) != cls.FORMAT_VERSION:
            raise ValueError(f"{source}: format_version = {data.get('format_version')!r}; "
                             f"allowed {cls.FORMAT_VERSION}")  # fmt: skip
        if data.get("model") != cls.MODEL_NAME:
            raise ValueError(f"{source}: model = {data.get('model')!r}; expected "
                             f"{cls.MODEL_NAME!r}")  # fmt: skip
        table = data.get("parameters")
        if not isinstance(table, dict):
            raise ValueError(f"{source}: missing table [parameters]")
        names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
        bad = sorted(set(table) - set(names))
        if bad:
            raise ValueError(f"{source}: unknown key(s) {bad} in [parameters]; allowed {names}")
        missing = sorted(set(names) - set(table))
        if cls.REQUIRE_ALL_KEYS and missing:
            raise ValueError(f"{source}: missing key(s) {missing} in [parameters]")
        values = {
            k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v
            for k, v in table.items()
        }
        try:
            return cls(**values)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{source}: {exc}") from None

    def to_toml(self, path: Any) -> None:
        """Write the set as TOML (atomic; floats round-trip exactly)."""
        import tomli_w

        from vexatlab._io import atomic_write_text

        atomic_write_text(path, tomli_w.dumps(self.to_dict()))

    @classmethod
    def from_toml(cls, path: Any) -> Any:
        """Read a set written by :meth:`to_toml`."""
        import tomllib
        from pathlib import Path

        return cls.from_dict(tomllib.loads(Path(path).read_text(encoding="utf-8")), str(path))


def named_preset(presets: Mapping[str, Callable[[], Any]], name: str) -> Any:
    """``presets[name]()``; ``ValueError`` naming the allowed presets for another name."""
    if name not in presets:
        raise ValueError(f"preset = {name!r}; allowed values: {', '.join(presets)}")
    return presets[name]()


def elementwise(fun: Callable[[float], float]) -> Callable[[Any], Any]:
    """``fun`` applied element by element: an array in gives an array of its shape out, a
    float in a float out (for a curve of the capability methods, e.g.
    :meth:`Model.active_force_length_curve`)."""

    def curve(x: Any) -> Any:
        a = np.asarray(x, dtype=float)
        values = np.array([float(fun(float(v))) for v in a.ravel()]).reshape(a.shape)
        return values if a.ndim else float(values)

    return curve


def brent_root(fun: Callable[[float], float], lo: float, hi: float) -> float:
    """The root of ``fun`` in the bracket [lo, hi] to machine precision (scipy's Brent)."""
    from scipy.optimize import brentq

    return float(brentq(fun, lo, hi, xtol=1e-15, rtol=4.0 * np.finfo(float).eps, maxiter=200))


def grid_roots(fun: Callable[[float], float], grid: np.ndarray) -> tuple[list[float], np.ndarray]:
    """Every root of ``fun`` bracketed by a sign change on ``grid``, refined by
    :func:`brent_root`, and ``fun``'s values on the grid (for an error message when there is
    none)."""
    values = np.array([fun(float(x)) for x in grid])
    roots = []
    for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0.0):
        if values[i] == 0.0:
            roots.append(float(grid[i]))
        elif values[i + 1] != 0.0:
            roots.append(brent_root(fun, float(grid[i]), float(grid[i + 1])))
    return roots, values


def velocity_shared_state(
    solve: Callable[[Callable[[float], float]], float],
    outputs_at: Callable[[float], np.ndarray],
    path_velocity_m_per_s: float,
    index: Mapping[str, int],
) -> tuple[float, float]:
    """The initial state of a moving elastic-tendon muscle: the path velocity shared between
    fibre and tendon in proportion to their compliances, ℓ̇^M_AT = ℓ̇^P k_T/(k_T + k_fAT),
    iterated to a fixed point (at most 50 times, to 1e-12 relative).

    ``solve(res)`` returns the state at which ``res(state) = 0``; ``outputs_at(state)`` the
    model's outputs there, read through ``index`` (output name -> position) for
    ``fiber_velocity_along_tendon_m_per_s``, ``fiber_stiffness_along_tendon_N_per_m`` and
    ``tendon_stiffness_N_per_m``. Returns (state, the fibre velocity it was solved for [m/s]).
    """
    velocity = index["fiber_velocity_along_tendon_m_per_s"]
    dlp = float(path_velocity_m_per_s)
    target = 0.0
    state = math.nan
    for _ in range(50):

        def res(x: float, t: float = target) -> float:
            return float(outputs_at(x)[velocity]) - t

        state = solve(res)
        o = outputs_at(state)
        kf = o[index["fiber_stiffness_along_tendon_N_per_m"]]
        ktend = o[index["tendon_stiffness_N_per_m"]]
        share = ktend / (ktend + kf) if abs(ktend + kf) > 0.0 else 0.0
        new = dlp * min(max(share, 0.0), 1.0)
        if abs(new - target) <= 1e-12 * max(abs(dlp), 1e-12):
            break
        target = new
    return state, target
