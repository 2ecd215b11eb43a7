"""Static tendon force of ``degroote2016`` against OpenSim 4.6's ``DeGrooteFregly2016Muscle``.

OpenSim is not a vexatlab dependency: install it in a throwaway virtual environment and point
this script at that interpreter (it re-runs itself there for the OpenSim half)::

    python3 -m venv /tmp/osimvenv && /tmp/osimvenv/bin/pip install opensim numpy
    python benchmarks/degroote_opensim_static.py --opensim-python /tmp/osimvenv/bin/python

The OpenSim half builds a one-muscle model (a block on a slider joint; the path runs from the
ground origin to the block, so the path length is the slider coordinate), with the
``cat-soleus-kbr1994`` preset's properties, for the elastic tendon (explicit mode) and the
rigid tendon (``ignore_tendon_compliance``). For every (activation, path length) of the grid it
locks the coordinate at zero speed, sets the activation state, calls ``equilibrateMuscles`` and
reads the tendon force, fibre length and normalised tendon force. The vexatlab half solves the
same static equilibrium (``Model.initial_state``) and prints the differences.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

ACTIVATIONS = (0.05, 0.1, 0.2283, 0.5, 1.0)
#: path length offsets from the Kirsch operating point at 5 N [m]
OFFSETS_M = (-4e-3, -2e-3, 0.0, 2e-3, 5e-3)


def opensim_half(spec: dict) -> dict:
    """Run in the OpenSim interpreter: static tendon forces of DeGrooteFregly2016Muscle."""
    import opensim as osim

    p = spec["parameters"]
    results = {}
    for tendon in ("elastic", "rigid"):
        model = osim.Model()
        block = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(0.01))
        model.addBody(block)
        slider = osim.SliderJoint("slider", model.getGround(), block)
        model.addJoint(slider)
        m = osim.DeGrooteFregly2016Muscle()
        m.setName("dg")
        m.set_max_isometric_force(p["max_isometric_force_N"])
        m.set_optimal_fiber_length(p["optimal_fiber_length_m"])
        m.set_tendon_slack_length(p["tendon_slack_length_m"])
        m.set_pennation_angle_at_optimal(p["pennation_angle_at_optimal_rad"])
        m.set_max_contraction_velocity(p["max_contraction_velocity_lo_per_s"])
        m.set_tendon_strain_at_one_norm_force(p["tendon_strain_at_one_norm_force"])
        m.set_passive_fiber_strain_at_one_norm_force(p["passive_fiber_strain_at_one_norm_force"])
        m.set_active_force_width_scale(p["active_force_width_scale"])
        m.set_fiber_damping(p["fiber_damping"])
        m.set_activation_time_constant(p["activation_time_constant_s"])
        m.set_deactivation_time_constant(p["deactivation_time_constant_s"])
        m.set_ignore_tendon_compliance(tendon == "rigid")
        m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0.0, 0.0, 0.0))
        m.addNewPathPoint("insertion", block, osim.Vec3(0.0, 0.0, 0.0))
        model.addForce(m)
        model.finalizeConnections()
        state = model.initSystem()
        coord = slider.getCoordinate()
        rows = []
        for a, lp in spec["points"][tendon]:
            coord.setValue(state, lp)
            coord.setSpeedValue(state, 0.0)
            m.setActivation(state, a)
            model.equilibrateMuscles(state)
            model.realizeDynamics(state)
            rows.append({
                "activation": a,
                "path_length_m": m.getLength(state),
                "tendon_force_N": m.getTendonForce(state),
                "fiber_length_m": m.getFiberLength(state),
            })
        results[tendon] = rows
    results["version"] = osim.GetVersion()
    return results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--opensim-python", help="interpreter that has the opensim package")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        spec = json.loads(Path(args.worker).read_text())
        print(json.dumps(opensim_half(spec)))
        return
    if not args.opensim_python:
        ap.error("--opensim-python is required (OpenSim is not a vexatlab dependency)")

    import dataclasses
    import tempfile

    from vexatlab.models import degroote2016 as D

    p = D.cat_soleus_kbr1994()
    points = {}
    for tendon in ("elastic", "rigid"):
        lp0 = D.MODEL.operating_point(p, tendon, 5.0).path_length_m
        points[tendon] = [(a, lp0 + d) for a in ACTIVATIONS for d in OFFSETS_M]
    spec = {"parameters": dataclasses.asdict(p), "points": points}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "spec.json"
        path.write_text(json.dumps(spec))
        proc = subprocess.run([args.opensim_python, __file__, "--worker", str(path)],
                              capture_output=True, text=True, check=True)  # fmt: skip
    osim = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"OpenSim {osim['version']}; vexatlab degroote2016, preset cat-soleus-kbr1994")
    for tendon in ("elastic", "rigid"):
        worst_f = worst_l = 0.0
        for row in osim[tendon]:
            a, lp = row["activation"], row["path_length_m"]
            packed = D.MODEL.pack(p, tendon)
            x = D.MODEL.initial_state(p, packed, a, lp, 0.0, tendon)
            _, o = D.outputs_at(p, tendon, a, x, lp, 0.0)
            df = abs(o["tendon_force_N"] - row["tendon_force_N"]) / abs(row["tendon_force_N"])
            dl = abs(o["fiber_length_m"] - row["fiber_length_m"])
            worst_f, worst_l = max(worst_f, df), max(worst_l, dl)
            print(f"{tendon:7s} a={a:<6g} lP={lp:.6f} m  F_osim={row['tendon_force_N']:.12g} N"
                  f"  F_here={o['tendon_force_N']:.12g} N  rel {df:.2e}  d_lM {dl:.2e} m")
        print(f"{tendon}: largest relative tendon-force difference {worst_f:.3e}, "
              f"largest fibre-length difference {worst_l:.3e} m over {len(osim[tendon])} points")
    sys.stdout.flush()
    assert math.isfinite(worst_f)


if __name__ == "__main__":
    main()
