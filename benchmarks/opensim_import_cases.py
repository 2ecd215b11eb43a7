"""Issue 24, "Your own OpenSim file": imported muscles against OpenSim 4.6 itself.

OpenSim is not a vexatlab dependency; this script needs it in the same interpreter::

    pip install opensim            # a throwaway virtual environment with vexatlab installed
    python benchmarks/opensim_import_cases.py [--code /work/main] [--cases dg_rigid,...]

``--code`` puts another checkout's ``vexatlab`` first on the path (to measure the code before a
change with the same script). Every muscle is imported the way a user does it: ``vexatlab muscle
from-opensim FILE --muscle NAME --out m.toml``, then the saved file is loaded
(``registry.load_parameters``) and simulated with the tendon it states.

Cases
-----
``dg_rigid``
    A DeGrooteFregly2016Muscle with ``ignore_tendon_compliance`` true (cat soleus values),
    written by OpenSim: static tendon force over a grid of activations and path lengths, and
    the 1.6 mm / 90 Hz Kirsch trial at 5 N (the RMS force difference as a fraction of the
    response RMS); then ``to-opensim`` of the saved set, loaded by OpenSim, and its
    ``ignore_tendon_compliance``.
``millard_rigid``
    ``tests/fixtures/opensim/millard_rigid.osim`` (rigid tendon, fibre damping 0.1, OpenSim's
    default): the Kirsch trial, the smallest tendon force of each tool and K, B of each.
``dg_damped``
    A DeGrooteFregly2016Muscle, elastic tendon, ``fiber_damping`` 0.1: the Kirsch trial (RMS
    difference, K, B).
``dg_step``
    The same muscle without damping (OpenSim's default) held at its 5 N path length through an
    excitation step 0.05 -> 0.6 (0.1-0.4 s) -> 0.05 (to 0.8 s): the largest activation
    difference and the largest tendon-force difference as a fraction of the peak force.

The Kirsch trial's path is the Kirsch waveform (seed 0, reference variant) made continuous:
a natural cubic spline through the 333 Hz samples (OpenSim: ``SimmSpline`` through the same
knots; vexatlab: scipy's natural ``CubicSpline``, sampled 32 x denser with its exact
derivative), as ``benchmarks/millard_opensim.py`` does. OpenSim integrates with accuracy 1e-9.

Measured (OpenSim 4.6-2026-06-22-85aaf64, 2026-12-24, 2 shared cores), before (``--code`` at
748e80f) -> after the issue 24 changes:

* dg_rigid: saved set elastic -> rigid; static force -3.1 %..+1.9 % -> within 3.3e-16; Kirsch
  RMS difference 80 % -> 7e-12 of the response RMS (K +429 % -> -5e-13); to-opensim wrote
  ``ignore_tendon_compliance`` false -> true;
* millard_rigid: smallest force -5.98 N (OpenSim 0) -> 0; RMS difference 28 % -> 2.7e-12;
  K -24.7 % -> -4e-12, B +21.3 % -> -3e-14;
* dg_damped: RMS difference 38 % -> 0.021 %; K +126 % -> -0.0095 %, B +8.9 % -> -0.013 %;
* dg_step: activation difference 0.0435 -> 5.0e-7; force difference 7.4 % -> 7.0e-7 of peak.

dg_damped's remaining 0.021 % is this script's input, not the model: vexatlab gets the spline
sampled 32 x and interpolated linearly, and the same vexatlab run with the path sampled 256 x
differs from it by 0.020 % of the response RMS (tight tolerances change it by 4e-8).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "fixtures" / "opensim"
DENSE = 32
TARGET_FORCE_N = 5.0
ACCURACY = 1e-9
CASES = ("dg_rigid", "millard_rigid", "dg_damped", "dg_step")


# ---- OpenSim side ------------------------------------------------------------------------------


def write_degroote(osim, path: Path, name: str, *, rigid: bool, damping: float) -> None:
    """A one-muscle OpenSim model (block on a slider) with a cat soleus DeGrooteFregly2016Muscle,
    printed by OpenSim itself."""
    from vexatlab.models import degroote2016 as D

    p = D.cat_soleus_kbr1994()
    model = osim.Model()
    model.setName(name)
    block = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(0.01))
    model.addBody(block)
    model.addJoint(osim.SliderJoint("slider", model.getGround(), block))
    m = osim.DeGrooteFregly2016Muscle()
    m.setName(name)
    m.set_max_isometric_force(p.max_isometric_force_N)
    m.set_optimal_fiber_length(p.optimal_fiber_length_m)
    m.set_tendon_slack_length(p.tendon_slack_length_m)
    m.set_pennation_angle_at_optimal(p.pennation_angle_at_optimal_rad)
    m.set_max_contraction_velocity(p.max_contraction_velocity_lo_per_s)
    m.set_tendon_strain_at_one_norm_force(p.tendon_strain_at_one_norm_force)
    m.set_activation_time_constant(p.activation_time_constant_s)
    m.set_deactivation_time_constant(p.deactivation_time_constant_s)
    m.set_fiber_damping(damping)
    m.set_ignore_tendon_compliance(rigid)
    m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0.0, 0.0, 0.0))
    m.addNewPathPoint("insertion", block, osim.Vec3(0.0, 0.0, 0.0))
    model.addForce(m)
    model.finalizeConnections()
    model.printToXML(str(path))


def _load(osim, path: Path, muscle: str, excitation):
    """(model, muscle, coordinate) with a prescribed controller for ``excitation`` (a float or
    an OpenSim Function)."""
    model = osim.Model(str(path))
    m = model.getMuscles().get(muscle)
    ctrl = osim.PrescribedController()
    ctrl.addActuator(m)
    fn = osim.Constant(float(excitation)) if isinstance(excitation, float) else excitation
    ctrl.prescribeControlForActuator(muscle, fn)
    model.addController(ctrl)
    return model, m, model.getCoordinateSet().get(0)


def opensim_static(osim, path: Path, muscle: str, points) -> list[float]:
    """OpenSim's static tendon force at each (activation, path length)."""
    model = osim.Model(str(path))
    state = model.initSystem()
    m = model.getMuscles().get(muscle)
    coord = model.getCoordinateSet().get(0)
    out = []
    for a, lp in points:
        coord.setValue(state, lp)
        coord.setSpeedValue(state, 0.0)
        m.setActivation(state, a)
        model.equilibrateMuscles(state)
        model.realizeDynamics(state)
        out.append(m.getTendonForce(state))
    return out


def opensim_trial(osim, path: Path, muscle: str, knot_t, knot_x, excitation, a0, times):
    """Tendon force and activation at ``times`` of a trial on a SimmSpline path."""
    import numpy as np

    model, m, coord = _load(osim, path, muscle, excitation)
    spline = osim.SimmSpline()
    for t, x in zip(knot_t, knot_x, strict=True):
        spline.addPoint(float(t), float(x))
    coord.setPrescribedFunction(spline)
    coord.setDefaultIsPrescribed(True)
    model.finalizeConnections()
    state = model.initSystem()
    if not m.get_ignore_activation_dynamics():
        m.setActivation(state, a0)
    model.equilibrateMuscles(state)
    manager = osim.Manager(model)
    manager.setIntegratorAccuracy(ACCURACY)
    manager.initialize(state)
    force, act = [], []
    w0 = time.perf_counter()
    for t in times:
        if t > times[0]:
            state = manager.integrate(float(t))
        model.realizeDynamics(state)
        force.append(m.getTendonForce(state))
        act.append(m.getActivation(state))
    return np.asarray(force), np.asarray(act), time.perf_counter() - w0


# ---- vexatlab side -----------------------------------------------------------------------------


def import_file(path: Path, muscle: str, out: Path):
    """``vexatlab muscle from-opensim`` then the saved set, as a user runs it."""
    from click.testing import CliRunner

    from vexatlab.cli import main
    from vexatlab.models import registry

    res = CliRunner().invoke(main, ["muscle", "from-opensim", str(path), "--muscle", muscle,
                                    "--out", str(out)])  # fmt: skip
    if res.exit_code != 0:
        raise SystemExit(f"from-opensim failed: {res.output}")
    return registry.load_parameters(out), res.output


def simulate_set(params, t, lp, dlp, excitation):
    from vexatlab.models import registry
    from vexatlab.simulate import simulate

    model = registry.model_of(params)
    return simulate(model, params, t, lp, dlp, excitation=excitation)


def _analyse(length_m, force_N, velocity_m_per_s):
    import sysid
    from vexatlab.experiments import kirsch1994 as K

    vs = K.VARIANT_SETTINGS["reference"]
    return sysid.analyse(
        length_m, force_N, velocity_m_per_s, K.FS_HZ, bandwidth_hz=90.0, lo_hz=K.MIN_FREQ_HZ,
        band_rule=vs["band_rule"], objective=vs["objective"], threshold=K.COHERENCE_THRESHOLD,
    )  # fmt: skip


def kirsch_trial(osim, path: Path, muscle: str, params, file_tendon: str, file_model: str):
    """The Kirsch trial in both tools: dict of RMS difference, forces' minima, K and B."""
    import numpy as np
    from scipy.interpolate import CubicSpline

    from vexatlab.experiments import kirsch1994 as K
    from vexatlab.models import registry
    from vexatlab.protocols import operating_point

    # the operating point of the muscle the file describes (its own tendon), for both tools
    own = params
    if registry.model_of(params) == "hill" and params.tendon != file_tendon:
        own = params.replace(tendon=file_tendon)
    held = operating_point(file_model, own, file_tendon, TARGET_FORCE_N)
    sets = K.waveforms(0, "reference", (1.6,), (90.0,))
    wave = sets.get(1.6, 90.0)
    t = np.asarray(sets.time_s, dtype=float)
    knots = held.path_length_m + np.asarray(wave.length_m, dtype=float)
    spline = CubicSpline(t, knots, bc_type="natural")
    theirs, _a, wall = opensim_trial(osim, path, muscle, t, knots, held.excitation,
                                     held.excitation, t)  # fmt: skip
    td = np.linspace(t[0], t[-1], (t.size - 1) * DENSE + 1)
    sim = simulate_set(params, td, spline(td), spline(td, 1), held.excitation)
    ours = np.asarray(sim.tendon_force_N)[::DENSE]
    resp = float(np.sqrt(np.mean((theirs - theirs.mean()) ** 2)))
    diff = float(np.sqrt(np.mean((ours - theirs) ** 2)))
    fits = {}
    for who, f in (("vexatlab", ours), ("opensim", theirs)):
        an = _analyse(spline(t) - held.path_length_m, f, spline(t, 1))
        fits[who] = (an.fit.stiffness_N_per_m, an.fit.damping_Ns_per_m)
    return {
        "excitation": held.excitation,
        "response_rms_N": resp,
        "rms_difference_fraction": diff / resp,
        "min_force_N": {"vexatlab": float(ours.min()), "opensim": float(theirs.min())},
        "K_N_per_m": {"vexatlab": fits["vexatlab"][0], "opensim": fits["opensim"][0]},
        "B_Ns_per_m": {"vexatlab": fits["vexatlab"][1], "opensim": fits["opensim"][1]},
        "K_relative_difference": fits["vexatlab"][0] / fits["opensim"][0] - 1.0,
        "B_relative_difference": fits["vexatlab"][1] / fits["opensim"][1] - 1.0,
        "opensim_wall_s": wall,
    }


def static_grid(params, tendon: str):
    """(activation, path length) points around the 5 N operating point."""
    from vexatlab.protocols import operating_point

    lp0 = operating_point("degroote2016", params, tendon, TARGET_FORCE_N).path_length_m
    return [(a, lp0 + d) for a in (0.05, 0.2283, 0.6, 1.0) for d in (-3e-3, 0.0, 4e-3)]


def case_dg_rigid(osim, tmp: Path) -> dict:
    import numpy as np

    from vexatlab.models import degroote2016 as D

    f = tmp / "dg_rigid.osim"
    write_degroote(osim, f, "dg_rigid", rigid=True, damping=0.0)
    params, _out = import_file(f, "dg_rigid", tmp / "dg_rigid.toml")
    points = static_grid(D.cat_soleus_kbr1994(), "rigid")
    theirs = np.asarray(opensim_static(osim, f, "dg_rigid", points))
    ours = []
    for a, lp in points:
        sim = simulate_set(params, np.array([0.0, 1e-3]), np.full(2, lp), np.zeros(2), a)
        ours.append(float(sim.tendon_force_N[0]))
    rel = np.asarray(ours) / theirs - 1.0
    out = {"tendon_of_saved_set": getattr(params, "tendon", "(none: elastic)"),
           "static_relative_difference_range": [float(rel.min()), float(rel.max())]}  # fmt: skip
    out["kirsch"] = kirsch_trial(osim, f, "dg_rigid", params, "rigid", "degroote2016")
    # the export round trip, loaded by OpenSim
    from click.testing import CliRunner

    from vexatlab.cli import main

    back = tmp / "dg_rigid_back.osim"
    res = CliRunner().invoke(main, ["muscle", "to-opensim", str(tmp / "dg_rigid.toml"), "--out",
                                    str(back), "--muscle-name", "back"])  # fmt: skip
    if res.exit_code == 0:
        model = osim.Model(str(back))  # kept: the muscle belongs to it
        m = model.getMuscles().get("back")
        out["to_opensim_ignore_tendon_compliance"] = bool(m.get_ignore_tendon_compliance())
    else:
        out["to_opensim"] = res.output.strip()
    return out


def case_millard_rigid(osim, tmp: Path) -> dict:
    f = FIXTURES / "millard_rigid.osim"
    params, _out = import_file(f, "millard_rigid", tmp / "millard_rigid.toml")
    return {"kirsch": kirsch_trial(osim, f, "millard_rigid", params, "rigid", "hill")}


def case_dg_damped(osim, tmp: Path) -> dict:
    f = tmp / "dg_damped.osim"
    write_degroote(osim, f, "dg_damped", rigid=False, damping=0.1)
    params, _out = import_file(f, "dg_damped", tmp / "dg_damped.toml")
    return {"kirsch": kirsch_trial(osim, f, "dg_damped", params, "elastic", "degroote2016")}


def case_dg_step(osim, tmp: Path) -> dict:
    import numpy as np

    from vexatlab.models import degroote2016 as D
    from vexatlab.protocols import StepExcitation, operating_point

    f = tmp / "dg_step.osim"
    write_degroote(osim, f, "dg_step", rigid=False, damping=0.0)
    params, _out = import_file(f, "dg_step", tmp / "dg_step.toml")
    lp = operating_point("degroote2016", D.cat_soleus_kbr1994(), "elastic", TARGET_FORCE_N)
    lp = lp.path_length_m
    base, high, on, off, end = 0.05, 0.6, 0.1, 0.4, 0.8
    step = osim.PiecewiseConstantFunction()
    for t, u in ((0.0, base), (on, high), (off, base), (end, base)):
        step.addPoint(t, u)
    times = np.linspace(0.0, end, 801)
    theirs_f, theirs_a, wall = opensim_trial(osim, f, "dg_step", [0.0, end], [lp, lp], step,
                                             base, times)  # fmt: skip
    sim = simulate_set(params, times, np.full_like(times, lp), np.zeros_like(times),
                       StepExcitation(high, on, off, base))  # fmt: skip
    ours_f = np.asarray(sim.tendon_force_N)
    ours_a = np.asarray(sim.activation)
    return {
        "max_activation_difference": float(np.max(np.abs(ours_a - theirs_a))),
        "max_force_difference_fraction_of_peak": float(
            np.max(np.abs(ours_f - theirs_f)) / np.max(theirs_f)
        ),
        "peak_force_N": {"vexatlab": float(ours_f.max()), "opensim": float(theirs_f.max())},
        "opensim_wall_s": wall,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--code", default=None, help="checkout whose vexatlab is measured")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    args = ap.parse_args()
    if args.code:
        sys.path.insert(0, str(Path(args.code).resolve()))
    import opensim as osim

    import vexatlab

    osim.Logger.setLevelString("warn")

    print(f"OpenSim {osim.GetVersion()}; vexatlab from {Path(vexatlab.__file__).parent}")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases.split(","):
            if case not in CASES:
                ap.error(f"--cases: {case!r}; allowed {', '.join(CASES)}")
            results[case] = globals()[f"case_{case}"](osim, Path(tmp))
            print(case, json.dumps(results[case], indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
