"""Tables 4/5: formats, the bold rule, the band-printing quirk, files, the paper comparison."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from reports import paper_values as pv
from reports import tables as tb
from reports.summary import SUMMARY_COLUMNS, kirsch_rows


def paper_summary(scale: dict[str, float] | None = None) -> pd.DataFrame:
    """A summary whose model rows reproduce the paper's printed cells (optionally scaled)."""
    scale = scale or {}
    cells = pv.paper_cells()
    rows = []
    for tendon in pv.TENDONS:
        for model in ("vexat", "hill"):
            for amp in pv.AMPLITUDES_MM:
                for bw in pv.BANDWIDTHS_HZ:
                    sel = cells[
                        (cells["tendon"] == tendon) & (cells["model"] == model)
                        & (cells["amplitude_mm"] == amp) & (cells["bandwidth_hz"] == bw)
                    ].set_index("block")  # fmt: skip
                    lo, hi = sel.loc["D", "paper_text"].split("-")
                    f = scale.get(model, 1.0)
                    rows.append(
                        {
                            "tendon": tendon, "model": model, "amplitude_mm": amp,
                            "bandwidth_hz": bw,
                            "norm_stiffness_per_mm": sel.loc["A", "paper_value"] * f,
                            "norm_damping_s_per_mm": sel.loc["B", "paper_value"] * f,
                            "vaf_percent": sel.loc["C", "paper_value"],
                            "band_lo_hz": 3.252 if lo == "4" else float(lo) + 0.1,
                            "band_hi_hz": bw + 0.6 if float(hi) == bw else float(hi),
                            "n_trials": 10, "n_failed": 0,
                        }
                    )  # fmt: skip
    rows += kirsch_rows()
    return pd.DataFrame(rows, columns=SUMMARY_COLUMNS)


def test_paper_values_complete() -> None:
    cells = pv.paper_cells()
    assert len(cells) == 2 * 3 * 4 * 9
    get = cells.set_index(["table", "model", "block", "amplitude_mm", "bandwidth_hz"])
    assert get.loc[(4, "vexat", "C", 0.4, 15.0), "paper_text"] == "64"
    assert get.loc[(4, "hill", "A", 0.4, 90.0), "paper_value"] == 1.68
    assert get.loc[(5, "hill", "D", 1.6, 90.0), "paper_text"] == "13-90"
    assert get.loc[(5, "vexat", "B", 1.6, 90.0), "paper_value"] == 0.0039
    assert get.loc[(4, "kirsch", "A", 0.8, 35.0), "paper_text"] == ""


def test_number_formats() -> None:
    assert tb.number_cell("A", 0.3349).text == "0.33"
    assert tb.number_cell("B", 0.004449).text == "0.0044"
    assert tb.number_cell("C", 85.4).text == "85"
    assert tb.number_cell("A", float("nan")).text == ""


@pytest.mark.parametrize(
    ("vaf", "text", "bold"),
    [(77.49, "77", True), (64.0, "64", True), (77.5, "78", False), (78.0, "78", False),
     (91.2, "91", False)],
)  # fmt: skip
def test_vaf_bold_rule(vaf: float, text: str, bold: bool) -> None:
    cell = tb.number_cell("C", vaf, bold_rule=True)
    assert (cell.text, cell.bold) == (text, bold)
    assert ("<b>" in cell.to_html()) is bold
    assert (r"\textbf{" in cell.to_tex()) is bold


def test_matlab_round_half_away_from_zero() -> None:
    assert tb.matlab_round(76.5) == 77.0
    assert tb.matlab_round(-2.5) == -3.0
    assert tb.matlab_round(13.49) == 13.0


@pytest.mark.parametrize(
    ("lo", "hi", "bw", "text", "html"),
    [
        (3.252, 15.609, 15.0, "4-15", "4-15"),  # typical model band -> printed as Kirsch's
        (5.0, 14.0, 15.0, "4-15", "4-15"),  # lb = 5 is not > 5; ub = 14 is not < 14
        (7.15, 90.404, 90.0, "7-90", "<b>7</b>-90"),
        (13.2, 90.4, 90.0, "13-90", "<b>13</b>-90"),
        (3.252, 33.9, 35.0, "4-34", "4-<b>34</b>"),
        (6.0, 80.2, 90.0, "6-80", "<b>6</b>-<b>80</b>"),
    ],
)
def test_band_printing_quirk(lo: float, hi: float, bw: float, text: str, html: str) -> None:
    cell = tb.band_cell(lo, hi, bw)
    assert cell.text == text
    assert cell.to_html() == html


def test_band_cell_blank_when_missing() -> None:
    assert tb.band_cell(float("nan"), 15.6, 15.0).text == ""


def test_tables_reproduce_the_paper_from_paper_values() -> None:
    summary = paper_summary()
    cells = pv.paper_cells()
    for tendon in pv.TENDONS:
        ours = tb.table_cells(summary, tendon).set_index(
            ["block", "column", "amplitude_mm", "bandwidth_hz"]
        )
        for r in cells[cells["tendon"] == tendon].itertuples():
            text = ours.loc[(r.block, r.model, r.amplitude_mm, r.bandwidth_hz), "text"]
            expected = "78" if (r.model, r.block) == ("kirsch", "C") else r.paper_text
            assert text == expected, (tendon, r.block, r.model, r.amplitude_mm, r.bandwidth_hz)
    t4 = tb.table_cells(summary, "elastic").set_index(
        ["block", "column", "amplitude_mm", "bandwidth_hz"]
    )
    assert t4.loc[("C", "vexat", 0.4, 15.0), "bold"]  # 64 < 78
    assert not t4.loc[("C", "vexat", 1.6, 35.0), "bold"]  # 91
    assert t4.loc[("D", "hill", 0.8, 90.0), "bold"]  # "7-90"
    assert not t4.loc[("C", "kirsch", 0.4, 15.0), "bold"]


def test_paper_comparison_all_within_when_equal() -> None:
    comp = tb.paper_comparison(paper_summary())
    assert len(comp) == 2 * 2 * 4 * 9
    assert comp["within_tolerance"].all()
    assert set(comp["model"]) == {"vexat", "hill"}
    # Hill RT 35 Hz 0.8 mm K/F prints 0.00: relative difference undefined, equal print counts
    zero = comp[(comp["table"] == 5) & (comp["block"] == "A") & (comp["paper_text"] == "0.00")]
    assert len(zero) == 2 and zero["rel_diff"].isna().all()


def test_paper_comparison_tolerances() -> None:
    comp = tb.paper_comparison(paper_summary({"vexat": 1.12, "hill": 1.15}))
    ab = comp[comp["block"].isin(["A", "B"])]
    vexat = ab[ab["model"] == "vexat"]
    hill = ab[(ab["model"] == "hill") & (ab["paper_value"] > 0.02)]
    assert not vexat["within_tolerance"].any()  # 12 % > 10 %
    assert hill["within_tolerance"].all()  # 15 % <= 20 %
    assert vexat["rel_diff"].round(6).eq(0.12).all()


def test_paper_comparison_vaf_points_and_missing() -> None:
    summary = paper_summary()
    sel = (summary["model"] == "vexat") & (summary["tendon"] == "elastic")
    summary.loc[sel & (summary["amplitude_mm"] == 0.4), "vaf_percent"] += 5.5
    summary.loc[sel & (summary["amplitude_mm"] == 0.8), "vaf_percent"] += 4.5
    summary.loc[sel & (summary["amplitude_mm"] == 1.6), "norm_stiffness_per_mm"] = float("nan")
    comp = tb.paper_comparison(summary)
    c = comp[(comp["table"] == 4) & (comp["model"] == "vexat")]
    assert not c[(c["block"] == "C") & (c["amplitude_mm"] == 0.4)]["within_tolerance"].any()
    assert c[(c["block"] == "C") & (c["amplitude_mm"] == 0.8)]["within_tolerance"].all()
    missing = c[(c["block"] == "A") & (c["amplitude_mm"] == 1.6)]
    assert not missing["within_tolerance"].any() and (missing["ours_text"] == "").all()


def test_write_paper_tables(tmp_path: Path) -> None:
    written = tb.write_paper_tables(paper_summary(), tmp_path / "out")
    names = sorted(p.name for p in written)
    assert names == sorted(
        [f"{s}.{e}" for s in tb.TABLE_STEM.values() for e in ("csv", "html", "tex")]
        + ["paper_comparison.csv"]
    )
    assert all(p.is_file() for p in written)
    tex = (tmp_path / "out" / "table4_elastic_tendon.tex").read_text()
    assert r"\textbf{64}" in tex and r"\textbf{7}-90" in tex and "0.0118" in tex
    html = (tmp_path / "out" / "table5_rigid_tendon.html").read_text()
    assert "<b>13</b>-90" in html and "Kirsch et al." in html
    csv = pd.read_csv(tmp_path / "out" / "table4_elastic_tendon.csv", keep_default_na=False)
    assert len(csv) == 4 * 3 * 3 * 3
    kirsch = csv[(csv["column"] == "kirsch") & (csv["block"] == "A")]
    assert list(kirsch["text"].astype(str)) == [
        "0.56", "0.85", "0.87", "0.46", "", "", "0.28", "0.38", "0.50"
    ]  # fmt: skip
    assert not list(tmp_path.joinpath("out").glob(".*.tmp"))


def test_table_cells_rejects_unknown_tendon() -> None:
    with pytest.raises(ValueError, match="tendon"):
        tb.table_cells(paper_summary(), "stiff")


def test_grouped_lookup_equals_the_plain_lookup():
    """The fast lookup of table_cells against the obviously-correct one, on a summary with
    repeated and near-equal keys."""
    import numpy as np
    import pandas as pd

    from reports import tables as tb

    rng = np.random.default_rng(0)
    rows = []
    for tendon in ("elastic", "rigid"):
        for model in ("vexat", "hill", "kirsch", "other"):
            for amp in (0.4, 0.8, 1.6, 0.4 + 1e-12):
                for bw in (15.0, 35.0, 90.0):
                    rows.append({"tendon": tendon, "model": model, "amplitude_mm": amp,
                                 "bandwidth_hz": bw, "norm_stiffness_per_mm": rng.random()})
    summary = pd.DataFrame(rows).sample(frac=1.0, random_state=1).reset_index(drop=True)
    for tendon in ("elastic", "rigid"):
        groups = tb._by_model(summary, tendon)
        for model in ("vexat", "hill", "kirsch", "other", "missing"):
            for amp in (0.4, 0.8, 1.6):
                for bw in (15.0, 35.0, 90.0, 60.0):
                    fast = tb._lookup_grouped(groups, model, amp, bw)
                    slow = tb._lookup(summary, tendon, model, amp, bw)
                    assert fast.equals(slow), (tendon, model, amp, bw)
