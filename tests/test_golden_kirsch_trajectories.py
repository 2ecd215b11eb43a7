"""Golden trajectories: one full 1.6 mm / 90 Hz Kirsch trial per model and tendon.

Each trial (5.5 N target, Fig-12 fit, seed 0, reference variant) runs through the study's own
trial function (:func:`vexatlab.experiments.kirsch1994.run_trial`, with the study's
specification) and its simulation is captured on the way out of ``simulate``, so the golden
pins the product: waveform, operating point, activation, Hill fibre damping, initial state
(the reference's greedy search for the elastic VEXAT model) and integrator settings. Stored
(tests/golden/kirsch_trajectory_<model>_<tendon>.npz, written by make_goldens.py): the inputs,
the activation, the tendon force, every output whose name contains "stiffness" or "damping",
and the states; compared at rtol 1e-7.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests import _golden as g

RTOL = 1e-7
#: Signals that change sign during the trial. Near a zero crossing a relative tolerance alone
#: would demand agreement to an arbitrarily small absolute error, so these (and only these)
#: get an absolute floor of RTOL x (largest |value| of the golden signal): the same relative
#: precision measured against the signal's own amplitude. The VEXAT tendon force goes
#: negative (to about -7.7 N) because its tendon damping term pulls during fast shortening;
#: the sliding velocity and its damping acceleration, the path velocity and the Hill fibre
#: damping force (beta * v) swing about zero with the perturbation.
ZERO_CROSSING = {
    ("vexat", "elastic"): {"path_velocity_m_per_s", "tendon_force_N",
                           "sliding_acceleration_damping_m_per_s2",
                           "state_sliding_velocity_half_m_per_s"},
    ("vexat", "rigid"): {"path_velocity_m_per_s", "tendon_force_N",
                         "sliding_acceleration_damping_m_per_s2",
                         "state_sliding_velocity_half_m_per_s"},
    ("hill", "elastic"): {"path_velocity_m_per_s", "fiber_damping_force_N"},
    ("hill", "rigid"): {"path_velocity_m_per_s"},
}  # fmt: skip


def _load(model: str, tendon: str) -> tuple[dict, dict[str, np.ndarray]]:
    with np.load(g.trajectory_path(model, tendon)) as data:
        meta = json.loads(str(data["meta_json"]))
        arrays = {k: data[k] for k in data.files if k != "meta_json"}
    return meta, arrays


def _changes_sign(x: np.ndarray) -> bool:
    s = np.sign(x[np.isfinite(x) & (x != 0.0)])
    return bool(s.size and (s.min() < 0.0 < s.max()))


@pytest.mark.parametrize(("model", "tendon"), g.TRAJECTORY_MODELS)
def test_zero_crossing_list_is_honest(model, tendon):
    """The absolute floors go exactly to the golden signals that change sign."""
    _, golden = _load(model, tendon)
    crossing = {k for k, v in golden.items() if k != "time_s" and _changes_sign(v)}
    assert crossing == ZERO_CROSSING[(model, tendon)]


@pytest.mark.parametrize(("model", "tendon"), g.TRAJECTORY_MODELS)
def test_kirsch_trajectory_matches_golden(model, tendon):
    """Inputs, activation, tendon force, impedance outputs and states at rtol 1e-7."""
    meta, golden = _load(model, tendon)
    spec = g.trajectory_spec(model, tendon)
    # the same trial as the golden's; the content fingerprints the trial ids gained since (they
    # name cache entries and change no number) are not part of the stored spec
    fingerprints = {"params_sha256", "protocol_sha256"}
    assert {k: v for k, v in spec.items() if k not in fingerprints} == meta["spec"]
    result, sim = g.run_kirsch_trial_capturing(spec)
    assert g.solver_settings(sim) == meta["solver"]
    fresh = g.trajectory_arrays(sim, result.row["activation"])
    # no impedance output or state may appear or disappear without a deliberate regeneration
    assert sorted(fresh) == sorted(golden)
    problems = []
    for name, want in golden.items():
        got = fresh[name]
        assert got.shape == want.shape, name
        finite = np.isfinite(want)
        floor = (
            RTOL * np.max(np.abs(want[finite])) if name in ZERO_CROSSING[(model, tendon)] else 0.0
        )
        bad = ~np.isclose(got, want, rtol=RTOL, atol=floor, equal_nan=True)
        bad |= ~finite & (got != want)  # an infinite golden value (rigid k_T) must stay so
        if bad.any():
            dev = np.abs(got - want)[bad & finite]
            rel = dev / np.abs(want[bad & finite])
            problems.append(
                f"{name}: {bad.sum()}/{bad.size} samples off, max |diff| {dev.max(initial=0):.4g}, "
                f"max rel {rel.max(initial=0):.4g}"
            )
    assert not problems, "\n".join(problems)
