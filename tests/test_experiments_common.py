"""Shared experiment machinery: inputs, grids, crossings, the report fragment, the CLI's
bad-input handling, and the reference-data readers."""

from __future__ import annotations

import importlib
import types

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.experiments import common
from vexatlab.refdata import (
    ReferenceDataError,
    bundled_root,
    data_files,
    reference_data_record,
)
from vexatlab.refdata import herzog_leonard2002 as hl2002
from vexatlab.refdata import leonard2010 as ljh2010

# ---- inputs -------------------------------------------------------------------------------------


def test_ramp_is_sharp_with_exact_velocity():
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    value, rate = common.ramp(t, 1.0, 2.0, 3.0, 5.0)
    np.testing.assert_allclose(value, [3.0, 3.0, 3.0, 4.0, 5.0, 5.0])
    # the slope on [t_start, t_end], both ends inclusive, 0 elsewhere
    np.testing.assert_allclose(rate, [0.0, 0.0, 2.0, 2.0, 2.0, 0.0])
    with pytest.raises(ValueError, match="before its start"):
        common.ramp(t, 2.0, 1.0, 0.0, 1.0)


def test_step_excitation_is_inclusive():
    step = common.StepExcitation(0.7, 1.0, 2.0)
    assert [step(x) for x in (0.999, 1.0, 1.5, 2.0, 2.001)] == [0.0, 0.7, 0.7, 0.7, 0.0]
    np.testing.assert_allclose(step.sample(np.array([0.5, 1.0, 2.5])), [0.0, 0.7, 0.0])


def test_time_grid_contains_key_times_exactly():
    keys = [0.123456, 1.0, 2.7182818]
    grid = common.time_grid(0.0, 3.0, 31, keys)
    assert np.all(np.diff(grid) > 0)
    for k in keys:
        assert k in grid
    assert grid[0] == 0.0 and grid[-1] == 3.0
    # a key time within round-off of a base sample replaces it rather than duplicating it
    assert common.time_grid(0.0, 1.0, 11, [0.3 + 1e-12]).size == 11


def test_interp_crossing_direction_and_missing():
    x = np.linspace(0.0, 1.0, 11)
    y = 2.0 * x
    assert common.interp_crossing(x, y, 1.05) == pytest.approx(0.525)
    assert np.isnan(common.interp_crossing(x, y, 1.05, rising=False))
    assert np.isnan(common.interp_crossing(x, y, 3.0))


def test_parse_list_rejects_unknown():
    assert common.parse_list("hill, vexat,hill", common.MODELS, "models") == ["hill", "vexat"]
    with pytest.raises(ValueError, match="allowed"):
        common.parse_list("hill,foo", common.MODELS, "models")


def test_isometric_path_includes_tendon_stretch():
    p = common.cat_soleus("vexat", "elastic")
    lat, cos_a = common.fiber_geometry(p, 1.0)
    assert 0.99 < cos_a < 1.0
    elastic = common.isometric_path_length_m(p, 1.0, True)
    rigid = common.isometric_path_length_m(p, 1.0, False)
    assert rigid == pytest.approx(lat + p.architecture.tendon_slack_length_m)
    # the stretched tendon carries (f^L + f^PE) cos(alpha) at its length
    lt_norm = (elastic - lat) / p.architecture.tendon_slack_length_m
    f_expected = p.curves["active_force_length"](1.0) + p.curves["fiber_force_length"](1.0)
    assert p.curves["tendon_force_length"](lt_norm) == pytest.approx(f_expected * cos_a, rel=1e-6)


def test_section_html_links_relative(tmp_path):
    fig = tmp_path / "a.png"
    fig.write_bytes(b"")
    metrics = pd.DataFrame({"name": ["x<y"], "value": [1.23456789], "status": ["ok"]})
    text = common.section_html("T", "desc", metrics, [(fig, "cap")], ["note"], tmp_path)
    assert 'src="a.png"' in text
    assert "x&lt;y" in text and "1.235" in text and "<li>note</li>" in text


# ---- CLI bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args",
    [
        ["nope", "--out", "X"],
        ["force-length", "--out", "X", "--models", "vexat,foo"],
        ["force-length", "--out", "X", "--tendons", "stiff"],
        ["herzog-leonard-2002", "--out", "X", "--speeds", "5"],
        ["herzog-leonard-2002", "--out", "X", "--trials", "1,4"],
        ["force-velocity", "--out", "X", "--speeds", "3"],
        ["force-length", "--out", "X", "--jobs", "0"],
        ["force-length", "--out", "X", "--reference-data", "/does/not/exist"],
        ["leonard-2010", "--out", "X", "--reference-data", "EMPTY"],
        ["herzog-leonard-2002", "--out", "X", "--reference-data", "EMPTY"],
        ["leonard-2010", "--out", "X", "--tendons", "elastic"],
    ],
)
def test_cli_bad_input_exits_2(tmp_path, args):
    from vexatlab.commands.experiment import command

    (tmp_path / "empty").mkdir()
    args = [a if a != "X" else str(tmp_path / "out") for a in args]
    args = [a if a != "EMPTY" else str(tmp_path / "empty") for a in args]
    result = CliRunner().invoke(command, args)
    assert result.exit_code == 2, result.output
    assert not (tmp_path / "out").exists()


# ---- reference-data readers ---------------------------------------------------------------------


def test_reference_data_files():
    fp = ljh2010.ljh2010_failure_points()
    # README: 7.433 ± 1.879 µm, 1028.1 ± 164.2 kPa; 6.291 ± 1.119 µm, 262.0 ± 54.7 kPa
    assert fp["active"].length_norm == pytest.approx(7.433 / 2.2, abs=2e-3)
    assert fp["active"].force_norm == pytest.approx(1028.1 / 200.0, abs=2e-3)
    assert fp["passive"].length_sd_norm == pytest.approx(1.119 / 2.2, abs=2e-3)
    assert fp["passive"].force_sd_norm == pytest.approx(54.7 / 200.0, abs=2e-3)
    env = ljh2010.ljh2010_envelopes()
    assert all(np.all(np.diff(v[:, 0]) >= 0) for v in env.values())
    assert hl2002.hl2002_start_length_norm() == pytest.approx(0.9607448010823296, abs=0)
    tr = hl2002.hl2002_traces(3, 3)
    assert tr.time_s.size == hl2002.ROWS_7A
    assert tr.time_s[-1] == pytest.approx(14.99)
    tr9 = hl2002.hl2002_traces(9, 3)
    assert tr9.active_length_mm[0] == pytest.approx(0.0, abs=0.2)
    assert tr9.active_length_mm[-1] == pytest.approx(9.0, abs=0.2)
    with pytest.raises(ReferenceDataError, match="no Herzog-Leonard 2002 trial"):
        hl2002.hl2002_traces(5, 3)


def test_experiment_reads_its_data_before_running(tmp_path):
    """A broken override folder stops the run at once, naming the file (exit 2, one line)."""
    from vexatlab.commands.experiment import command

    ref = tmp_path / "ref"
    (ref / "leonard2010").mkdir(parents=True)
    (ref / "leonard2010" / ljh2010.MAIN).write_text("x,Curve1\n5.554,1028\n9.312,oops\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(command, ["leonard-2010", "--out", str(out),
                                          "--reference-data", str(ref)])  # fmt: skip
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1, result.output
    assert f"{ref / 'leonard2010' / ljh2010.MAIN}:3: y value 'oops' is not a number" in errors[0]
    assert not out.exists()


def test_run_experiment_hands_the_parsed_reference_to_finalize(tmp_path):
    seen = {}

    def read_reference(root, specs):
        seen["root"], seen["specs"] = root, specs
        return {"n_files": len(data_files(root))}

    def finalize(ctx):
        seen["ctx"] = ctx
        return common.Finalized(metrics=pd.DataFrame({"name": [], "status": []}))

    fake = types.SimpleNamespace(
        NAME="fake", TITLE="Fake", DESCRIPTION="A fake experiment without trials.",
        trial_specs=lambda models, tendons: [], run_trial=None, finalize=finalize,
        protocol=lambda options: {}, read_reference=read_reference,
    )  # fmt: skip
    manifest = common.run_experiment(fake, tmp_path / "out", jobs=1, progress=False)
    assert seen["root"] == bundled_root() and seen["specs"] == []
    assert seen["ctx"].reference == {"n_files": 24}
    assert seen["ctx"].reference_data == bundled_root()
    assert manifest["reference_data"] == reference_data_record()
    assert manifest["reference_data"]["source"] == "bundled"


def test_every_experiment_module_satisfies_the_written_contract():
    """The Kirsch study and the four benchmark experiments are all :class:`Experiment`s, and a
    module missing a member is not."""
    import types

    from vexatlab.commands.experiment import EXPERIMENTS
    from vexatlab.experiments import kirsch1994

    modules = [kirsch1994] + [importlib.import_module(m) for m in EXPERIMENTS.values()]
    for module in modules:
        assert isinstance(module, common.Experiment), module.__name__
    assert {m.NAME for m in modules} == {"kirsch1994", *EXPERIMENTS}
    broken = types.ModuleType("broken")
    broken.NAME, broken.TITLE = "x", "x"
    broken.trial_specs = kirsch1994.trial_specs
    assert not isinstance(broken, common.Experiment)
