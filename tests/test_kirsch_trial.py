"""The Kirsch 1994 trial function: the reference's greedy elastic-tendon VEXAT initialiser.

The reference initialises the elastic-tendon VEXAT model with a greedy halving search over the
fiber length along the tendon (spec model.md §6) that can lock onto a slack-tendon state
(§8 item 23). In the Kirsch protocol it does so from the 8.5 N target on; the resulting force
transient at t = 0 is what lowers the published small-amplitude VAF of Table 4 C.
"""

import numpy as np
import pytest

from vexatlab.experiments import kirsch1994 as k94
from vexatlab.models.initialisation import vexat_initial_state
from vexatlab.simulate import kirsch_activation, kirsch_operating_point

FISO_N = 21.4981342564


@pytest.fixture(scope="module")
def vexat_et():
    return k94.parameters("vexat", "elastic", "fig12")


@pytest.mark.parametrize(
    "lp, a, expected, trapped",
    [
        # spec model.md §9 ET-A (Kirsch-like 5 N): the true equilibrium
        (0.0731411260, 0.2283117981, [0.0424291044165, 0, 0.00620350546061, 0.00328879741041], 0),
        # spec model.md §9 ET-B (greedy trap): the slack-tendon state, f_T = 0.0216 N
        (0.0735978426, 0.5, [0.0461533984378, 0, 0.00806565247119, 0.00444239417398], 1),
    ],
)
def test_greedy_search_reproduces_reference_vectors(vexat_et, lp, a, expected, trapped):
    x, residual_N = k94.reference_vexat_initial_state(vexat_et, a, lp)
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-9)
    if trapped:
        assert abs(residual_N) > 5.0
    else:
        assert abs(residual_N) < 1e-9


def test_greedy_search_traps_only_at_high_kirsch_forces(vexat_et):
    lp0 = kirsch_operating_point(vexat_et)
    lo = vexat_et.architecture.optimal_fiber_length_m
    for force in (2.5, 5.5, 7.5, 8.5, 11.5):
        a = kirsch_activation(vexat_et, lp0, force)
        x, residual_N = k94.reference_vexat_initial_state(vexat_et, a, lp0)
        exact = vexat_initial_state(vexat_et, a, lp0, 0.0)
        if force <= 7.5:
            np.testing.assert_allclose(x, exact, rtol=0, atol=1e-12)
            assert abs(residual_N) < 1e-9
        else:
            # fiber on the slack-tendon branch: fiber force − tendon force ≈ nominal force
            assert x[0] / lo > 1.05
            assert 0.6 * force < residual_N < 1.1 * force


def test_specs_carry_the_initialiser():
    ref = k94.trial_specs(forces_N=[5.5], include_fig3=False)
    assert {s["vexat_initialiser"] for s in ref} == {"greedy"}
    paper = k94.trial_specs(forces_N=[5.5], include_fig3=False, variant="paper")
    assert {s["vexat_initialiser"] for s in paper} == {"equilibrium"}
    forced = k94.trial_specs(forces_N=[5.5], include_fig3=False, vexat_initialiser="equilibrium")
    assert {s["vexat_initialiser"] for s in forced} == {"equilibrium"}
    with pytest.raises(ValueError):
        k94.trial_specs(vexat_initialiser="bisection")
    assert k94.VARIANT_SETTINGS["reference"]["vexat_initialiser"] == "greedy"


def test_greedy_start_transient_lowers_small_amplitude_vaf():
    base = {
        "model": "vexat",
        "tendon": "elastic",
        "fit": "fig12",
        "amplitude_mm": 0.4,
        "bandwidth_hz": 15.0,
        "target_force_N": 11.5,
        "seed": 0,
        "variant": "reference",
        "params_file": None,
    }
    greedy = k94.run_trial(base | {"vexat_initialiser": "greedy"})
    exact = k94.run_trial(base | {"vexat_initialiser": "equilibrium"})
    fg, fe = greedy.arrays["force_N"], exact.arrays["force_N"]
    # the greedy start: slack tendon at t = 0, then the same steady trial
    assert fg[0] < 0.1 < 11.0 < fe[0]
    assert abs(fg[-1] - fe[-1]) < 1e-3
    assert greedy.row["initial_residual_N"] > 10.0
    assert exact.row["initial_residual_N"] == 0.0
    # stiffness barely moves; the time-domain VAF drops from ≈83 % to ≈25 %
    assert greedy.row["stiffness_N_per_m"] == pytest.approx(
        exact.row["stiffness_N_per_m"], rel=0.02
    )
    assert exact.row["vaf"] > 0.80
    assert greedy.row["vaf"] < 0.40


def test_off_grid_amplitude_and_bandwidth_run():
    # trial_specs accepts any grid; each trial builds its own waveform (it used to look the
    # waveform up in the paper's nine and fail with a KeyError)
    import perturbations

    specs = k94.trial_specs(models=["hill"], tendons=["elastic"], forces_N=[5.5],
                            amplitudes_mm=[1.2], bandwidths_hz=[50.0], include_fig3=False)
    assert len(specs) == 1
    result = k94.run_trial(specs[0])
    assert result.row["status"] == "ok", result.row["error"]
    # the study band ends near the requested 50 Hz (the reference rule searches to bw + 1 Hz)
    assert 45.0 < result.row["band_hi_hz"] <= 51.0
    expected = perturbations.reference_waveforms(
        seed=0, amplitudes_mm=(1.2,), bandwidths_hz=(50.0,), time_grid_kind="reference",
        derivative="reference",
    ).waveforms[0]
    np.testing.assert_array_equal(result.arrays["length_change_m"], expected.length_m)
    np.testing.assert_array_equal(result.arrays["velocity_m_per_s"], expected.velocity_m_per_s)
    assert result.arrays["length_change_m"].max() == pytest.approx(1.2e-3, rel=1e-12)


@pytest.mark.parametrize("variant", ["reference", "paper"])
def test_a_waveform_is_the_same_in_any_grid(variant):
    # what keeps the paper-grid trials byte-identical to the nine-waveform set
    nine = k94.waveforms(0, variant)
    for w in nine.waveforms:
        own = k94.waveforms(0, variant, (w.amplitude_mm,), (w.bandwidth_hz,))
        np.testing.assert_array_equal(own.time_s, nine.time_s)
        np.testing.assert_array_equal(own.waveforms[0].length_m, w.length_m)
        np.testing.assert_array_equal(own.waveforms[0].velocity_m_per_s, w.velocity_m_per_s)


@pytest.mark.parametrize(
    "grid",
    [
        {"amplitudes_mm": [0.0]},
        {"amplitudes_mm": [-0.4]},
        {"amplitudes_mm": []},
        {"bandwidths_hz": [166.5]},
        {"bandwidths_hz": [float("nan")]},
    ],
)
def test_unservable_grid_is_rejected_before_any_trial(grid):
    with pytest.raises(ValueError, match=next(iter(grid))):
        k94.trial_specs(**grid)
