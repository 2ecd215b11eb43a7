"""OpenSim ``.osim`` muscle reader (plain XML with the standard library; no OpenSim needed).

Reads a ``Millard2012EquilibriumMuscle`` or ``Thelen2003Muscle`` element (OpenSim 4 schema:
``OpenSimDocument/Model/ForceSet/objects/<Type name="...">``) and maps its properties onto a
vexatlab parameter set built from the five architectural numbers
(:func:`vexatlab.fitting.architecture.muscle_from_architecture`):

=================================  ==========================================
OpenSim property                   vexatlab field
=================================  ==========================================
``max_isometric_force`` [N]        ``architecture.max_isometric_force_N``
``optimal_fiber_length`` [m]       ``architecture.optimal_fiber_length_m``
``tendon_slack_length`` [m]        ``architecture.tendon_slack_length_m``
``pennation_angle_at_optimal``     ``architecture.pennation_angle_rad``
``max_contraction_velocity``       ``architecture.max_contraction_velocity_lo_per_s``
``activation_time_constant`` [s]   ``activation.activation_time_constant_s``
``deactivation_time_constant`` [s] ``activation.deactivation_time_constant_s``
tendon strain at f_o (Millard:     ``architecture.tendon_strain_at_one_norm_force``
``TendonForceLengthCurve/
strain_at_one_norm_force``;
Thelen: ``FmaxTendonStrain``)
``ignore_tendon_compliance``       tendon model (true → rigid)
=================================  ==========================================

Everything else (curve shapes, fibre damping, minimum activation, paths, ...) cannot be mapped
onto the VEXAT model's normalised curves; it is listed in :attr:`OpenSimMuscle.unmapped`.

OpenSim omits properties that equal the class default when it prints a model. The five
architectural properties are required unless ``use_opensim_defaults=True``, in which case the
OpenSim class defaults are filled in (and reported); the activation time constants always fall
back to the class defaults.

References
----------
Millard M., Uchida T., Seth A., Delp S. L. (2013) Flexing computational muscle: modeling and
simulation of musculotendon dynamics. J. Biomech. Eng. 135:021005.
Thelen D. G. (2003) Adjustment of muscle mechanics model parameters to simulate dynamic
contractions in older adults. J. Biomech. Eng. 125:70–77.
Seth A. et al. (2018) OpenSim: simulating musculoskeletal dynamics and neuromuscular control to
study human and animal movement. PLoS Comput. Biol. 14:e1006223.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "ARCHITECTURE_PROPERTIES",
    "SUPPORTED_TYPES",
    "OpenSimMuscle",
    "OsimError",
    "list_muscles",
    "muscle_parameters_from_osim",
    "read_osim_muscle",
]

SUPPORTED_TYPES = ("Millard2012EquilibriumMuscle", "Thelen2003Muscle")
#: Every OpenSim muscle class name we recognise as "a muscle" (for clearer errors).
_OTHER_MUSCLE_TYPES = (
    "Millard2012AccelerationMuscle",
    "DeGrooteFregly2016Muscle",
    "Schutte1993Muscle_Deprecated",
    "Delp1990Muscle_Deprecated",
    "RigidTendonMuscle",
    "McKibbenActuator",
    "Thelen2003Muscle_Deprecated",
)

#: OpenSim property -> (vexatlab argument, unit, allowed-range text)
ARCHITECTURE_PROPERTIES = {
    "max_isometric_force": ("max_isometric_force_N", "N"),
    "optimal_fiber_length": ("optimal_fiber_length_m", "m"),
    "tendon_slack_length": ("tendon_slack_length_m", "m"),
    "pennation_angle_at_optimal": ("pennation_angle_rad", "rad"),
    "max_contraction_velocity": ("max_contraction_velocity_lo_per_s", "optimal fiber lengths/s"),
}
ACTIVATION_PROPERTIES = {
    "activation_time_constant": ("activation_time_constant_s", "s"),
    "deactivation_time_constant": ("deactivation_time_constant_s", "s"),
}
#: OpenSim 4 class defaults of the properties above (Muscle / the two concrete classes).
OPENSIM_DEFAULTS = {
    "Millard2012EquilibriumMuscle": {
        "max_isometric_force": 1000.0,
        "optimal_fiber_length": 0.1,
        "tendon_slack_length": 0.2,
        "pennation_angle_at_optimal": 0.0,
        "max_contraction_velocity": 10.0,
        "activation_time_constant": 0.01,
        "deactivation_time_constant": 0.04,
    },
    "Thelen2003Muscle": {
        "max_isometric_force": 1000.0,
        "optimal_fiber_length": 0.1,
        "tendon_slack_length": 0.2,
        "pennation_angle_at_optimal": 0.0,
        "max_contraction_velocity": 10.0,
        "activation_time_constant": 0.015,
        "deactivation_time_constant": 0.05,
    },
}


class OsimError(ValueError):
    """An ``.osim`` file cannot be read or does not hold the requested muscle."""


@dataclass(frozen=True)
class OpenSimMuscle:
    """One muscle read from an ``.osim`` file.

    Attributes
    ----------
    name, type : str
        Muscle name and OpenSim class.
    source : str
        File it was read from.
    opensim_version : str
        ``OpenSimDocument`` ``Version`` attribute (e.g. ``"40600"``).
    values : dict
        vexatlab argument name -> value, for every mapped property.
    defaults_used : dict
        OpenSim property -> class default filled in because the file omits it.
    ignore_tendon_compliance : bool or None
        As stated in the file (None if absent, i.e. the OpenSim default false).
    unmapped : dict
        OpenSim property -> text value for every property that has no vexatlab counterpart.
    """

    name: str
    type: str
    source: str
    opensim_version: str
    values: dict[str, float]
    defaults_used: dict[str, float] = field(default_factory=dict)
    ignore_tendon_compliance: bool | None = None
    unmapped: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "type": self.type,
            "source": self.source,
            "opensim_version": self.opensim_version,
            "mapped": dict(self.values),
            "defaults_used": dict(self.defaults_used),
            "ignore_tendon_compliance": self.ignore_tendon_compliance,
            "unmapped": dict(self.unmapped),
            "notes": list(self.notes),
        }


#: Largest .osim file read [bytes] (full-body models are a few MB).
MAX_FILE_BYTES = 256 * 1024 * 1024
#: Deepest element nesting read (OpenSim models nest ~10-15 levels).
MAX_DEPTH = 200


def _parse(path: str | os.PathLike) -> ET.Element:
    """The XML tree of an .osim file, read with a size and a nesting-depth limit.

    Entities are not expanded beyond what expat allows (no external entities; expat's
    amplification limits apply), and a file nested deeper than :data:`MAX_DEPTH` is refused
    while it is read, before any recursive walk could exhaust the stack.
    """
    p = Path(path)
    if not p.is_file():
        raise OsimError(f"{p}: no such file")
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise OsimError(f"{p}: {size} bytes; allowed at most {MAX_FILE_BYTES} for an .osim file")
    depth = 0
    root: ET.Element | None = None
    try:
        for event, element in ET.iterparse(p, events=("start", "end")):
            if event == "start":
                depth += 1
                if root is None:
                    root = element
                if depth > MAX_DEPTH:
                    raise OsimError(
                        f"{p}: elements nested {depth} deep; allowed at most {MAX_DEPTH}"
                    )
            else:
                depth -= 1
    except ET.ParseError as exc:
        raise OsimError(f"{p}: not an XML file ({exc})") from None
    except UnicodeDecodeError as exc:
        raise OsimError(f"{p}: not an XML file (undecodable text: {exc.reason})") from None
    if root is None:
        raise OsimError(f"{p}: not an XML file (no root element)")
    if root.tag != "OpenSimDocument" and root.tag != "Model":
        raise OsimError(
            f"{p}: root element <{root.tag}> is not an OpenSim model (expected <OpenSimDocument>)"
        )
    return root


def _muscle_elements(root: ET.Element) -> list[ET.Element]:
    known = set(SUPPORTED_TYPES) | set(_OTHER_MUSCLE_TYPES)
    return [el for el in root.iter() if el.tag in known and el.get("name") is not None]


def list_muscles(path: str | os.PathLike) -> list[tuple[str, str]]:
    """(name, OpenSim class) of every muscle in the file."""
    return [(el.get("name"), el.tag) for el in _muscle_elements(_parse(path))]  # type: ignore[misc]


def _number(el: ET.Element, prop: str, muscle: str, src: str) -> float | None:
    child = el.find(prop)
    if child is None:
        return None
    text = (child.text or "").strip()
    try:
        value = float(text)
    except ValueError:
        raise OsimError(f"{src}: muscle {muscle!r}: <{prop}> = {text!r} is not a number") from None
    if not math.isfinite(value):
        raise OsimError(f"{src}: muscle {muscle!r}: <{prop}> = {text!r} is not finite")
    return value


def _check_range(prop: str, value: float, muscle: str, src: str) -> None:
    if prop == "pennation_angle_at_optimal":
        if not 0.0 <= value < 0.5 * math.pi:
            raise OsimError(
                f"{src}: muscle {muscle!r}: pennation_angle_at_optimal = {value!r} rad is "
                "outside the allowed range [0, pi/2)"
            )
        return
    if not value > 0.0:
        unit = {**ARCHITECTURE_PROPERTIES, **ACTIVATION_PROPERTIES}[prop][1]
        raise OsimError(
            f"{src}: muscle {muscle!r}: {prop} = {value!r} {unit} is outside the allowed "
            "range (0, inf)"
        )


def _flatten_unmapped(el: ET.Element, mapped: set[str], prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for child in el:
        if not isinstance(child.tag, str):
            continue  # comments
        key = f"{prefix}{child.tag}"
        if not prefix and child.tag in mapped:
            continue
        if child.tag == "GeometryPath":
            out[key] = "(muscle path: not used, vexatlab prescribes the path length)"
            continue
        if len(child):
            out.update(_flatten_unmapped(child, mapped, prefix=f"{key}/"))
        else:
            text = (child.text or "").strip()
            if prefix and f"{prefix}{child.tag}" in mapped:
                continue
            out[key] = text if text else "(all properties at their OpenSim defaults)"
    return out


def read_osim_muscle(
    path: str | os.PathLike, muscle: str, use_opensim_defaults: bool = False
) -> OpenSimMuscle:
    """Read one muscle's properties from an OpenSim model file.

    Parameters
    ----------
    path : path
        The ``.osim`` file.
    muscle : str
        The muscle's ``name`` attribute.
    use_opensim_defaults : bool
        Fill architectural properties the file omits with the OpenSim class defaults instead
        of raising.

    Raises
    ------
    OsimError
        (a ``ValueError``) not XML, not an OpenSim document, no such muscle, an unsupported
        muscle class, a missing or non-numeric property, or a value out of range.
    """
    src = str(path)
    root = _parse(path)
    elements = _muscle_elements(root)
    matches = [el for el in elements if el.get("name") == muscle]
    if not matches:
        available = ", ".join(f"{el.get('name')} ({el.tag})" for el in elements) or "none"
        raise OsimError(f"{src}: no muscle named {muscle!r}; muscles in the file: {available}")
    if len(matches) > 1:
        raise OsimError(f"{src}: {len(matches)} muscles are named {muscle!r}")
    el = matches[0]
    if el.tag not in SUPPORTED_TYPES:
        raise OsimError(
            f"{src}: muscle {muscle!r} is a {el.tag}; supported types: {', '.join(SUPPORTED_TYPES)}"
        )
    defaults = OPENSIM_DEFAULTS[el.tag]
    values: dict[str, float] = {}
    used: dict[str, float] = {}
    for prop, (arg, _unit) in ARCHITECTURE_PROPERTIES.items():
        v = _number(el, prop, muscle, src)
        if v is None:
            if not use_opensim_defaults:
                raise OsimError(
                    f"{src}: muscle {muscle!r} ({el.tag}) has no <{prop}> property (OpenSim "
                    f"omits properties at their default {defaults[prop]!r}; pass "
                    "--use-opensim-defaults to accept it)"
                )
            v = defaults[prop]
            used[prop] = v
        _check_range(prop, v, muscle, src)
        values[arg] = v
    for prop, (arg, _unit) in ACTIVATION_PROPERTIES.items():
        v = _number(el, prop, muscle, src)
        if v is None:
            v = defaults[prop]
            used[prop] = v
        _check_range(prop, v, muscle, src)
        values[arg] = v
    mapped = (
        set(ARCHITECTURE_PROPERTIES) | set(ACTIVATION_PROPERTIES) | {"ignore_tendon_compliance"}
    )
    if el.tag == "Millard2012EquilibriumMuscle":
        curve = el.find("TendonForceLengthCurve")
        e = _number(curve, "strain_at_one_norm_force", muscle, src) if curve is not None else None
        if e is not None:
            mapped.add("TendonForceLengthCurve/strain_at_one_norm_force")
    else:
        e = _number(el, "FmaxTendonStrain", muscle, src)
        if e is not None:
            mapped.add("FmaxTendonStrain")
    if e is not None:
        if not 0.0 < e < 1.0:
            raise OsimError(
                f"{src}: muscle {muscle!r}: tendon strain at one normalised force = {e!r} is "
                "outside the allowed range (0, 1)"
            )
        values["tendon_strain_at_one_norm_force"] = e
    itc = el.find("ignore_tendon_compliance")
    ignore = None
    if itc is not None:
        t = (itc.text or "").strip().lower()
        if t not in ("true", "false"):
            raise OsimError(
                f"{src}: muscle {muscle!r}: <ignore_tendon_compliance> = {t!r}; "
                "allowed true or false"
            )
        ignore = t == "true"
    unmapped = _flatten_unmapped(el, mapped)
    notes = [
        "curve shapes are not mapped: the VEXAT/Hill curves use the cat soleus normalised "
        "defaults (Table 1 F-I)"
    ]
    if e is None:
        notes.append(
            "tendon strain at one normalised force not in the file (OpenSim default "
            f"{0.049 if el.tag == 'Millard2012EquilibriumMuscle' else 0.033}); the cat soleus "
            "1.375/30 = 0.0458 is used"
        )
    return OpenSimMuscle(
        name=muscle,
        type=el.tag,
        source=src,
        opensim_version=root.get("Version", "unknown"),
        values=values,
        defaults_used=used,
        ignore_tendon_compliance=ignore,
        unmapped=unmapped,
        notes=tuple(notes),
    )


def muscle_parameters_from_osim(
    path: str | os.PathLike,
    muscle: str,
    tendon: str | None = None,
    model: str = "vexat",
    use_opensim_defaults: bool = False,
):
    """A vexatlab parameter set for one OpenSim muscle, plus the mapping record.

    Parameters
    ----------
    tendon : {"elastic", "rigid"}, optional
        Default: rigid if the file sets ``ignore_tendon_compliance`` true, else elastic.

    Returns
    -------
    (MuscleParameters, OpenSimMuscle)
    """
    from vexatlab.fitting.architecture import muscle_from_architecture

    m = read_osim_muscle(path, muscle, use_opensim_defaults=use_opensim_defaults)
    if tendon is None:
        tendon = "rigid" if m.ignore_tendon_compliance else "elastic"
    v = m.values
    params = muscle_from_architecture(
        v["max_isometric_force_N"],
        v["optimal_fiber_length_m"],
        v["pennation_angle_rad"],
        v["max_contraction_velocity_lo_per_s"],
        v["tendon_slack_length_m"],
        tendon=tendon,
        model=model,
        name=f"{m.name} (OpenSim {m.type})",
        activation_time_constant_s=v["activation_time_constant_s"],
        deactivation_time_constant_s=v["deactivation_time_constant_s"],
        tendon_strain_at_one_norm_force=v.get("tendon_strain_at_one_norm_force"),
        notes=f"from {Path(m.source).name}",
    )
    return params, m
