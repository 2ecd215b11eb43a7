"""Test helpers: cat soleus parameter sets built from the spec's control-point tables.

As an independent cross-check of the presets (``vexatlab.presets``), :func:`spec_cat_soleus`
builds a stand-in with the presets' attribute names from the tables of spec model.md §4.9 and
the constants of §1.2 / §5. The tables are read from a verbatim copy of that section kept with
the tests (tests/fixtures/spec/model_control_points_cat_soleus.md), so the suite needs no file
outside the repository; :func:`test_control_point_fixture_is_the_spec_section` checks the copy
against the spec when ``shared/`` is checked out beside the repository. :func:`cat_soleus` is
the real preset (an import or construction error fails the test that uses it).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from types import MappingProxyType

import numpy as np

from vexatlab.curves.bezier import BezierCurve

#: verbatim copy of spec model.md §4.9 (cat soleus tables), kept with the tests
SPEC = Path(__file__).resolve().parent / "fixtures" / "spec" / "model_control_points_cat_soleus.md"
#: the spec itself, when ``shared/`` is checked out beside the repository (as CI does)
SPEC_SOURCE = Path(__file__).resolve().parents[1].parent / "shared" / "spec" / "model.md"
SECTION_START = "### 4.9 Numeric control points"
SECTION_END = "#### Rabbit psoas fibril"
EPS = float(np.finfo(float).eps)

_TABLE_NAMES = {
    "activeForceLengthCurve": "active_force_length",
    "activeForceLengthCalibratedCurve": "active_force_length_calibrated",
    "fiberForceVelocityCurve": "force_velocity",
    "fiberForceLengthCurve": "fiber_force_length",
    "forceLengthECMHalfCurve": "ecm_half",
    "forceLengthProximalTitinCurve": "titin_proximal",
    "forceLengthDistalTitinCurve": "titin_distal",
    "tendonForceLengthCurve": "tendon_force_length",
    "tendonStiffnessCurve": "tendon_stiffness",
    "compressiveForceLengthCurve": "compressive",
}


def _parse_tables() -> dict[str, dict[str, BezierCurve]]:
    text = SPEC.read_text()
    sets: dict[str, dict[str, BezierCurve]] = {"ET": {}, "RT": {}}
    head = re.compile(
        r"\*\*(ET|RT) (\w+)\*\* — (\d+) segment\(s\); xEnd=\[([^\]]+)\], yEnd=\[([^\]]+)\], "
        r"dydxEnd=\[([^\]]+)\]"
    )
    lines = text.splitlines()
    for i, line in enumerate(lines):
        m = head.match(line)
        if not m or m.group(2) not in _TABLE_NAMES:
            continue
        which, cname, nseg = m.group(1), m.group(2), int(m.group(3))
        vec = [[float(v) for v in m.group(k).split(",")] for k in (4, 5, 6)]
        rows = []
        j = i + 1
        while len(rows) < nseg:
            ln = lines[j]
            j += 1
            if not ln.startswith("| ") or ln.startswith("| seg") or ln.startswith("|---"):
                continue
            cells = [c.strip() for c in ln.strip().strip("|").split("|")][1:]
            rows.append([[float(v) for v in c.split(",")] for c in cells])
        cp = np.array(rows)
        sets[which][_TABLE_NAMES[cname]] = BezierCurve(
            cp, name=_TABLE_NAMES[cname], x_end=vec[0], y_end=vec[1], dydx_end=vec[2]
        )
    return sets


_CACHE: dict = {}


def _curve_sets():
    if "sets" not in _CACHE:
        _CACHE["sets"] = _parse_tables()
    return _CACHE["sets"]


def _calibrated_fv(fv: BezierCurve) -> BezierCurve:
    # reference createFittedMuscleCurves l.287-301: xpts*0.95, xEnd*0.95, dydxEnd/0.95
    cp = fv.control_points.copy()
    cp[:, :, 0] *= 0.95
    return BezierCurve(
        cp,
        name="force_velocity_calibrated",
        x_end=tuple(0.95 * v for v in fv.x_end),
        y_end=fv.y_end,
        dydx_end=tuple(v / 0.95 for v in fv.dydx_end),
    )


@dataclasses.dataclass(frozen=True)
class Architecture:
    max_isometric_force_N: float = 21.4981342564
    optimal_fiber_length_m: float = 0.0428571429
    pennation_angle_rad: float = 7.0 * math.pi / 180.0
    max_contraction_velocity_lo_per_s: float = 4.65
    tendon_slack_length_m: float = 0.0304511278
    tendon_strain_at_one_norm_force: float = 0.0458333333
    tendon_damping_linear_s: float = 0.0565
    tendon_damping_constant: float = 0.0
    numerical_damping: float = 1e-4

    @property
    def fixed_width_m(self) -> float:
        return self.optimal_fiber_length_m * math.sin(self.pennation_angle_rad)

    @property
    def minimum_fiber_length_m(self) -> float:
        return math.sqrt(self.fixed_width_m**2 + EPS)

    @property
    def minimum_fiber_length_along_tendon_m(self) -> float:
        return math.sqrt(EPS)


@dataclasses.dataclass(frozen=True)
class Sarcomere:
    actin_length_norm: float = 0.46185567010309275
    myosin_half_length_norm: float = 0.32989690721649489
    myosin_bare_half_length_norm: float = 0.017525773195876282
    z_line_length_norm: float = 0.020618556701030931
    zero_force_length_norm: float = 0.52371134020618559
    t12_length_norm: float = 0.041237113402061862
    igd_fixed_length_norm: float = 0.32989690721649489
    titin_fixed_length_norm: float = 0.37113402061855677
    ecm_fraction: float = 0.56
    crossbridge_stiffness_norm: float = 49.1138626
    crossbridge_damping_norm: float = 0.346562816
    crossbridge_cycling_damping: float = 1.0
    sliding_time_constant_s: float = 0.001
    low_activation_threshold: float = 0.05
    low_activation_gain: float = 1000.0
    force_velocity_calibration_factor: float = 0.95
    titin_actin_damping_passive: float = 0.1
    titin_actin_damping_active_max: float = 71.9
    titin_activation_threshold: float = 0.1
    smooth_step_radius: float = 0.01
    titin_actin_bond_min_length_norm: float = 0.871524586
    pevk_actin_attachment_point: float = 0.625
    ecm_damping_norm: float = 0.0
    scale_ecm: float = 1.0
    scale_titin_proximal: float = 1.0
    scale_titin_distal: float = 1.0
    titin_failure_force_norm: float = 5.14


@dataclasses.dataclass(frozen=True)
class Activation:
    activation_time_constant_s: float = 0.113
    deactivation_time_constant_s: float = 0.142
    minimum_activation: float = 0.0


@dataclasses.dataclass(frozen=True)
class StandInParameters:
    name: str
    tendon: str
    fit: str
    architecture: Architecture
    sarcomere: Sarcomere
    activation: Activation
    curves: MappingProxyType
    use_calibrated_curves: bool = True
    use_wlc_titin: bool = False

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)


def spec_cat_soleus(tendon: str = "elastic", model: str = "vexat") -> StandInParameters:
    """The §9 set-up: cat soleus, Kirsch Fig. 12 fit, β_A = 71.9, curves from §4.9."""
    sets = _curve_sets()
    curves = dict(sets["ET"])
    if tendon == "rigid":
        curves.update(sets["RT"])
    curves["force_velocity_calibrated"] = _calibrated_fv(curves["force_velocity"])
    sar = Sarcomere()
    if tendon == "rigid":
        sar = dataclasses.replace(
            sar,
            crossbridge_stiffness_norm=41.7974401,
            crossbridge_damping_norm=0.338204295,
            titin_actin_bond_min_length_norm=0.867659554,
        )
    return StandInParameters(
        name=f"spec cat soleus {tendon} {model}",
        tendon=tendon,
        fit="fig12",
        architecture=Architecture(),
        sarcomere=sar,
        activation=Activation(),
        curves=MappingProxyType(curves),
        use_calibrated_curves=(model == "vexat"),
    )


def cat_soleus(tendon: str = "elastic", model: str = "vexat"):
    """The real preset (Kirsch Fig. 12 fit); a broken preset raises."""
    from vexatlab.presets import cat_soleus as preset

    return preset(tendon=tendon, fit="fig12", model=model)


def _section(text: str) -> str:
    start = text.index(SECTION_START)
    return text[start : text.index(SECTION_END, start)]
