"""vexatlab against OpenSim 4.6 itself: imported Millard and De Groote muscles, and the round trip.

OpenSim is not a vexatlab dependency: install it in a throwaway virtual environment and point
this script at that interpreter (it re-runs itself there for the OpenSim half)::

    python3 -m venv /tmp/osimvenv && /tmp/osimvenv/bin/pip install opensim numpy
    python benchmarks/millard_opensim.py --opensim-python /tmp/osimvenv/bin/python

What it does, for the OpenSim-written fixtures in ``tests/fixtures/opensim``:

1. **Import.** ``muscle_parameters_from_osim`` reads ``millard_custom.osim`` (non-default curve
   properties on all four curves, fibre damping 0.1, elastic tendon) and ``degroote_cat.osim``.
2. **Round trip.** ``write_osim`` writes both sets back as new ``.osim`` files; OpenSim loads
   them (``osim.Model(path)``).
3. **Static force.** For every file (the fixtures and the written ones) OpenSim's static
   equilibrium (coordinate locked, ``equilibrateMuscles``) over a grid of activations and path
   lengths, against vexatlab's (``Model.initial_state``): the largest relative tendon-force
   difference.
4. **Kirsch trial.** The 1.6 mm / 90 Hz Kirsch waveform (seed 0, reference variant) at the 5 N
   operating point, made continuous: a natural cubic spline through the 333 Hz samples
   (OpenSim: ``SimmSpline`` through the same knots; vexatlab: scipy's natural ``CubicSpline`` of
   the same knots, sampled at 32 × 333 Hz with its exact derivative). OpenSim integrates with
   accuracy 1e-9 at constant excitation. Both forces, sampled at the 333 Hz times, go through
   the same analysis (``sysid.analyse`` with the Kirsch settings): the RMS force difference as a
   fraction of the response RMS (force minus its mean), K, B, VAF, and the wall time of each
   tool (OpenSim's integration only; vexatlab's ``simulate`` on the dense path, and a standard
   333 Hz Kirsch trial).

Results are printed and written to ``--out`` (JSON). The numbers of the last run are in the
closing note of issue 12.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "fixtures" / "opensim"
ACTIVATIONS = (0.05, 0.2283, 0.6, 1.0)
OFFSETS_M = (-3e-3, -1e-3, 0.0, 1.5e-3, 4e-3)
TARGET_FORCE_N = 5.0
DENSE = 32


# ---- OpenSim half (runs in the OpenSim interpreter) ------------------------------------------


def _opensim_trial(osim, tr: dict) -> dict:
    """A constant-excitation trial on a SimmSpline path: tendon force at the output times."""
    model = osim.Model(tr["path"])
    coord = model.getCoordinateSet().get(0)
    spline = osim.SimmSpline()
    for t, x in zip(tr["knot_time_s"], tr["knot_path_m"], strict=True):
        spline.addPoint(float(t), float(x))
    coord.setPrescribedFunction(spline)
    coord.setDefaultIsPrescribed(True)
    muscle = model.getMuscles().get(tr["muscle"])
    ctrl = osim.PrescribedController()
    ctrl.addActuator(muscle)
    ctrl.prescribeControlForActuator(tr["muscle"], osim.Constant(tr["excitation"]))
    model.addController(ctrl)
    model.finalizeConnections()
    state = model.initSystem()
    muscle.setActivation(state, tr["excitation"])
    model.equilibrateMuscles(state)
    manager = osim.Manager(model)
    manager.setIntegratorAccuracy(tr["accuracy"])
    manager.initialize(state)
    forces = []
    t0 = time.perf_counter()
    for t in tr["time_s"]:
        if t > tr["time_s"][0]:
            state = manager.integrate(float(t))
        model.realizeDynamics(state)
        forces.append(muscle.getTendonForce(state))
    return {"tendon_force_N": forces, "wall_s": time.perf_counter() - t0}


def opensim_half(spec: dict) -> dict:
    import opensim as osim

    out: dict = {"version": osim.GetVersion(), "static": {}}
    for key, item in spec["files"].items():
        model = osim.Model(item["path"])
        state = model.initSystem()
        muscle = model.getMuscles().get(item["muscle"])
        coord = model.getCoordinateSet().get(0)
        rows = []
        for a, lp in item["points"]:
            coord.setValue(state, lp)
            coord.setSpeedValue(state, 0.0)
            muscle.setActivation(state, a)
            model.equilibrateMuscles(state)
            model.realizeDynamics(state)
            rows.append(muscle.getTendonForce(state))
        out["static"][key] = rows
    out["trials"] = {key: _opensim_trial(osim, tr) for key, tr in spec["trials"].items()}
    return out


# ---- vexatlab half -----------------------------------------------------------------------------


def _static(params, a: float, lp: float) -> tuple[float, float]:
    """(tendon force [N], fibre length [m]) of vexatlab's static equilibrium: the first sample
    of a trial held at the path length (``simulate`` starts from ``Model.initial_state``)."""
    import numpy as np

    from vexatlab.models import registry
    from vexatlab.simulate import simulate

    t = np.array([0.0, 1e-3])
    model = registry.model_of(params)
    sim = simulate(model, params, t, np.full(2, lp), np.zeros(2), excitation=a,
                   tendon=getattr(params, "tendon", "elastic"))  # fmt: skip
    return float(sim.tendon_force_N[0]), float(sim.outputs["fiber_length_m"][0])


def _points(params) -> list[tuple[float, float]]:
    import math

    lo = getattr(params, "architecture", params)
    if hasattr(lo, "optimal_fiber_length_m") and hasattr(params, "architecture"):
        a = params.architecture
        lopt, alpha, lts = a.optimal_fiber_length_m, a.pennation_angle_rad, a.tendon_slack_length_m
        strain = a.tendon_strain_at_one_norm_force
    else:
        lopt, alpha = params.optimal_fiber_length_m, params.pennation_angle_at_optimal_rad
        lts, strain = params.tendon_slack_length_m, params.tendon_strain_at_one_norm_force
    base = lopt * math.cos(alpha) + lts * (1.0 + 0.5 * strain)
    return [(a, base + dx) for a in ACTIVATIONS for dx in OFFSETS_M]


def _analyse(length_m, force_N, velocity_m_per_s):
    import sysid
    from vexatlab.experiments import kirsch1994 as K

    vs = K.VARIANT_SETTINGS["reference"]
    return sysid.analyse(
        length_m, force_N, velocity_m_per_s, K.FS_HZ, bandwidth_hz=90.0, lo_hz=K.MIN_FREQ_HZ,
        band_rule=vs["band_rule"], objective=vs["objective"], threshold=K.COHERENCE_THRESHOLD,
    )  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--opensim-python", required=True, help="interpreter that has opensim")
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    ap.add_argument("--opensim-half", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.opensim_half:
        spec = json.loads(Path(args.opensim_half).read_text())
        print(json.dumps(opensim_half(spec)))
        return

    import numpy as np
    from scipy.interpolate import CubicSpline

    from vexatlab.experiments import kirsch1994 as K
    from vexatlab.muscle_io import muscle_parameters_from_osim
    from vexatlab.muscle_io.opensim_write import write_osim
    from vexatlab.protocols import operating_point
    from vexatlab.simulate import simulate

    tmp = Path(tempfile.mkdtemp(prefix="vexatlab-osim-"))
    millard, _ = muscle_parameters_from_osim(FIXTURES / "millard_custom.osim", "millard_custom")
    degroote, _ = muscle_parameters_from_osim(FIXTURES / "degroote_cat.osim", "degroote_cat")
    write_osim(tmp / "millard_written.osim", millard, muscle_name="m")
    write_osim(tmp / "degroote_written.osim", degroote, muscle_name="d")
    files = {
        "millard_custom (fixture)": (FIXTURES / "millard_custom.osim", "millard_custom", millard),
        "millard (to-opensim)": (tmp / "millard_written.osim", "m", millard),
        "degroote_cat (fixture)": (FIXTURES / "degroote_cat.osim", "degroote_cat", degroote),
        "degroote (to-opensim)": (tmp / "degroote_written.osim", "d", degroote),
    }
    spec: dict = {"files": {}}
    for key, (path, name, params) in files.items():
        spec["files"][key] = {"path": str(path), "muscle": name, "points": _points(params)}

    # the Kirsch trial on a continuous path, for each class
    sets = K.waveforms(0, "reference", (1.6,), (90.0,))
    wave = sets.get(1.6, 90.0)
    t = np.asarray(sets.time_s, dtype=float)
    trials = {"millard_custom": ("hill", millard), "degroote_cat": ("degroote2016", degroote)}
    spec["trials"] = {}
    paths = {}
    for name, (model, params) in trials.items():
        held = operating_point(model, params, "elastic", TARGET_FORCE_N)
        knots = held.path_length_m + np.asarray(wave.length_m, dtype=float)
        paths[name] = (held, knots, CubicSpline(t, knots, bc_type="natural"))
        spec["trials"][name] = {
            "path": str(FIXTURES / f"{name}.osim"), "muscle": name,
            "knot_time_s": t.tolist(), "knot_path_m": knots.tolist(),
            "excitation": held.excitation, "time_s": t.tolist(), "accuracy": 1e-9,
        }  # fmt: skip
    spec_path = tmp / "spec.json"
    spec_path.write_text(json.dumps(spec))
    t0 = time.perf_counter()
    proc = subprocess.run(
        [args.opensim_python, __file__, "--opensim-python", args.opensim_python,
         "--opensim-half", str(spec_path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    opensim_wall_s = time.perf_counter() - t0
    theirs = json.loads(proc.stdout.strip().splitlines()[-1])

    results: dict = {"opensim_version": theirs["version"], "static": {}}
    for key, (_path, _name, params) in files.items():
        ours = [_static(params, a, lp)[0] for a, lp in spec["files"][key]["points"]]
        ref = np.asarray(theirs["static"][key])
        rel = np.abs(np.asarray(ours) - ref) / np.maximum(np.abs(ref), 1e-12)
        results["static"][key] = {"max_relative_difference": float(rel.max()), "n": len(ours)}
        print(f"static tendon force, {key}: max relative difference {rel.max():.3g} "
              f"over {len(ours)} points")  # fmt: skip

    t_dense = np.linspace(t[0], t[-1], (t.size - 1) * DENSE + 1)
    results["trials"] = {}
    for name, (model, params) in trials.items():
        held, knots, path = paths[name]
        wall = []
        for _ in range(3):
            w0 = time.perf_counter()
            sim = simulate(model, params, t_dense, path(t_dense), path(t_dense, 1),
                           excitation=held.excitation, tendon="elastic")  # fmt: skip
            wall.append(time.perf_counter() - w0)
        ours_force = np.asarray(sim.tendon_force_N)[::DENSE]
        w0 = time.perf_counter()
        simulate(model, params, t, knots, np.asarray(wave.velocity_m_per_s),
                 excitation=held.excitation, tendon="elastic")  # fmt: skip
        standard_s = time.perf_counter() - w0
        theirs_trial = theirs["trials"][name]
        their_force = np.asarray(theirs_trial["tendon_force_N"])
        response_rms = float(np.sqrt(np.mean((their_force - their_force.mean()) ** 2)))
        diff_rms = float(np.sqrt(np.mean((ours_force - their_force) ** 2)))
        length, velocity = path(t) - held.path_length_m, path(t, 1)
        fits = {}
        for who, force in (("vexatlab", ours_force), ("opensim", their_force)):
            an = _analyse(length, force, velocity)
            fits[who] = {
                "K_N_per_mm": an.fit.stiffness_N_per_m / 1e3,
                "B_Ns_per_mm": an.fit.damping_Ns_per_m / 1e3,
                "VAF": float(an.vaf_time),
            }
        dk = fits["vexatlab"]["K_N_per_mm"] / fits["opensim"]["K_N_per_mm"] - 1.0
        db = fits["vexatlab"]["B_Ns_per_mm"] / fits["opensim"]["B_Ns_per_mm"] - 1.0
        results["trials"][name] = {
            "model": model,
            "excitation": held.excitation,
            "response_rms_N": response_rms,
            "rms_difference_N": diff_rms,
            "rms_difference_fraction_of_response": diff_rms / response_rms,
            "fits": fits,
            "K_relative_difference": dk,
            "B_relative_difference": db,
            "wall_s": {
                "opensim_integration": theirs_trial["wall_s"],
                "vexatlab_dense_path_median_of_3": float(np.median(wall)),
                "vexatlab_standard_kirsch_trial": standard_s,
            },  # fmt: skip
        }
        print(f"{name} ({model}): Kirsch 1.6 mm / 90 Hz trial at a = {held.excitation:.4f}: "
              f"RMS difference {diff_rms:.3g} N = {100 * diff_rms / response_rms:.3g} % of the "
              f"response RMS ({response_rms:.3g} N)")  # fmt: skip
        for who, f in fits.items():
            print(f"  {who:9s} K = {f['K_N_per_mm']:.5g} N/mm, B = {f['B_Ns_per_mm']:.5g} "
                  f"N·s/mm, VAF = {100 * f['VAF']:.2f} %")  # fmt: skip
        print(f"  K differs by {100 * dk:.3g} %, B by {100 * db:.3g} %")
        print(f"  wall: OpenSim integration {theirs_trial['wall_s']:.2f} s; vexatlab "
              f"{np.median(wall):.3f} s on the {DENSE}x dense path (median of 3), "
              f"{standard_s:.3f} s for a standard 333 Hz Kirsch trial")  # fmt: skip
    results["opensim_process_wall_s"] = opensim_wall_s
    results["load_average"] = os.getloadavg()
    results["cores"] = os.cpu_count()
    print(f"cores {os.cpu_count()}, load average {os.getloadavg()}")
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    sys.exit(main())
