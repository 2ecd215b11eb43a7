"""Tests of the titin-actin damping fit to Herzog & Leonard 2002 (issue 6, spec (e) step 3)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.fitting import titin_actin as ta
from vexatlab.fitting.crossbridge import prefit_parameters
from vexatlab.refdata import bundled_root

REF = bundled_root()


def _problem_with_model_data(beta_true: float, q: float = 0.625) -> ta.TitinActinProblem:
    """A problem whose 'experiment' is the model itself at beta_true (self-consistency)."""
    p = prefit_parameters("elastic")
    dummy = ta.TitinActinProblem(p, np.array([0.0, 20.0]), np.zeros(2))
    sim = dummy.simulate(q, beta_true)
    return ta.TitinActinProblem(p, dummy.time_s, np.asarray(sim.tendon_force_N))


def test_path_follows_the_trial_key_points():
    prob = ta.TitinActinProblem(prefit_parameters("elastic"), np.array([0.0, 20.0]), np.zeros(2))
    p = prob.parameters(0.625, 65.0)
    lp, v = prob.path(p)
    t = prob.time_s
    tr = ta.TRIAL
    assert lp[-1] - lp[0] == pytest.approx((tr["length_end_mm"] - tr["length_start_mm"]) * 1e-3)
    assert np.all(v[(t > tr["ramp_start_s"]) & (t < tr["ramp_end_s"])] > 0)
    assert np.all(v[t < tr["ramp_start_s"]] == 0) and np.all(v[t > tr["ramp_end_s"]] == 0)
    assert set(np.round(prob.cost_times_b, 9)) <= set(np.round(t, 9))


def test_objective_is_zero_at_the_generating_value_and_grows_away():
    prob = _problem_with_model_data(90.0)
    a, b = prob.costs(0.625, 90.0)
    assert a < 1e-12 and b < 1e-12
    assert prob.costs(0.625, 80.0)[1] > 1e-3
    assert prob.costs(0.625, 100.0)[1] > 1e-3
    assert prob.costs(0.625, 80.0)[1] > prob.costs(0.625, 85.0)[1]


def test_bad_q_and_beta_are_rejected():
    prob = ta.TitinActinProblem(prefit_parameters("elastic"), np.array([0.0, 20.0]), np.zeros(2))
    with pytest.raises(ValueError, match=r"Q = 1.5 is outside the allowed range \(0, 1\)"):
        prob.parameters(1.5, 65.0)
    with pytest.raises(ValueError, match="beta_A = -3"):
        prob.parameters(0.5, -3.0)


def test_fit_elastic_beta_matches_the_paper():
    fit = ta.fit_titin_actin(REF, tendon="elastic")
    assert fit.titin_actin_damping_active_max == pytest.approx(71.9, rel=0.05)
    assert fit.cost_b_N2 < fit.start_cost_b_N2
    assert not fit.optimizer["beta"]["at_bound"]
    assert len(fit.evaluations) < 30


def test_cli_fit_titin_actin_writes_outputs(tmp_path):
    from vexatlab.cli import main
    from vexatlab.params import MuscleParameters

    res = CliRunner().invoke(
        main, ["fit", "titin-actin", "--out", str(tmp_path)]
    )
    assert res.exit_code == 0, res.output
    p = MuscleParameters.from_toml(tmp_path / "titin_actin_ET.toml")
    rep = json.loads((tmp_path / "titin_actin_ET.json").read_text())
    assert (
        p.sarcomere.titin_actin_damping_active_max
        == rep["result"]["titin_actin_damping_active_max"]
    )
    # the titin curves keep the preset's Q (reference behaviour)
    assert p.sarcomere.titin_curves_attachment_point == 0.5
    assert rep["result"]["n_simulations"] == len(rep["result"]["evaluations"])
