"""Leonard, Joumaa & Herzog (2010) fibril-stretch protocol (Fig. 10)."""

from __future__ import annotations

import numpy as np
import pytest

from vexatlab.experiments import leonard_2010 as ljh


def test_protocol_numbers():
    assert ljh.SPEED_NORM_PER_S == pytest.approx(0.045455, abs=1e-6)
    assert ljh.STRETCH_S == pytest.approx(52.330, abs=2e-3)
    assert ljh.RAMP_END_S == pytest.approx(52.430, abs=2e-3)
    assert ljh.T_END_S == pytest.approx(54.33, abs=2e-3)
    t, path, vel = ljh.inputs(1e-3, 500)
    assert t[0] == 0.0 and t[-1] == pytest.approx(ljh.T_END_S)
    assert ljh.RAMP_START_S in t and ljh.RAMP_END_S in t
    base = ljh.TENDON_SLACK_WORKAROUND_M
    assert path[0] - base == pytest.approx(1e-3) and path[-1] - base == pytest.approx(3.3786e-3)
    on = (t > ljh.RAMP_START_S) & (t < ljh.RAMP_END_S)
    np.testing.assert_allclose(vel[on], ljh.SPEED_NORM_PER_S * 1e-3)


def test_slip_off_index_rule():
    titin1 = np.linspace(0.1, 0.5, 41)
    # gap = 0.405 - (l1 + 0.05) <= 0 first at l1 = 0.36 (index 26); taken 10 samples earlier
    assert ljh.slip_off_index(0.405, 0.05, titin1) == 16
    assert ljh.slip_off_index(0.405, 0.05, titin1, lookback=0) == 26
    assert ljh.slip_off_index(1.0, 0.05, titin1) is None
    assert ljh.slip_off_index(0.0, 0.05, titin1) == 0


def test_contour_length_of_rabbit_titin():
    p = ljh.parameters("vexat-wlc")
    s = p.sarcomere
    # spec model.md §5.3: contour lengths 0.458333 / 0.107358 / 0.223577, fixed 0.0406 + 0.3313
    expected = 2 * (0.458333 + 0.107358 + 0.223577 + 0.0406504 + 0.3313008)
    assert ljh.contour_length_norm(p) == pytest.approx(expected, abs=1e-4)
    assert s.titin_actin_damping_active_max == 65.0
    assert ljh.parameters("vexat-linear").sarcomere.titin_actin_damping_active_max == 975.0
    assert ljh.parameters("vexat-linear").sarcomere.scale_ecm == 0.0


def test_hill_passive_curve_rescaled():
    p = ljh.parameters("hill")
    fpe = p.curves["fiber_force_length"]
    assert p.model == "hill"
    assert fpe(2.86) == pytest.approx(1.31, rel=1e-9)
    assert ljh.hill_passive_scale() == pytest.approx(0.31, abs=0.005)  # Table 6 toe force
    # the slope scales by the same factor (Table 6 toe stiffness 0.870)
    assert fpe.dydx_end[1] == pytest.approx(0.870, abs=0.005)


def test_hill_passive_scale_survives_pickling_and_replace():
    # the scale used to be written into the frozen object's __dict__ and was lost on pickling
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    from tests._toy_trials import passive_force_at

    p = ljh.parameters("hill")
    q = pickle.loads(pickle.dumps(p))
    assert q.curves["fiber_force_length"](2.86) == pytest.approx(1.31, rel=1e-9)
    assert q == p
    assert p.passive_force_scale == ljh.hill_passive_scale()
    np.testing.assert_array_equal(
        q.curves["fiber_force_length"].control_points,
        p.curves["fiber_force_length"].control_points,
    )
    with ProcessPoolExecutor(max_workers=1) as pool:
        assert pool.submit(passive_force_at, p, 2.86).result() == pytest.approx(1.31, rel=1e-9)
    r = p.replace(name="renamed")
    assert r.passive_force_scale == p.passive_force_scale
    assert r.curves["fiber_force_length"](2.86) == pytest.approx(1.31, rel=1e-9)
    # only f^PE is scaled
    from vexatlab.presets import rabbit_psoas_fibril

    raw = rabbit_psoas_fibril("wlc").curves
    for name in ("active_force_length", "force_velocity", "tendon_force_length"):
        np.testing.assert_array_equal(p.curves[name].control_points, raw[name].control_points)
    with pytest.raises(ValueError, match="passive_force_scale"):
        p.replace(passive_force_scale=0.0)


def test_hill_active_run_loses_active_force_near_fl_end():
    spec = ljh.trial_specs(models=["hill"], quick=True)[0]
    assert spec["kind"] == "active"
    result = ljh.run_trial(spec)
    end = result.row["hill_active_end_length_norm"]
    # the rabbit f^L zero-force corner (2*1.12 + 1.63 + 2*0.07)/2.46 = 1.630; curve end 1.6997
    assert 1.55 < end < 1.70
    assert result.row["hill_active_end_fine_length_norm"] >= end
    assert np.isnan(result.row["slip_off_length_norm"])
