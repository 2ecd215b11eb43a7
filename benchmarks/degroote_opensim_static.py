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

``--trial`` adds a 1 s constant-excitation trial at the 5 N Kirsch operating point on a smooth
path (five cosines, 4-67 Hz, 1.6 mm peak-to-peak at most, zero velocity at t = 0), prescribed
in OpenSim as a natural cubic spline through 4 kHz samples and given to vexatlab at 20 kHz:
the RMS tendon-force difference as a fraction of the response RMS, and both wall times.

Measured (OpenSim 4.6-2026-06-22-85aaf64, 2026-12-18, 2 cores shared with a CI run): static
tendon force within 1.07e-9 relative (elastic; fibre length within 2.1e-13 m) and 3.3e-16
(rigid) over the 25 points; trial RMS difference 0.0032 % (elastic) and 0.0019 % (rigid) of
the response RMS (1.44 N, 1.82 N), wall time 0.29 s / 0.06 s here against 12.7 s / 14.6 s in
OpenSim.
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
    if spec.get("trial"):
        results["trial"] = opensim_trial(spec)
    return results


def _build(osim, p: dict, tendon: str):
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
    return model, slider, m


def opensim_trial(spec: dict) -> dict:
    """A constant-excitation trial on a smooth prescribed path (a natural cubic spline,
    ``SimmSpline``, through the path sampled at ``spline_fs_hz``): tendon force at the output
    times, and the wall time of the integration."""
    import time

    import numpy as np
    import opensim as osim

    tr = spec["trial"]
    out = {}
    for tendon in ("elastic", "rigid"):
        model, slider, m = _build(osim, spec["parameters"], tendon)
        ts = np.asarray(tr["spline_time_s"])
        xs = np.asarray(tr[f"spline_path_m_{tendon}"])
        spline = osim.SimmSpline()
        for t, x in zip(ts, xs, strict=True):
            spline.addPoint(float(t), float(x))
        coord = slider.getCoordinate()
        coord.setPrescribedFunction(spline)
        coord.setDefaultIsPrescribed(True)
        ctrl = osim.PrescribedController()
        ctrl.addActuator(m)
        ctrl.prescribeControlForActuator("dg", osim.Constant(tr[f"excitation_{tendon}"]))
        model.addController(ctrl)
        model.finalizeConnections()
        state = model.initSystem()
        m.setActivation(state, tr[f"excitation_{tendon}"])
        model.equilibrateMuscles(state)
        manager = osim.Manager(model)
        manager.setIntegratorAccuracy(tr["accuracy"])
        manager.initialize(state)
        forces = []
        t0 = time.perf_counter()
        for t in tr["time_s"]:
            if t > 0.0:
                state = manager.integrate(float(t))
            model.realizeDynamics(state)
            forces.append(m.getTendonForce(state))
        out[tendon] = {"tendon_force_N": forces, "wall_s": time.perf_counter() - t0}
    return out


#: smooth perturbation x(t) = Σ a_k (1 − cos ω_k t): x(0) = x'(0) = 0 (the trial starts at rest)
TRIAL_COMPONENTS = ((0.3e-3, 4.0), (0.25e-3, 11.0), (0.2e-3, 23.0), (0.15e-3, 41.0),
                    (0.1e-3, 67.0))  # fmt: skip
TRIAL_FORCE_N = 5.0


def _path(t, lp0: float):
    import numpy as np

    x = sum(a * (1.0 - np.cos(2 * np.pi * f * t)) for a, f in TRIAL_COMPONENTS)
    v = sum(a * 2 * np.pi * f * np.sin(2 * np.pi * f * t) for a, f in TRIAL_COMPONENTS)
    return lp0 + x, v


def trial_spec(p) -> dict:
    import numpy as np

    from vexatlab.models import degroote2016 as D

    ts = np.linspace(0.0, 1.0, 4001)  # 4 kHz spline knots
    spec = {"spline_time_s": ts.tolist(), "time_s": np.linspace(0.0, 1.0, 1001).tolist(),
            "accuracy": 1e-9}  # fmt: skip
    for tendon in ("elastic", "rigid"):
        op = D.MODEL.operating_point(p, tendon, TRIAL_FORCE_N)
        spec[f"spline_path_m_{tendon}"] = _path(ts, op.path_length_m)[0].tolist()
        spec[f"excitation_{tendon}"] = op.excitation
        spec[f"lp0_{tendon}"] = op.path_length_m
    return spec


def compare_trial(p, spec: dict, osim: dict) -> None:
    import time

    import numpy as np

    from vexatlab.simulate import simulate

    t_out = np.asarray(spec["time_s"])
    t = np.linspace(0.0, 1.0, 20001)  # inputs at 20 kHz, interpolated linearly
    for tendon in ("elastic", "rigid"):
        lp, v = _path(t, spec[f"lp0_{tendon}"])
        t0 = time.perf_counter()
        r = simulate("degroote2016", p, t, lp, v, spec[f"excitation_{tendon}"], tendon=tendon,
                     rtol=1e-9, atol=1e-12, max_step_s=1e-4)  # fmt: skip
        wall = time.perf_counter() - t0
        f = np.interp(t_out, t, np.asarray(r.tendon_force_N))
        f_ref = np.asarray(osim[tendon]["tendon_force_N"])
        resp = float(np.sqrt(np.mean((f_ref - f_ref[0]) ** 2)))
        err = float(np.sqrt(np.mean((f - f_ref) ** 2)))
        print(f"trial {tendon}: response RMS {resp:.6g} N, RMS difference {err:.3e} N "
              f"({100 * err / resp:.3g} % of the response), max |diff| "
              f"{float(np.max(np.abs(f - f_ref))):.3e} N; wall time here {wall:.3f} s "
              f"(incl. first-call compilation), OpenSim {osim[tendon]['wall_s']:.3f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--opensim-python", help="interpreter that has the opensim package")
    ap.add_argument("--trial", action="store_true",
                    help="also compare a 1 s constant-excitation trial on a smooth path")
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
    if args.trial:
        spec["trial"] = trial_spec(p)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "spec.json"
        path.write_text(json.dumps(spec))
        # run in the temporary folder: OpenSim writes opensim.log into its working directory
        proc = subprocess.run([args.opensim_python, str(Path(__file__).resolve()), "--worker",
                               str(path)], capture_output=True, text=True, check=True,
                              cwd=tmp)  # fmt: skip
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
    if args.trial:
        compare_trial(p, spec["trial"], osim["trial"])
    sys.stdout.flush()
    assert math.isfinite(worst_f)


if __name__ == "__main__":
    main()
