"""OpenSim ``.osim`` muscle reader (plain XML with the standard library; no OpenSim needed).

Reads one muscle of an OpenSim 4 model (``OpenSimDocument/Model/ForceSet/objects/<Type
name="...">``) and turns it into a vexatlab parameter set, carrying every property that changes a
simulation:

``Millard2012EquilibriumMuscle`` -> the ``hill`` model with an ``[opensim]`` table
    (:class:`vexatlab.params.opensim.OpenSimMillard`): OpenSim's four curve families built from
    the file's curve properties (OpenSim's class defaults where the file omits them, e.g. the
    tendon strain 0.049), ``fiber_damping``, ``minimum_activation``,
    ``ignore_activation_dynamics``, ``maximum_pennation_angle``, the architecture and the
    activation time constants.
``DeGrooteFregly2016Muscle`` -> the ``degroote2016`` model
    (:class:`vexatlab.models.degroote2016.DeGroote2016Parameters`), property for property.
``Thelen2003Muscle`` -> the ``thelen2003`` model
    (:class:`vexatlab.models.thelen2003.Thelen2003Parameters`), property for property;
    ``ignore_tendon_compliance`` true is an error (OpenSim 4.6 refuses it too).

Every property of the muscle element is accounted for: *mapped* (carried into the set),
*ignored* with the reason (the muscle's path, which vexatlab prescribes; initial-state guesses,
since every vexatlab trial starts from the static equilibrium; the actuator's optimal force), or
*unmapped*: a property with no vexatlab counterpart whose value would change the simulation
(e.g. ``appliesForce`` false, ``ignore_passive_fiber_force`` true, a ``max_control`` below 1, or
any curve property imported onto the VEXAT model). Unmapped properties are an error naming them,
unless ``allow_unmapped=True``; then they are listed in the record.

OpenSim omits properties that equal the class default when it prints a model, and fills a
muscle's missing properties from the template of its class in the model's ``<defaults>`` block,
else from the class default. The reader does the same, and records where each value came from
(:attr:`OpenSimMuscle.origins`); a maximum isometric force, optimal fibre length or tendon slack
length from the class default is also a warning. The file is read as a stream (bounded memory),
a property given twice or a number OpenSim would misread (``21_5``) is an error naming its line,
and an optimal fibre or tendon slack length no muscle can have (a file in millimetres) is refused.

References
----------
Millard M., Uchida T., Seth A., Delp S. L. (2013) Flexing computational muscle: modeling and
simulation of musculotendon dynamics. J. Biomech. Eng. 135:021005.
De Groote F., Kinney A. L., Rao A. V., Fregly B. J. (2016) Evaluation of direct collocation
optimal control problem formulations for solving the muscle redundancy problem. Ann. Biomed.
Eng. 44:2922-2936.
Thelen D. G. (2003) Adjustment of muscle mechanics model parameters to simulate dynamic
contractions in older adults. J. Biomech. Eng. 125:70-77.
Seth A. et al. (2018) OpenSim: simulating musculoskeletal dynamics and neuromuscular control to
study human and animal movement. PLoS Comput. Biol. 14:e1006223.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vexatlab.muscle_io._osim_xml import Node, OsimError, OsimScan, parse_number, scan_osim

__all__ = [
    "ARCHITECTURE_PROPERTIES",
    "CLASS_DEFAULTS",
    "MAX_PLAUSIBLE_LENGTH_M",
    "NATIVE_MODEL",
    "SUPPORTED_TYPES",
    "OpenSimMuscle",
    "OsimError",
    "check_length_magnitudes",
    "list_muscles",
    "muscle_parameters_from_osim",
    "read_osim_muscle",
]

SUPPORTED_TYPES = ("Millard2012EquilibriumMuscle", "DeGrooteFregly2016Muscle", "Thelen2003Muscle")
#: Every other OpenSim muscle class name we recognise as "a muscle" (for clearer errors).
_OTHER_MUSCLE_TYPES = (
    "Millard2012AccelerationMuscle",
    "Schutte1993Muscle_Deprecated",
    "Delp1990Muscle_Deprecated",
    "RigidTendonMuscle",
    "McKibbenActuator",
    "Thelen2003Muscle_Deprecated",
)
#: The registered model that runs each class faithfully (None: no model does).
NATIVE_MODEL = {
    "Millard2012EquilibriumMuscle": "hill",
    "DeGrooteFregly2016Muscle": "degroote2016",
    "Thelen2003Muscle": "thelen2003",
}

#: OpenSim property -> (vexatlab architecture argument, unit)
ARCHITECTURE_PROPERTIES = {
    "max_isometric_force": ("max_isometric_force_N", "N"),
    "optimal_fiber_length": ("optimal_fiber_length_m", "m"),
    "tendon_slack_length": ("tendon_slack_length_m", "m"),
    "pennation_angle_at_optimal": ("pennation_angle_rad", "rad"),
    "max_contraction_velocity": ("max_contraction_velocity_lo_per_s", "optimal fiber lengths/s"),
}
_MUSCLE_DEFAULTS = {  # Muscle.cpp l. 150-156
    "max_isometric_force": 1000.0,
    "optimal_fiber_length": 0.1,
    "tendon_slack_length": 0.2,
    "pennation_angle_at_optimal": 0.0,
    "max_contraction_velocity": 10.0,
    "ignore_tendon_compliance": False,
    "ignore_activation_dynamics": False,
}
#: OpenSim 4.6 class defaults of the scalar properties (opensim-core commit 0435b08).
CLASS_DEFAULTS: dict[str, dict[str, Any]] = {
    "Millard2012EquilibriumMuscle": {  # Millard2012EquilibriumMuscle.cpp l. 257-265
        **_MUSCLE_DEFAULTS,
        "fiber_damping": 0.1,
        "activation_time_constant": 0.01,
        "deactivation_time_constant": 0.04,
        "minimum_activation": 0.01,
        "maximum_pennation_angle": math.acos(0.1),
    },
    "DeGrooteFregly2016Muscle": {  # DeGrooteFregly2016Muscle.cpp l. 72-82
        **_MUSCLE_DEFAULTS,
        "activation_time_constant": 0.015,
        "deactivation_time_constant": 0.06,
        "active_force_width_scale": 1.0,
        "fiber_damping": 0.0,
        "passive_fiber_strain_at_one_norm_force": 0.6,
        "tendon_strain_at_one_norm_force": 0.049,
        "ignore_passive_fiber_force": False,
        "tendon_compliance_dynamics_mode": "explicit",
        "activation_dynamics_smoothing": 0.1,
    },
    "Thelen2003Muscle": {  # Thelen2003Muscle.cpp l. 179-190
        **_MUSCLE_DEFAULTS,
        "FmaxTendonStrain": 0.04,
        "FmaxMuscleStrain": 0.6,
        "KshapeActive": 0.45,
        "KshapePassive": 5.0,
        "Af": 0.25,
        "Flen": 1.4,
        "fv_linear_extrap_threshold": 0.95,
        "maximum_pennation_angle": math.acos(0.1),
        "activation_time_constant": 0.015,
        "deactivation_time_constant": 0.05,
        "minimum_activation": 0.01,
    },
}
#: Properties that do not change a vexatlab trial, with the reason.
IGNORED = {
    "GeometryPath": "the muscle's path: vexatlab prescribes the path length",
    "path": "the muscle's path: vexatlab prescribes the path length",
    "components": "sub-components: none is used by a prescribed-path trial",
    "optimal_force": "the actuator's optimal force: a muscle's force is f_o times its curves",
    "default_activation": "an initial-state guess: every vexatlab trial starts from the static "
    "equilibrium at its excitation",
    "default_fiber_length": "an initial-state guess: every vexatlab trial starts from the static "
    "equilibrium at its excitation",
    "default_normalized_tendon_force": "an initial-state guess: every vexatlab trial starts from "
    "the static equilibrium at its excitation",
}
_THELEN_CURVES = ("FmaxTendonStrain", "FmaxMuscleStrain", "KshapeActive", "KshapePassive", "Af",
                  "Flen", "fv_linear_extrap_threshold")  # fmt: skip
#: Scalar properties only the class's own model runs (unmapped onto another model).
_MODEL_SPECIFIC = (
    "fiber_damping",
    "minimum_activation",
    "maximum_pennation_angle",
    "active_force_width_scale",
    "passive_fiber_strain_at_one_norm_force",
)
_MILLARD_CURVES = ("ActiveForceLengthCurve", "ForceVelocityCurve", "FiberForceLengthCurve",
                   "TendonForceLengthCurve")  # fmt: skip


@dataclass(frozen=True)
class OpenSimMuscle:
    """One muscle read from an ``.osim`` file, and how each of its properties was used.

    Attributes
    ----------
    name, type : str
        Muscle name and OpenSim class.
    source : str
        File it was read from.
    opensim_version : str
        ``OpenSimDocument`` ``Version`` attribute (e.g. ``"40600"``).
    values : dict
        OpenSim property -> value (numbers, booleans, strings) of every scalar property, from
        the file or the class default; curve properties as ``"Curve/property"``.
    defaults_used : dict
        OpenSim property -> class default filled in because neither the muscle's element nor
        the ``<defaults>`` block states it.
    origins : dict
        OpenSim property -> where its value came from: ``"file (line N)"``,
        ``"defaults block (line N)"`` or ``"class default"``.
    ignored : dict
        OpenSim property -> why it does not change a vexatlab trial.
    unmapped : dict
        OpenSim property -> text value, for each property that would change the simulation
        and that the chosen vexatlab model cannot carry.
    notes : tuple of str
        Departures and OpenSim's own parameter updates, in words.
    warnings : tuple of str
        What the user must not miss (printed on stderr): e.g. a maximum isometric force taken
        from the class default.
    """

    name: str
    type: str
    source: str
    opensim_version: str
    values: dict[str, Any]
    defaults_used: dict[str, Any] = field(default_factory=dict)
    origins: dict[str, str] = field(default_factory=dict)
    ignored: dict[str, str] = field(default_factory=dict)
    unmapped: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def ignore_tendon_compliance(self) -> bool:
        return bool(self.values["ignore_tendon_compliance"])

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "type": self.type,
            "source": self.source,
            "opensim_version": self.opensim_version,
            "values": dict(self.values),
            "defaults_used": dict(self.defaults_used),
            "origins": dict(self.origins),
            "ignored": dict(self.ignored),
            "unmapped": dict(self.unmapped),
            "notes": list(self.notes),
            "warnings": list(self.warnings),
        }


#: Largest .osim file read [bytes] (full-body models are a few MB). The file is read as a stream
#: (:mod:`vexatlab.muscle_io._osim_xml`): the memory used is bounded by one muscle's properties,
#: not by the file's size (a 250 MB file took 2.15 GB when the whole tree was kept).
MAX_FILE_BYTES = 256 * 1024 * 1024
#: Deepest element nesting read (OpenSim models nest ~10-15 levels).
MAX_DEPTH = 200
#: Longest optimal fibre and tendon slack lengths a muscle can have [m]: the longest human
#: fibres (sartorius) are ~0.5 m and the longest tendons well under 1 m, so a value above these
#: is a file in millimetres (an optimal fibre length of 42 mm written as 42), not a muscle.
MAX_PLAUSIBLE_LENGTH_M = {"optimal_fiber_length": 2.0, "tendon_slack_length": 5.0}
#: Architectural properties whose class default (1000 N, 0.1 m, 0.2 m) is no real muscle's:
#: taking one from the class default, as OpenSim does, is warned about.
_SIZE_PROPERTIES = ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length")
_MUSCLE_TYPES = frozenset(SUPPORTED_TYPES) | frozenset(_OTHER_MUSCLE_TYPES)


def _scan(path: str | os.PathLike, wanted: str | None) -> OsimScan:
    """The streamed scan of an .osim file (see :func:`scan_osim`), after a size check."""
    p = Path(path)
    if not p.is_file():
        raise OsimError(f"{p}: no such file")
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise OsimError(f"{p}: {size} bytes; allowed at most {MAX_FILE_BYTES} for an .osim file")
    return scan_osim(p, _MUSCLE_TYPES, wanted, max_depth=MAX_DEPTH)


def list_muscles(path: str | os.PathLike) -> list[tuple[str, str]]:
    """(name, OpenSim class) of every muscle in the file (not the ``<defaults>`` templates)."""
    return [(name, cls) for name, cls, _line in _scan(path, None).muscles]


def _where(src: str, el: Node, muscle: str) -> str:
    return f"{src}:{el.line}: muscle {muscle!r}"


def _scalar(el: Node, prop: str, default: Any, muscle: str, src: str) -> Any:
    """The text of <prop> parsed like the default (float, bool or str)."""
    text = el.text.strip()
    where = f"{_where(src, el, muscle)}: <{prop}> = {text!r}"
    if isinstance(default, bool):
        if text.lower() not in ("true", "false"):
            raise OsimError(f"{where}; allowed true or false")
        return text.lower() == "true"
    if isinstance(default, float):
        value = parse_number(text)
        if value is None:
            raise OsimError(f"{where} is not a number (a decimal number such as 21.5 or 2.15e1)")
        if not math.isfinite(value):
            raise OsimError(f"{where} is not finite")
        return value
    return text


def _check_unique(el: Node, muscle: str, src: str) -> None:
    """A property given twice is an error naming it and both lines (OpenSim silently takes the
    first, a plain XML reader the last)."""
    first: dict[str, Node] = {}
    for child in el:
        if child.tag in first:
            raise OsimError(
                f"{_where(src, child, muscle)}: <{child.tag}> is given twice (lines "
                f"{first[child.tag].line} and {child.line}) in <{el.tag}>; give it once"
            )
        first[child.tag] = child


def _check_range(prop: str, value: float, muscle: str, where: str) -> None:
    if prop == "pennation_angle_at_optimal":
        if not 0.0 <= value < 0.5 * math.pi:
            raise OsimError(
                f"{where}: muscle {muscle!r}: pennation_angle_at_optimal = {value!r} rad is "
                "outside the allowed range [0, pi/2)"
            )
        return
    if prop in ARCHITECTURE_PROPERTIES or prop.endswith("time_constant"):
        if not value > 0.0:
            unit = ARCHITECTURE_PROPERTIES.get(prop, (None, "s"))[1]
            raise OsimError(
                f"{where}: muscle {muscle!r}: {prop} = {value!r} {unit} is outside the allowed "
                "range (0, inf)"
            )


def check_length_magnitudes(values: dict[str, Any], muscle: str, where: dict[str, str]) -> None:
    """Refuse an optimal fibre or tendon slack length no muscle can have (a file in mm).

    Parameters
    ----------
    values : dict
        OpenSim property -> value [m].
    muscle : str
        The muscle's name (for the message).
    where : dict
        Property -> "file:line" it came from.

    Raises
    ------
    OsimError
        Naming the muscle, the property, its value and the likely unit.
    """
    for prop, limit_m in MAX_PLAUSIBLE_LENGTH_M.items():
        value = values.get(prop)
        if value is not None and value > limit_m:
            raise OsimError(
                f"{where[prop]}: muscle {muscle!r}: {prop} = {value!r} m is longer than any "
                f"muscle's (allowed at most {limit_m} m); the file is likely in millimetres "
                f"({value!r} mm = {value / 1000.0!r} m): OpenSim lengths are in metres"
            )


def _curve_properties(el: Node, muscle: str, src: str) -> dict[str, float]:
    """The properties a Millard curve element states (OpenSim omits those at their default)."""
    from vexatlab.params.opensim import CURVE_TABLES

    cls = CURVE_TABLES[el.tag][1]
    names = set(cls.__dataclass_fields__)
    _check_unique(el, muscle, src)
    out: dict[str, float] = {}
    for prop in el:
        if prop.tag not in names:
            raise OsimError(
                f"{_where(src, prop, muscle)}: <{el.tag}> has a property <{prop.tag}> that "
                f"OpenSim's {el.tag} does not have; allowed {sorted(names)}"
            )
        out[prop.tag] = _scalar(prop, prop.tag, 0.0, muscle, src)
    return out


def _stated_properties(el: Node, template: Node | None, muscle: str, src: str):
    """(element, origin) of every property the muscle has: its own, then those of the
    ``<defaults>`` template of its class that it does not state (OpenSim's rule: a muscle is a
    copy of its class's template, updated from its own element; a curve element it states is
    read onto the class's default curve, so only whole curve elements come from the template)."""
    _check_unique(el, muscle, src)
    out = [(child, f"file (line {child.line})") for child in el]
    if template is not None:
        _check_unique(template, "default", src)
        own = {child.tag for child in el}
        out += [(c, f"defaults block (line {c.line})") for c in template if c.tag not in own]
    return out


def read_osim_muscle(
    path: str | os.PathLike, muscle: str, use_opensim_defaults: bool = True
) -> OpenSimMuscle:
    """Read one muscle's properties from an OpenSim model file, as OpenSim fills them.

    A property the muscle's element omits takes the value of the template of its class in the
    model's ``<defaults>`` block, else the OpenSim class default, as OpenSim itself does; where
    each came from is in :attr:`OpenSimMuscle.origins`. A maximum isometric force, optimal fibre
    length or tendon slack length taken from the class default is also a warning.

    Parameters
    ----------
    path : path
        The ``.osim`` file.
    muscle : str
        The muscle's ``name`` attribute.
    use_opensim_defaults : bool
        Kept for old callers: OpenSim's own rule now always applies.

    Returns
    -------
    OpenSimMuscle
        Every scalar property (the file's value, the defaults block's or the class default),
        each curve property the file states, the properties that are ignored and why, and those
        that no vexatlab model can carry for this class (``unmapped``; Thelen's curve
        properties).

    Raises
    ------
    OsimError
        (a ``ValueError``) not XML, not an OpenSim document, no such muscle, an unsupported
        muscle class, a malformed property (naming its line), a property given twice, a value
        out of range, a length no muscle has (a file in millimetres), or a property this class
        does not have.
    """
    del use_opensim_defaults  # OpenSim's rule (defaults block, then class default) applies
    src = str(path)
    scan = _scan(path, muscle)
    if not scan.wanted:
        available = ", ".join(f"{n} ({c})" for n, c, _l in scan.muscles) or "none"
        raise OsimError(f"{src}: no muscle named {muscle!r}; muscles in the file: {available}")
    if len(scan.wanted) > 1:
        lines = ", ".join(str(el.line) for el in scan.wanted)
        raise OsimError(f"{src}: {len(scan.wanted)} muscles are named {muscle!r} (lines {lines})")
    el = scan.wanted[0]
    if el.tag not in SUPPORTED_TYPES:
        raise OsimError(
            f"{_where(src, el, muscle)} is a {el.tag}; supported types: "
            f"{', '.join(SUPPORTED_TYPES)}"
        )
    defaults = CLASS_DEFAULTS[el.tag]
    values: dict[str, Any] = {}
    origins: dict[str, str] = {}
    lines: dict[str, str] = {}
    used: dict[str, Any] = {}
    ignored: dict[str, str] = {}
    unmapped: dict[str, str] = {}
    curves: list[tuple[Node, str]] = []
    curve_tags = set(_MILLARD_CURVES) if el.tag == "Millard2012EquilibriumMuscle" else set()
    for child, origin in _stated_properties(el, scan.defaults.get(el.tag), muscle, src):
        tag = child.tag
        if tag in curve_tags:
            curves.append((child, origin))
        elif tag in IGNORED:
            ignored[tag] = IGNORED[tag]
        elif tag == "appliesForce":
            if _scalar(child, tag, True, muscle, src) is False:
                unmapped[tag] = "false (the muscle is disabled; vexatlab always applies it)"
            else:
                ignored[tag] = "true: the muscle applies its force"
        elif tag in ("min_control", "max_control") or tag in defaults:
            values[tag] = _scalar(child, tag, defaults.get(tag, 0.0), muscle, src)
            origins[tag] = origin
            lines[tag] = f"{src}:{child.line}"
        else:
            raise OsimError(
                f"{_where(src, child, muscle)} ({el.tag}) has a property <{tag}> this reader "
                "does not know; it may change the simulation, so it is not skipped"
            )
    warnings: list[str] = []
    for prop, default in defaults.items():
        if prop in values:
            continue
        values[prop] = default
        used[prop] = default
        origins[prop] = "class default"
        lines[prop] = src
        if prop in _SIZE_PROPERTIES:
            unit = ARCHITECTURE_PROPERTIES[prop][1]
            warnings.append(
                f"muscle {muscle!r} states no {prop}: OpenSim's class default {default!r} "
                f"{unit} applies (as in OpenSim), which is no real muscle's"
            )
    for prop, value in values.items():
        if isinstance(value, float):
            _check_range(prop, value, muscle, lines[prop])
    check_length_magnitudes(values, muscle, lines)
    for child, origin in sorted(curves, key=lambda c: c[0].tag):
        for prop, value in _curve_properties(child, muscle, src).items():
            values[f"{child.tag}/{prop}"] = value
            origins[f"{child.tag}/{prop}"] = origin
    notes: list[str] = []
    return OpenSimMuscle(
        name=muscle,
        type=el.tag,
        source=src,
        opensim_version=scan.version,
        values=values,
        defaults_used=used,
        origins=origins,
        ignored=ignored,
        unmapped=unmapped,
        notes=tuple(notes),
        warnings=tuple(warnings),
    )


def _control_range(m: OpenSimMuscle, floor: float) -> dict[str, str]:
    """Unmapped controls: vexatlab clamps the excitation to [a_min, 1], nothing else."""
    out = {}
    lo, hi = m.values.get("min_control"), m.values.get("max_control")
    if lo is not None and lo > floor:
        out["min_control"] = f"{lo!r} (above the activation floor {floor!r})"
    if hi is not None and hi < 1.0:
        out["max_control"] = f"{hi!r} (below 1)"
    return out


def _millard_set(m: OpenSimMuscle, tendon: str):
    """The hill parameter set of a Millard2012EquilibriumMuscle, with its [opensim] table."""
    from vexatlab.params.opensim import CURVE_TABLES, OpenSimMillard

    v = m.values
    curves = {}
    for table, (attr, cls) in CURVE_TABLES.items():
        stated = {k.split("/", 1)[1]: x for k, x in v.items() if k.startswith(f"{table}/")}
        try:
            curves[attr] = cls(**stated)
        except ValueError as exc:
            raise OsimError(f"{m.source}: muscle {m.name!r}: {exc}") from None
    try:
        own = OpenSimMillard(
            fiber_damping=v["fiber_damping"],
            ignore_activation_dynamics=v["ignore_activation_dynamics"],
            maximum_pennation_angle=v["maximum_pennation_angle"],
            **curves,
        )
    except ValueError as exc:
        raise OsimError(f"{m.source}: muscle {m.name!r}: {exc}") from None
    params = _architecture_set(m, tendon, "hill", own.tendon_force_length.strain_at_one_norm_force)
    activation = dataclasses.replace(params.activation, minimum_activation=v["minimum_activation"])
    return params.replace(opensim=own, activation=activation)


def _architecture_set(m: OpenSimMuscle, tendon: str, model: str, tendon_strain: float):
    from vexatlab.fitting.architecture import muscle_from_architecture

    v = m.values
    arch = {arg: v[prop] for prop, (arg, _u) in ARCHITECTURE_PROPERTIES.items()}
    return muscle_from_architecture(
        arch["max_isometric_force_N"],
        arch["optimal_fiber_length_m"],
        arch["pennation_angle_rad"],
        arch["max_contraction_velocity_lo_per_s"],
        arch["tendon_slack_length_m"],
        tendon=tendon,
        model=model,
        name=f"{m.name} (OpenSim {m.type})",
        activation_time_constant_s=v["activation_time_constant"],
        deactivation_time_constant_s=v["deactivation_time_constant"],
        tendon_strain_at_one_norm_force=tendon_strain,
        notes=f"from {Path(m.source).name}",
    )


def _degroote_set(m: OpenSimMuscle, tendon: str):
    """The degroote2016 set of a DeGrooteFregly2016Muscle, run as OpenSim runs it: its tendon,
    OpenSim's activation rule and, in the explicit mode, the fibre-velocity solve without the
    damping (the implicit mode's balance includes it)."""
    from vexatlab.models.degroote2016 import DeGroote2016Parameters

    v = m.values
    mode = v["tendon_compliance_dynamics_mode"]
    if mode not in ("explicit", "implicit"):
        raise OsimError(
            f"{m.source}: muscle {m.name!r}: tendon_compliance_dynamics_mode = {mode!r}; "
            "allowed explicit, implicit"
        )
    try:
        return DeGroote2016Parameters(
            name=f"{m.name} (OpenSim {m.type})",
            max_isometric_force_N=v["max_isometric_force"],
            optimal_fiber_length_m=v["optimal_fiber_length"],
            tendon_slack_length_m=v["tendon_slack_length"],
            pennation_angle_at_optimal_rad=v["pennation_angle_at_optimal"],
            max_contraction_velocity_lo_per_s=v["max_contraction_velocity"],
            tendon_strain_at_one_norm_force=v["tendon_strain_at_one_norm_force"],
            passive_fiber_strain_at_one_norm_force=v["passive_fiber_strain_at_one_norm_force"],
            active_force_width_scale=v["active_force_width_scale"],
            fiber_damping=v["fiber_damping"],
            activation_time_constant_s=v["activation_time_constant"],
            deactivation_time_constant_s=v["deactivation_time_constant"],
            tendon=tendon,
            fiber_velocity_solve="without-damping" if mode == "explicit" else "with-damping",
            activation_dynamics="opensim",
            activation_dynamics_smoothing=v["activation_dynamics_smoothing"],
        )
    except ValueError as exc:
        raise OsimError(f"{m.source}: muscle {m.name!r}: {exc}") from None


def _thelen_set(m: OpenSimMuscle, tendon: str):
    """The thelen2003 set of a Thelen2003Muscle, property for property."""
    from vexatlab.models.thelen2003 import Thelen2003Parameters

    v = m.values
    try:
        return Thelen2003Parameters(
            name=f"{m.name} (OpenSim {m.type})",
            max_isometric_force_N=v["max_isometric_force"],
            optimal_fiber_length_m=v["optimal_fiber_length"],
            tendon_slack_length_m=v["tendon_slack_length"],
            pennation_angle_at_optimal_rad=v["pennation_angle_at_optimal"],
            max_contraction_velocity_lo_per_s=v["max_contraction_velocity"],
            fmax_tendon_strain=v["FmaxTendonStrain"],
            fmax_muscle_strain=v["FmaxMuscleStrain"],
            kshape_active=v["KshapeActive"],
            kshape_passive=v["KshapePassive"],
            af=v["Af"],
            flen=v["Flen"],
            fv_linear_extrap_threshold=v["fv_linear_extrap_threshold"],
            maximum_pennation_angle_rad=v["maximum_pennation_angle"],
            activation_time_constant_s=v["activation_time_constant"],
            deactivation_time_constant_s=v["deactivation_time_constant"],
            minimum_activation=v["minimum_activation"],
            tendon=tendon,
        )
    except ValueError as exc:
        raise OsimError(f"{m.source}: muscle {m.name!r}: {exc}") from None


def muscle_parameters_from_osim(
    path: str | os.PathLike,
    muscle: str,
    tendon: str | None = None,
    model: str | None = None,
    use_opensim_defaults: bool = True,
    allow_unmapped: bool = False,
):
    """A vexatlab parameter set for one OpenSim muscle, plus the mapping record.

    Parameters
    ----------
    tendon : {"elastic", "rigid"}, optional
        Default: rigid if the file sets ``ignore_tendon_compliance`` true, else elastic.
    model : str, optional
        The registered model to import onto. Default: the one that runs the class faithfully
        (``hill`` for Millard2012EquilibriumMuscle, ``degroote2016`` for
        DeGrooteFregly2016Muscle, ``thelen2003`` for Thelen2003Muscle).
        ``vexat`` (or ``hill`` for a De Groote or Thelen muscle) keeps only the architecture and
        the activation time constants: every curve property is then unmapped.
    allow_unmapped : bool
        Import even though some properties cannot be carried (they are listed in the record's
        ``unmapped``); without it they are an error naming them.

    Returns
    -------
    (parameters, OpenSimMuscle)

    Raises
    ------
    OsimError
        As :func:`read_osim_muscle`, and for unmapped properties without ``allow_unmapped``.
    """
    m = read_osim_muscle(path, muscle, use_opensim_defaults=use_opensim_defaults)
    native = NATIVE_MODEL[m.type]
    model = model if model is not None else (native or "vexat")
    if tendon is None:
        tendon = "rigid" if m.ignore_tendon_compliance else "elastic"
    v = m.values
    unmapped = dict(m.unmapped)
    notes = list(m.notes)
    if model == native == "hill":
        unmapped.update(_control_range(m, v["minimum_activation"]))
        params = _millard_set(m, tendon)
        _c, updates = params.opensim.curves(elastic_tendon=tendon == "elastic")
        notes += [f"OpenSim's parameter update: {u}" for u in updates]
        notes.append(
            "activation dynamics: vexatlab's first-order rule (Millard et al. 2013, the 2023 "
            "reference's form) with these time constants; OpenSim's differs only in how it "
            "clamps (identical at a constant excitation)"
        )
    elif model == native == "degroote2016":
        unmapped.update(_control_range(m, 0.0))
        if v["ignore_passive_fiber_force"]:
            unmapped["ignore_passive_fiber_force"] = "true (degroote2016 always has it)"
        if v["ignore_activation_dynamics"]:
            unmapped["ignore_activation_dynamics"] = "true (degroote2016 always has them)"
        params = _degroote_set(m, tendon)
        notes.append(
            "activation dynamics: OpenSim's tanh-smoothed De Groote rule (smoothing "
            f"{params.activation_dynamics_smoothing!r}) with these time constants, and a floor "
            f"of {params.minimum_activation!r} that OpenSim does not have (its explicit form "
            "divides by the activation); vexatlab's first-order rule is activation_dynamics = "
            '"first-order"'
        )
        if params.tendon == "elastic":
            notes.append(
                f"fibre velocity: {params.fiber_velocity_solve} the damping, as OpenSim's "
                f"{v['tendon_compliance_dynamics_mode']} mode (fiber_damping "
                f"{params.fiber_damping!r})"
            )
    elif model == native == "thelen2003":
        if m.ignore_tendon_compliance:
            raise OsimError(
                f"{m.source}: muscle {m.name!r} (Thelen2003Muscle) sets "
                "ignore_tendon_compliance = true, which OpenSim 4.6 itself refuses "
                "(\"Thelen2003Muscle::ignore_tendon_compliance flag is not currently "
                "implemented\"); set it false (--tendon rigid runs vexatlab's rigid variant)"
            )
        unmapped.update(_control_range(m, v["minimum_activation"]))
        if v["ignore_activation_dynamics"]:
            unmapped["ignore_activation_dynamics"] = "true (thelen2003 always has them)"
        params = _thelen_set(m, tendon)
        notes.append(
            "activation dynamics: OpenSim's MuscleFirstOrderActivationDynamicModel with these "
            "time constants and minimum activation (vexatlab's first-order rule, identical for "
            "activations in [minimum_activation, 1])"
        )
        if tendon == "rigid":
            notes.append(
                "tendon: rigid was asked for; OpenSim's Thelen2003Muscle has no rigid tendon "
                "(vexatlab's rigid variant is not OpenSim's muscle)"
            )
    elif model in ("vexat", "hill"):
        # the architecture only, onto the cat soleus normalised curves
        for prop, value in v.items():
            if "/" in prop or prop in _THELEN_CURVES:
                unmapped[prop] = repr(value)
        for prop in _MODEL_SPECIFIC:
            if prop in v:
                unmapped[prop] = repr(v[prop])
        for prop in _MILLARD_CURVES if m.type == "Millard2012EquilibriumMuscle" else ():
            if not any(k.startswith(f"{prop}/") for k in v):
                unmapped[prop] = "(the class defaults: OpenSim's curve, not the cat's)"
        if v.get("ignore_activation_dynamics"):
            unmapped["ignore_activation_dynamics"] = "true"
        if m.type == "Millard2012EquilibriumMuscle":
            strain = v.get("TendonForceLengthCurve/strain_at_one_norm_force", 0.049)
        elif m.type == "DeGrooteFregly2016Muscle":
            strain = v["tendon_strain_at_one_norm_force"]
        else:
            strain = v["FmaxTendonStrain"]
        params = _architecture_set(m, tendon, model, strain)
        notes.append(
            f"the curves are the {model} cat soleus normalised curves (Table 1 F-I), not the "
            f"{m.type}'s; the tendon strain at one normalised force is the file's or "
            f"OpenSim's default ({strain!r})"
        )
    else:
        raise OsimError(
            f"{m.source}: muscle {m.name!r} is a {m.type}; --model {model!r} cannot take it "
            f"(allowed: {native or 'vexat'}{', vexat, hill' if native else ', hill'})"
        )
    if unmapped and not allow_unmapped:
        listed = ", ".join(f"{k} = {x}" for k, x in unmapped.items())
        raise OsimError(
            f"{m.source}: muscle {m.name!r} ({m.type}) onto the {model} model: these properties "
            f"would change the simulation and cannot be carried: {listed}. Pass "
            "--allow-unmapped to import it without them"
        )
    record = dataclasses.replace(m, unmapped=unmapped, notes=tuple(notes))
    return params, record
