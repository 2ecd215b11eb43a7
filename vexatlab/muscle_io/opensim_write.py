"""Write a vexatlab muscle as a one-muscle OpenSim 4 model (``vexatlab muscle to-opensim``).

Which sets can be written, and as what:

* a ``hill`` set with an ``[opensim]`` table (imported from OpenSim, or built for it) ->
  ``Millard2012EquilibriumMuscle`` with every property it carries: the muscle OpenSim loads is
  the one vexatlab runs;
* a ``thelen2003`` set (elastic tendon) -> ``Thelen2003Muscle``, property for property;
* a ``degroote2016`` set -> ``DeGrooteFregly2016Muscle``, property for property (vexatlab's
  activation floor has no OpenSim counterpart and is reported);
* a ``hill`` set without it (the cat soleus presets, the App. B fits) has the 2023 reference's
  Bézier curves, which OpenSim's curve families cannot represent. It is refused, unless
  ``opensim_curves=True``: then its architecture, activation constants and tendon strain are
  written with OpenSim's default curve families, and the largest difference of each curve from
  the set's own is reported, so nobody mistakes the file for the same muscle;
* a ``vexat`` set is refused: OpenSim has no VEXAT muscle class.

The model is the smallest one OpenSim can load: a 1 kg block on a slider joint, the muscle's path
running from the ground origin to the block, so the path length is the slider coordinate (the
layout of the fixtures in ``tests/fixtures/opensim``). Numbers are written with ``repr``, so
reading the file back gives the same floats.
"""

from __future__ import annotations

import dataclasses
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

__all__ = ["OpenSimExport", "OsimExportError", "osim_document", "write_osim"]


class OsimExportError(ValueError):
    """A parameter set cannot be written as an OpenSim muscle."""


@dataclass(frozen=True)
class OpenSimExport:
    """What was written: the class, and what the file does not carry.

    Attributes
    ----------
    opensim_class : str
        ``Millard2012EquilibriumMuscle`` or ``DeGrooteFregly2016Muscle``.
    curve_differences : dict
        Only with ``opensim_curves=True``: curve name -> largest |OpenSim default − set's curve|
        on the curve's domain.
    notes : tuple of str
        What differs between the file and the set.
    """

    opensim_class: str
    curve_differences: dict[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


def _num(x: float) -> str:
    return repr(float(x))


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib: str) -> ET.Element:
    el = ET.SubElement(parent, tag, attrib)
    if text is not None:
        el.text = text
    return el


def _model_skeleton(model_name: str) -> tuple[ET.Element, ET.Element]:
    """(OpenSimDocument root, the ForceSet's <objects>) of a block on a slider joint."""
    doc = ET.Element("OpenSimDocument", Version="40600")
    model = _sub(doc, "Model", name=model_name)
    _sub(model, "Ground", name="ground")
    bodies = _sub(_sub(model, "BodySet", name="bodyset"), "objects")
    block = _sub(bodies, "Body", name="block")
    _sub(block, "mass", "1")
    _sub(block, "mass_center", "0 0 0")
    _sub(block, "inertia", "0.01 0.01 0.01 0 0 0")
    joints = _sub(_sub(model, "JointSet", name="jointset"), "objects")
    slider = _sub(joints, "SliderJoint", name="slider")
    _sub(slider, "socket_parent_frame", "/ground")
    _sub(slider, "socket_child_frame", "/bodyset/block")
    coords = _sub(slider, "coordinates")
    _sub(coords, "Coordinate", name="slider_coord_0")
    forces = _sub(_sub(model, "ForceSet", name="forceset"), "objects")
    for element in model:
        if element.tag.endswith("Set"):
            _sub(element, "groups")
    return doc, forces


def _path(muscle: ET.Element) -> None:
    path = _sub(muscle, "GeometryPath", name="path")
    point_set = _sub(path, "PathPointSet")
    points = _sub(point_set, "objects")
    for name, frame in (("origin", "/ground"), ("insertion", "/bodyset/block")):
        pt = _sub(points, "PathPoint", name=name)
        _sub(pt, "socket_parent_frame", frame)
        _sub(pt, "location", "0 0 0")
    _sub(point_set, "groups")


def _millard(parent: ET.Element, name: str, params, own, notes: list[str]) -> None:
    from vexatlab.params.opensim import CURVE_TABLES

    arch, act = params.architecture, params.activation
    m = _sub(parent, "Millard2012EquilibriumMuscle", name=name)
    _sub(m, "min_control", _num(act.minimum_activation))
    _sub(m, "max_control", "1")
    _path(m)
    for tag, value in (
        ("max_isometric_force", arch.max_isometric_force_N),
        ("optimal_fiber_length", arch.optimal_fiber_length_m),
        ("tendon_slack_length", arch.tendon_slack_length_m),
        ("pennation_angle_at_optimal", arch.pennation_angle_rad),
        ("max_contraction_velocity", arch.max_contraction_velocity_lo_per_s),
    ):
        _sub(m, tag, _num(value))
    _sub(m, "ignore_tendon_compliance", "true" if params.tendon == "rigid" else "false")
    _sub(m, "ignore_activation_dynamics", "true" if own.ignore_activation_dynamics else "false")
    _sub(m, "fiber_damping", _num(own.fiber_damping))
    _sub(m, "activation_time_constant", _num(act.activation_time_constant_s))
    _sub(m, "deactivation_time_constant", _num(act.deactivation_time_constant_s))
    _sub(m, "minimum_activation", _num(act.minimum_activation))
    _sub(m, "maximum_pennation_angle", _num(own.maximum_pennation_angle))
    for table, (attr, _cls) in CURVE_TABLES.items():
        curve = getattr(own, attr)
        el = _sub(m, table, name=f"{name}_{table}")
        for f in dataclasses.fields(curve):
            value = getattr(curve, f.name)
            if value is not None:
                _sub(el, f.name, _num(value))
    if params.tendon == "rigid" and not own.clamp_compressive_fiber_force:
        notes.append(
            "clamp_compressive_fiber_force is false: OpenSim always clamps a rigid-tendon fibre "
            "force below 0 at 0, so the file pulls less where the damping pushes"
        )
    if act.minimum_activation < 0.01 and params.tendon == "elastic" and not own.damped:
        notes.append(
            f"minimum_activation {act.minimum_activation!r} is below 0.01: OpenSim refuses it "
            "for an undamped elastic-tendon Millard muscle"
        )


def _degroote(parent: ET.Element, name: str, params, tendon: str, notes: list[str]) -> None:
    m = _sub(parent, "DeGrooteFregly2016Muscle", name=name)
    _sub(m, "min_control", "0")
    _sub(m, "max_control", "1")
    _path(m)
    for tag, value in (
        ("max_isometric_force", params.max_isometric_force_N),
        ("optimal_fiber_length", params.optimal_fiber_length_m),
        ("tendon_slack_length", params.tendon_slack_length_m),
        ("pennation_angle_at_optimal", params.pennation_angle_at_optimal_rad),
        ("max_contraction_velocity", params.max_contraction_velocity_lo_per_s),
    ):
        _sub(m, tag, _num(value))
    _sub(m, "ignore_tendon_compliance", "true" if tendon == "rigid" else "false")
    _sub(m, "activation_time_constant", _num(params.activation_time_constant_s))
    _sub(m, "deactivation_time_constant", _num(params.deactivation_time_constant_s))
    _sub(m, "active_force_width_scale", _num(params.active_force_width_scale))
    _sub(m, "fiber_damping", _num(params.fiber_damping))
    _sub(m, "passive_fiber_strain_at_one_norm_force",
         _num(params.passive_fiber_strain_at_one_norm_force))  # fmt: skip
    _sub(m, "tendon_strain_at_one_norm_force", _num(params.tendon_strain_at_one_norm_force))
    _sub(m, "activation_dynamics_smoothing", _num(params.activation_dynamics_smoothing))
    _sub(m, "tendon_compliance_dynamics_mode", "explicit")
    notes.append(
        f"vexatlab's activation floor {params.minimum_activation!r} has no OpenSim counterpart "
        "(DeGrooteFregly2016Muscle's activation is bounded by min_control = 0)"
    )
    if params.activation_dynamics != "opensim":
        notes.append(
            f"the set's activation rule is {params.activation_dynamics!r}; OpenSim runs its own "
            'tanh-smoothed De Groote rule (activation_dynamics = "opensim" here)'
        )
    if tendon == "elastic" and params.fiber_damping > 0.0 and (
            params.fiber_velocity_solve == "with-damping"):  # fmt: skip
        notes.append(
            f"fiber_damping {params.fiber_damping!r} with the velocity solve with the damping: "
            "OpenSim's explicit mode leaves the damping out of the fibre velocity "
            '(fiber_velocity_solve = "without-damping" here)'
        )


def _thelen(parent: ET.Element, name: str, params, notes: list[str]) -> None:
    m = _sub(parent, "Thelen2003Muscle", name=name)
    # the excitation floor is the activation floor, as OpenSim's default min_control
    _sub(m, "min_control", _num(params.minimum_activation))
    _sub(m, "max_control", "1")
    _path(m)
    for tag, value in (
        ("max_isometric_force", params.max_isometric_force_N),
        ("optimal_fiber_length", params.optimal_fiber_length_m),
        ("tendon_slack_length", params.tendon_slack_length_m),
        ("pennation_angle_at_optimal", params.pennation_angle_at_optimal_rad),
        ("max_contraction_velocity", params.max_contraction_velocity_lo_per_s),
        ("FmaxTendonStrain", params.fmax_tendon_strain),
        ("FmaxMuscleStrain", params.fmax_muscle_strain),
        ("KshapeActive", params.kshape_active),
        ("KshapePassive", params.kshape_passive),
        ("Af", params.af),
        ("Flen", params.flen),
        ("fv_linear_extrap_threshold", params.fv_linear_extrap_threshold),
        ("maximum_pennation_angle", params.maximum_pennation_angle_rad),
        ("activation_time_constant", params.activation_time_constant_s),
        ("deactivation_time_constant", params.deactivation_time_constant_s),
        ("minimum_activation", params.minimum_activation),
    ):
        _sub(m, tag, _num(value))
    _sub(m, "ignore_tendon_compliance", "false")
    del notes


def _curve_gap(a, b, lo: float, hi: float) -> float:
    x = np.linspace(lo, hi, 2001)
    return float(np.max(np.abs(a(x) - b(x))))


def _with_default_curves(params):
    """A Hill set's architecture on OpenSim's default curve families, and how far each curve
    moved."""
    from vexatlab.curves.opensim_curves import TendonForceLengthCurve
    from vexatlab.params.opensim import OpenSimMillard

    strain = params.architecture.tendon_strain_at_one_norm_force
    own = OpenSimMillard(
        fiber_damping=0.1 if params.tendon == "elastic" else 0.0,
        tendon_force_length=TendonForceLengthCurve(strain_at_one_norm_force=strain),
    )
    converted = params.replace(opensim=own)
    ours, theirs = params.curves, converted.curves
    gaps = {
        "active_force_length": _curve_gap(ours["active_force_length"],
                                          theirs["active_force_length"], 0.3, 2.0),
        "force_velocity": _curve_gap(ours["force_velocity"], theirs["force_velocity"], -1.0, 1.0),
        "fiber_force_length": _curve_gap(ours["fiber_force_length"],
                                         theirs["fiber_force_length"], 0.8, 1.7),
        "tendon_force_length": _curve_gap(ours["tendon_force_length"],
                                          theirs["tendon_force_length"], 1.0, 1.0 + strain),
    }  # fmt: skip
    return converted, gaps


def osim_document(params, *, muscle_name: str = "muscle", tendon: str | None = None,
                  opensim_curves: bool = False) -> tuple[ET.Element, OpenSimExport]:  # fmt: skip
    """The ``.osim`` XML tree of a one-muscle model holding ``params``.

    Parameters
    ----------
    params : MuscleParameters, DeGroote2016Parameters or Thelen2003Parameters
    muscle_name : str
        The muscle's ``name`` in the model.
    tendon : {"elastic", "rigid"}, optional
        Must be the set's own tendon if given (every set states its own).
    opensim_curves : bool
        Write a Hill set without an ``[opensim]`` table on OpenSim's default curve families
        (reported as differences), instead of refusing it.

    Raises
    ------
    OsimExportError
        A VEXAT set, a Hill set with the reference's curves (without ``opensim_curves``), or a
        set of another model.
    """
    from vexatlab.models import registry
    from vexatlab.models.degroote2016 import DeGroote2016Parameters
    from vexatlab.models.thelen2003 import Thelen2003Parameters
    from vexatlab.params import MuscleParameters

    if not muscle_name or any(c in muscle_name for c in "/<>&\"' "):
        raise OsimExportError(
            f"muscle name {muscle_name!r}: allowed a non-empty name without spaces, slashes or "
            "XML markup characters"
        )
    notes: list[str] = []
    gaps: dict[str, float] = {}
    doc, forces = _model_skeleton(f"vexatlab_{muscle_name}")
    if isinstance(params, DeGroote2016Parameters):
        if tendon is not None and tendon != params.tendon:
            raise OsimExportError(
                f"{params.name}: the set is for the {params.tendon} tendon, not {tendon!r}"
            )
        tendon = params.tendon
        _degroote(forces, muscle_name, params, tendon, notes)
        cls = "DeGrooteFregly2016Muscle"
    elif isinstance(params, Thelen2003Parameters):
        tendon = params.tendon if tendon is None else tendon
        if tendon != "elastic" or params.tendon != "elastic":
            raise OsimExportError(
                f"{params.name}: a thelen2003 set for the rigid tendon; OpenSim 4.6's "
                "Thelen2003Muscle refuses ignore_tendon_compliance (allowed: tendon = elastic)"
            )
        _thelen(forces, muscle_name, params, notes)
        cls = "Thelen2003Muscle"
    elif isinstance(params, MuscleParameters):
        if params.model != "hill":
            raise OsimExportError(
                f"{params.name}: a {params.model!r} set; OpenSim has no class for it (only hill "
                "sets, as Millard2012EquilibriumMuscle, and degroote2016 sets can be written)"
            )
        if tendon is not None and tendon != params.tendon:
            raise OsimExportError(
                f"{params.name}: the set is for the {params.tendon} tendon, not {tendon!r}"
            )
        if params.opensim is None:
            if not opensim_curves:
                raise OsimExportError(
                    f"{params.name}: its curves are the 2023 reference's Bézier curves, which "
                    "OpenSim's curve families cannot represent; pass --opensim-curves to write "
                    "its architecture on OpenSim's default curves (the differences are reported)"
                )
            params, gaps = _with_default_curves(params)
            notes.append(
                "written on OpenSim's default curve families, not the set's own curves: "
                + ", ".join(f"{k} moves by up to {v:.3g}" for k, v in gaps.items())
            )
        _millard(forces, muscle_name, params, params.opensim, notes)
        cls = "Millard2012EquilibriumMuscle"
    else:
        name = registry.model_of(params)
        raise OsimExportError(
            f"a {name or type(params).__name__} set cannot be written as an OpenSim muscle "
            "(allowed: hill, degroote2016, thelen2003)"
        )
    ET.indent(doc, space="\t")
    return doc, OpenSimExport(cls, gaps, tuple(notes))


def write_osim(path: str | os.PathLike, params, **kwargs) -> OpenSimExport:
    """Write :func:`osim_document` to ``path`` atomically (UTF-8 XML)."""
    from vexatlab._io import atomic_write_text

    doc, export = osim_document(params, **kwargs)
    text = '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(doc, encoding="unicode")
    atomic_write_text(path, text + "\n")
    return export
