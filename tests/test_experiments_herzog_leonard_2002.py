"""Herzog & Leonard (2002) protocol (Figs 9, 17, 18): key points, inputs, metrics."""

from __future__ import annotations

import numpy as np
import pytest

from vexatlab.experiments import common
from vexatlab.experiments import herzog_leonard_2002 as hl
from vexatlab.refdata.herzog_leonard2002 import hl2002_traces

#: the spec table's "Slope used (mm/s)" column
SPEC_SLOPES = {(3, 1): 3.095, (3, 2): 3.124, (3, 3): 3.110, (9, 1): 8.98, (9, 2): 9.01,
               (9, 3): 9.06, (27, 1): 21.3, (27, 2): 26.3, (27, 3): 26.2}  # fmt: skip


def test_key_points_consistent_with_spec_slopes():
    assert set(hl.KEY_POINTS) == set(SPEC_SLOPES)
    for key, kp in hl.KEY_POINTS.items():
        assert kp.slope_mm_per_s == pytest.approx(SPEC_SLOPES[key], rel=0.01), key
        assert kp.stim_on_s < kp.ramp_start_s < kp.ramp_end_s < kp.stim_off_s < kp.t_end_s
        assert kp.length_end_mm == pytest.approx(9.0, abs=0.1)


def test_specs():
    specs = hl.trial_specs()
    assert len(specs) == 108  # spec: 9 trials x 2 models x 2 tendons x 3 runs
    assert len({s["name"] for s in specs}) == 108
    quick = hl.trial_specs(quick=True)
    assert {(s["speed_mm_per_s"], s["trial"]) for s in quick} == {(9, 3)}
    with pytest.raises(ValueError, match="rt_prestretch"):
        hl.trial_specs(rt_prestretch="half")


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_start_path_puts_ce_at_nominal_length(tendon):
    p = common.cat_soleus("vexat", tendon)
    kp = hl.KEY_POINTS[(9, 3)]
    lst = p.architecture.tendon_slack_length_m
    ref = hl.start_path_length_m(p, kp, tendon, "reference")
    none = hl.start_path_length_m(p, kp, tendon, "none")
    lat0, _ = common.fiber_geometry(p, hl.START_LENGTH_NORM)
    lt_norm = p.curves["tendon_force_length"].x_given_y(
        kp.nominal_force_N / p.architecture.max_isometric_force_N
    )
    assert ref == pytest.approx(lat0 + kp.length_start_mm * 1e-3 + lt_norm * lst, rel=1e-12)
    if tendon == "rigid":
        # spec: the reference's RT pre-stretch is about 1.39 mm (0.033 lo)
        assert 1.2e-3 < ref - none < 1.6e-3
    else:
        assert ref == none  # the option only concerns the rigid tendon


def test_inputs_per_kind():
    p = common.cat_soleus("hill", "elastic")
    base = {"speed_mm_per_s": 27, "trial": 1, "tendon": "elastic", "output_rate_hz": 200.0}
    kp, t, path, vel, exc = hl.inputs(p, base | {"kind": "active"})
    assert kp.ramp_start_s in t and kp.ramp_end_s in t
    on = (t > kp.ramp_start_s) & (t < kp.ramp_end_s)
    np.testing.assert_allclose(vel[on], kp.slope_mm_per_s * 1e-3)
    assert path[-1] - path[0] == pytest.approx((kp.length_end_mm - kp.length_start_mm) * 1e-3)
    assert exc(kp.stim_on_s) == 1.0 and exc(kp.stim_off_s + 0.01) == 0.0
    _, _, path_s, vel_s, exc_s = hl.inputs(p, base | {"kind": "static"})
    assert np.ptp(path_s) == 0 and not vel_s.any() and path_s[0] == path[0]
    _, _, _, _, exc_p = hl.inputs(p, base | {"kind": "passive"})
    assert exc_p == 0.0


def test_trace_metrics_on_synthetic_run():
    kp = hl.KEY_POINTS[(9, 3)]
    t = np.linspace(0.0, kp.t_end_s, 2000)
    force = 20.0 + 10.0 * np.exp(-((t - 3.0) ** 2))
    stiffness = 5000.0 - 6000.0 * ((t > 2.5) & (t < 3.0))  # N/m, negative inside the ramp
    arrays = {"time_s": t, "tendon_force_N": force,
              "musculotendon_stiffness_N_per_m": stiffness,
              "musculotendon_damping_Ns_per_m": np.full_like(t, 300.0)}  # fmt: skip
    m = hl.trace_metrics(arrays, kp)
    assert m["force_peak_N"] == pytest.approx(30.0, abs=0.01)
    assert m["time_peak_s"] == pytest.approx(3.0, abs=0.01)
    assert m["min_stiffness_ramp_N_per_mm"] == pytest.approx(-1.0)
    assert m["damping_ramp_end_Ns_per_mm"] == pytest.approx(0.3)
    expected = 20.0 + 10.0 * np.exp(-((kp.ramp_start_s - 0.05 - 3.0) ** 2))
    assert m["force_before_ramp_N"] == pytest.approx(expected, abs=1e-3)


def test_rmse():
    t = np.linspace(0, 1, 101)
    assert hl.rmse_N(t, t, t, t + 0.5, 0.2, 0.8) == pytest.approx(0.5)
    assert np.isnan(hl.rmse_N(t, t, t, t, 2.0, 3.0))


def test_experimental_key_numbers_match_spec_table():
    for speed, expected in hl.EXPERIMENT_TRIAL3.items():
        kp = hl.KEY_POINTS[(speed, 3)]
        got = hl.experiment_metrics(hl2002_traces(speed, 3), kp, "active")
        for key, value in expected.items():
            assert got[f"exp_{key}"] == pytest.approx(value, abs=0.06), (speed, key)


def test_hill_rigid_quick_run_shows_negative_stiffness():
    spec = [s for s in hl.trial_specs(models=["hill"], tendons=["rigid"], quick=True)
            if s["kind"] == "active"][0] | {"output_rate_hz": 100.0}  # fmt: skip
    res = hl.run_trial(spec)
    # the Hill model's stiffness turns negative on the descending limb during the ramp
    assert res.row["min_stiffness_ramp_N_per_mm"] < 0.0
    assert res.row["force_ramp_end_N"] > res.row["force_before_ramp_N"]
