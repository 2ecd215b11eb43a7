"""Shared experiment machinery: inputs, grids, crossings, the report fragment, the CLI's
bad-input handling, and the reference-data readers."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.experiments import common
from vexatlab.experiments import reference_data_io as rdio


def reference_data_dir() -> Path:
    """The reference data (env VEXATLAB_REFERENCE_DATA or <repo>/../shared/reference-data)."""
    env = os.environ.get("VEXATLAB_REFERENCE_DATA")
    path = (
        Path(env)
        if env
        else Path(__file__).resolve().parents[1] / ".." / "shared" / ("reference-data")
    )
    if not (path / "leonard2010").is_dir():
        pytest.skip(f"reference data not found at {path}")
    return path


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


def test_read_format_a(tmp_path):
    path = tmp_path / "a.csv"
    path.write_text("x,Curve1\n2,1\n1,2\n\nx,Curve2\n5,6\nx,Curve1\n7,8\n")
    series = rdio.read_format_a(path)
    assert list(series) == ["Curve1", "Curve2", "Curve1#2"]
    np.testing.assert_array_equal(series["Curve1"], [[2, 1], [1, 2]])  # digitising order kept
    path.write_text("x,Curve1\n1,2,3\n")
    with pytest.raises(rdio.ReferenceDataError, match="expected 2 fields"):
        rdio.read_format_a(path)
    with pytest.raises(rdio.ReferenceDataError, match="not found"):
        rdio.read_format_a(tmp_path / "missing.csv")


def test_read_format_b_drops_untimed_rows(tmp_path):
    path = tmp_path / "b.csv"
    path.write_text("Time (s),F43 (N),L43 (mm)\n0,1.5,0.1\n0.01,1.6,0.2\n,,\n,2.0,3.0\n")
    df = rdio.read_format_b(path)
    assert list(df.columns) == ["time_s", "F43_N", "L43_mm"]
    assert len(df) == 2


def test_reference_data_files():
    root = reference_data_dir()
    fp = rdio.ljh2010_failure_points(root)
    # README: 7.433 ± 1.879 µm, 1028.1 ± 164.2 kPa; 6.291 ± 1.119 µm, 262.0 ± 54.7 kPa
    assert fp["active"].length_norm == pytest.approx(7.433 / 2.2, abs=2e-3)
    assert fp["active"].force_norm == pytest.approx(1028.1 / 200.0, abs=2e-3)
    assert fp["passive"].length_sd_norm == pytest.approx(1.119 / 2.2, abs=2e-3)
    assert fp["passive"].force_sd_norm == pytest.approx(54.7 / 200.0, abs=2e-3)
    env = rdio.ljh2010_envelopes(root)
    assert all(np.all(np.diff(v[:, 0]) >= 0) for v in env.values())
    assert rdio.hl2002_start_length_norm(root) == pytest.approx(0.9607448010823296, abs=0)
    tr = rdio.hl2002_traces(root, 3, 3)
    assert tr.time_s.size == rdio.HL2002_7A_ROWS
    assert tr.time_s[-1] == pytest.approx(14.99)
    tr9 = rdio.hl2002_traces(root, 9, 3)
    assert tr9.active_length_mm[0] == pytest.approx(0.0, abs=0.2)
    assert tr9.active_length_mm[-1] == pytest.approx(9.0, abs=0.2)
    with pytest.raises(rdio.ReferenceDataError):
        rdio.hl2002_traces(root, 5, 3)
