"""The Format-A reader and the Kirsch 1994 digitised-figure loaders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from reports import paper_values as pv
from reports import reference_data as rd

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference-data"
needs_reference = pytest.mark.skipif(
    not (REFERENCE / "kirsch1994").is_dir(), reason="reference data not available"
)


def test_read_format_a_blocks(tmp_path: Path) -> None:
    path = tmp_path / "f.csv"
    path.write_text("x,Curve1\n3,1.5\n1,0.5\n\nx,15Hz\n2,4\n\n\nx,Curve1\n5,6\n")
    series = rd.read_format_a(path)
    assert list(series) == ["Curve1", "15Hz", "Curve1#2"]  # a repeated label never merges
    np.testing.assert_array_equal(series["Curve1"], [[3, 1.5], [1, 0.5]])  # digitising order
    np.testing.assert_array_equal(rd.sorted_by_x(series["Curve1"]), [[1, 0.5], [3, 1.5]])
    assert series["Curve1#2"].shape == (1, 2)


def test_read_format_a_errors(tmp_path: Path) -> None:
    with pytest.raises(rd.ReferenceDataError, match="not found"):
        rd.read_format_a(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("x,Curve1\n1,2,3\n")
    with pytest.raises(rd.ReferenceDataError, match=r"bad.csv:2: expected 2 fields"):
        rd.read_format_a(bad)
    bad.write_text("1,2\n")
    with pytest.raises(rd.ReferenceDataError, match=r"bad.csv:1: data row before a header"):
        rd.read_format_a(bad)
    with pytest.raises(rd.ReferenceDataError, match="no kirsch1994"):
        rd.kirsch_dir(tmp_path)


@needs_reference
def test_kirsch_normalised_reproduces_the_paper_columns() -> None:
    df = rd.kirsch_normalised(REFERENCE).set_index(["quantity", "amplitude_mm", "bandwidth_hz"])
    k = df.loc["norm_stiffness_per_mm"]
    assert k.loc[(0.4, 15.0), "mean"] == pytest.approx(0.5635, abs=5e-5)
    assert k.loc[(1.6, 90.0), "mean"] == pytest.approx(0.5029, abs=5e-5)
    assert list(k["n_points"]) == [19, 12, 14, 13, 0, 0, 28, 8, 12]
    b = df.loc["norm_damping_s_per_mm"]
    assert b.loc[(0.8, 35.0), "n_points"] == 30
    for (amp, bw), row in k.iterrows():
        paper = pv.kirsch_value("A", amp, bw)
        if np.isnan(paper):
            assert np.isnan(row["mean"])
        else:
            assert f"{row['mean']:1.2f}" == f"{paper:1.2f}"
    for (amp, bw), row in b.iterrows():
        assert f"{row['mean']:1.4f}" == f"{pv.kirsch_value('B', amp, bw):1.4f}"


@needs_reference
def test_kirsch_fig3_and_fig12() -> None:
    fig3 = rd.kirsch_fig3(REFERENCE / "kirsch1994")
    assert fig3["gain"][90.0].shape == (71, 2) and fig3["gain"][15.0].shape == (13, 2)
    assert np.all(np.diff(fig3["phase"][90.0][:, 0]) >= 0)
    fig12 = rd.kirsch_fig12(REFERENCE)
    assert fig12["K"]["soleus"].shape == (40, 2) and fig12["D"]["mg"].shape == (34, 2)
    assert np.all(np.diff(fig12["D"]["soleus"][:, 0]) >= 0)
