"""Leonard et al. 2010 and Herzog & Leonard 2002 with VEXAT, end to end against the spec.

Both experiments run through the CLI (``vexatlab experiment NAME --out D --models vexat``)
and the numbers are read back from the ``metrics.csv`` and the per-simulation CSVs it writes.
The spec's numbers are in shared/spec/experiments.md (beside the repository), sections (a), (b).

Leonard 2010 (paper Fig. 10): the spec gives the titin-actin bond slip-off at 3.38 lo (linear
titin) and 1.99 lo (WLC titin) and the WLC contour length 2.32 lo, to two decimals; a value
matches when it rounds to the printed number (|ours - spec| <= 0.005). Measured, reference
settings (5400 output samples) and ``--quick`` (1400 samples):

=====================  ======  ==================  ===================
quantity               spec    reference (5400)    quick (1400)
=====================  ======  ==================  ===================
linear slip-off (lo)   3.38    3.3786 (-0.0014)    3.3749 (-0.0051) x
WLC slip-off (lo)      1.99    2.0013 (+0.0113) x  1.9893 (-0.0007)
WLC contour (lo)       2.32    2.3224 (+0.0024)    2.3224 (+0.0024)
linear slip-off force  ~5.14   5.1146 f_o          5.2098 f_o
=====================  ======  ==================  ===================

x = does not match at the printed precision (kept as strict xfails, not widened). The slip-off
rule takes the sample 10 *samples* before the first L^A - (l^1 + L^T12) <= 0, so the annotated
length depends on the output rate: 10 samples are 0.10 s (0.0045 lo of stretch) at 5400
samples and 0.39 s (0.018 lo) at 1400. The first non-positive gap itself lies at about
2.006 lo (WLC) in both runs; with linear titin it comes 0.26 s after the ramp has ended
(t = 52.69 s, ramp end 52.43 s), so at the reference rate the annotated sample is in the hold
at the end length 3.3786 lo.

Herzog & Leonard 2002 (``--quick`` = 9 mm/s trial 3 = paper Fig. 9, spec table row 7B-3):
the trial's key points (stimulation 0.99 -> 8.52 s, ramp 2.39 -> 3.39 s from 0.021 to 9.077 mm
at 9.06 mm/s, record 0 -> 13.49 s) must be what was simulated, and the VEXAT forces are
compared with the spec's experimental numbers for 7B-3 (N). Measured deviation of VEXAT:

=======================  ======  =================  =================
quantity                 spec    elastic tendon     rigid tendon
=======================  ======  =================  =================
F(ramp start - 0.05 s)   21.54   21.228 (-1.45 %)   21.387 (-0.71 %)
F(ramp end)              35.75   34.134 (-4.52 %)   35.764 (+0.04 %)
F_max                    36.59   34.134 (-6.71 %) x 35.764 (-2.26 %)
time of F_max (s)        3.37    3.39 x             3.39 x
F(t_end)                 9.77    5.763 (-41.0 %) x  5.757 (-41.1 %) x
F_passive(t_end)         5.87    5.763 (-1.82 %)    5.757 (-1.92 %)
=======================  ======  =================  =================

A force "matches" when it is within 5 % of the experiment; each matching one is asserted
within its measured deviation + 0.5 percentage points (a worse agreement fails). x = does not
match and is reported, not asserted with a widened tolerance: the model peaks at the end of
the ramp, 0.02 s after the experiment, and keeps no force enhancement after the stimulation
(F(t_end) equals the passive run's), which is the paper's own observation ("the passive force
enhancement remains above both models for t > 8.5 s") and is asserted as such.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.experiments import herzog_leonard_2002 as hl

#: half a unit of the spec's last printed digit (two decimals)
PRINTED = 0.005


def _run(out, *args) -> pd.DataFrame:
    result = CliRunner().invoke(
        main, ["experiment", *args, "--out", str(out), "--models", "vexat", "--jobs", "1",
               "--no-progress"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    return pd.read_csv(out / "metrics.csv")


# ---- Leonard, Joumaa & Herzog 2010 ---------------------------------------------------------------


@pytest.fixture(scope="module", params=["reference", "quick"])
def ljh_active(request, tmp_path_factory):
    """Active-run metrics by variant, for the reference (5400 samples) and quick settings."""
    args = ["leonard-2010"] + (["--quick"] if request.param == "quick" else [])
    metrics = _run(tmp_path_factory.mktemp(f"ljh_{request.param}"), *args)
    assert (metrics["status"] == "ok").all() and len(metrics) == 4
    active = metrics[metrics["kind"] == "active"].set_index("variant")
    return request.param, active


def _xfail_if(request, settings: str, which: str, reason: str) -> None:
    if settings == which:
        request.node.add_marker(pytest.mark.xfail(strict=True, reason=reason))


def test_leonard_linear_titin_slip_off_length(ljh_active, request):
    """Linear titin: bond slip-off at 3.38 lo (spec (b), printed precision)."""
    settings, active = ljh_active
    _xfail_if(
        request,
        settings,
        "quick",
        "quick (1400 samples): slip-off annotated at 3.3749 lo, 0.0051 below the printed 3.38 "
        "(the 10-sample lookback spans 0.018 lo at this rate)",
    )
    value = active.loc["vexat-linear", "slip_off_length_norm"]
    assert active.loc["vexat-linear", "paper_slip_off_length_norm"] == 3.38
    assert abs(value - 3.38) <= PRINTED, value


def test_leonard_wlc_titin_slip_off_length(ljh_active, request):
    """WLC titin: bond slip-off at 1.99 lo (spec (b), printed precision)."""
    settings, active = ljh_active
    _xfail_if(
        request,
        settings,
        "reference",
        "reference settings (5400 samples): slip-off annotated at 2.0013 lo, 0.0113 above the "
        "paper's 1.99 (first non-positive titin-actin gap at ~2.006 lo)",
    )
    value = active.loc["vexat-wlc", "slip_off_length_norm"]
    assert active.loc["vexat-wlc", "paper_slip_off_length_norm"] == 1.99
    assert abs(value - 1.99) <= PRINTED, value


def test_leonard_wlc_contour_length_is_reached(ljh_active):
    """WLC titin: contour length 2.32 lo (spec (b)), reached within the stretch to 3.38 lo."""
    _, active = ljh_active
    row = active.loc["vexat-wlc"]
    assert abs(row["contour_length_norm"] - 2.32) <= PRINTED, row["contour_length_norm"]
    assert row["contour_length_norm"] > row["slip_off_length_norm"]  # slips before it is taut
    assert np.isfinite(row["contour_force_norm"])  # the stretch went past it


# ---- Herzog & Leonard 2002, 9 mm/s trial 3 (Fig. 9) ----------------------------------------------

#: spec experiments.md (a), row "9 (7B) | 3: L57,F57"
KEY_POINTS_7B3 = dict(stim_on_s=0.99, stim_off_s=8.52, ramp_start_s=2.39, ramp_end_s=3.39,
                      length_start_mm=0.021, length_end_mm=9.077, slope_mm_per_s=9.06,
                      t_end_s=13.49)  # fmt: skip
#: spec "Reproduced experimental reference numbers (N)", row 7B-3
EXPERIMENT_7B3 = dict(force_before_ramp_N=21.54, force_ramp_end_N=35.75, force_peak_N=36.59,
                      force_end_N=9.77, passive_force_end_N=5.87)  # fmt: skip
#: measured relative deviation + 0.5 percentage points, for the forces that match (<= 5 %)
FORCE_TOLERANCE = {
    "elastic": dict(force_before_ramp_N=0.0195, force_ramp_end_N=0.0502,
                    passive_force_end_N=0.0232),
    "rigid": dict(force_before_ramp_N=0.0121, force_ramp_end_N=0.0054, force_peak_N=0.0276,
                  passive_force_end_N=0.0242),
}  # fmt: skip


@pytest.fixture(scope="module")
def hl_run(tmp_path_factory):
    """metrics.csv and the simulated traces of the quick Herzog & Leonard run."""
    out = tmp_path_factory.mktemp("hl2002")
    metrics = _run(out, "herzog-leonard-2002", "--quick")
    assert (metrics["status"] == "ok").all() and len(metrics) == 6
    traces = {name: pd.read_csv(out / "simulations" / f"{name}.csv") for name in metrics["name"]}
    return metrics.set_index("name"), traces


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_herzog_leonard_simulates_the_spec_key_points(hl_run, tendon):
    """The active run spans the record, ramps at the table's times, length and slope, and is
    stimulated exactly on the table's window."""
    metrics, traces = hl_run
    kp = KEY_POINTS_7B3
    name = f"hl2002_9mms_trial3_vexat_{tendon}_active"
    row, tr = metrics.loc[name], traces[name]
    assert (row["speed_mm_per_s"], row["trial"]) == (9, 3)
    assert (row["ramp_start_s"], row["ramp_end_s"]) == (kp["ramp_start_s"], kp["ramp_end_s"])
    assert abs(row["ramp_speed_mm_per_s"] - kp["slope_mm_per_s"]) <= PRINTED
    t = tr["time_s"].to_numpy()
    path_mm = tr["path_length_m"].to_numpy() * 1e3
    assert t[0] == 0.0 and t[-1] == pytest.approx(kp["t_end_s"], abs=1e-12)
    before, after = t <= kp["ramp_start_s"], t >= kp["ramp_end_s"]
    assert np.ptp(path_mm[before]) == 0.0 and np.ptp(path_mm[after]) == 0.0
    stretch = path_mm[after][0] - path_mm[before][0]
    assert stretch == pytest.approx(kp["length_end_mm"] - kp["length_start_mm"], abs=1e-9)
    on = (t >= kp["stim_on_s"]) & (t <= kp["stim_off_s"])
    exc = tr["excitation"].to_numpy()
    assert np.all(exc[on] == 1.0) and np.all(exc[~on] == 0.0)


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_herzog_leonard_forces_vs_experiment(hl_run, tendon):
    """VEXAT forces at the 7B-3 key points against the experiment (module docstring)."""
    metrics, traces = hl_run
    active = metrics.loc[f"hl2002_9mms_trial3_vexat_{tendon}_active"]
    passive = metrics.loc[f"hl2002_9mms_trial3_vexat_{tendon}_passive"]
    ours = {k: active[k] for k in EXPERIMENT_7B3 if k != "passive_force_end_N"}
    ours["passive_force_end_N"] = passive["force_end_N"]
    for key, exp in EXPERIMENT_7B3.items():
        # the product reads these from the bundled trace; the spec prints them to 2 decimals
        assert abs(active[f"exp_{key}"] - exp) <= 0.005 + 1e-12, key
    for key, tol in FORCE_TOLERANCE[tendon].items():
        dev = ours[key] / EXPERIMENT_7B3[key] - 1.0
        assert abs(dev) <= tol, (key, f"{dev:+.2%}")
    # the paper: VEXAT force rises steadily over the ramp (peaking at its end) ...
    tr = traces[f"hl2002_9mms_trial3_vexat_{tendon}_active"]
    t, f = tr["time_s"].to_numpy(), tr["tendon_force_N"].to_numpy()
    ramp = (t >= hl.KEY_POINTS[(9, 3)].ramp_start_s) & (t <= hl.KEY_POINTS[(9, 3)].ramp_end_s)
    assert np.all(np.diff(f[ramp]) > 0.0)
    assert active["time_peak_s"] == KEY_POINTS_7B3["ramp_end_s"]
    # ... and the experiment's residual force enhancement stays above the model's, which has
    # none left once the stimulation is off
    assert ours["force_end_N"] < EXPERIMENT_7B3["force_end_N"]
    assert active["force_end_N"] == pytest.approx(passive["force_end_N"], abs=1e-6)
