"""Tables 4 (elastic tendon) and 5 (rigid tendon) in the paper's layout, and the comparison
of every model cell with the paper (spec kirsch1994.md §5.3).

Layout: blocks A-D; rows 0.4 / 0.8 / 1.6 mm; columns Kirsch | VEXAT ("Model") | Hill, each at
15 / 35 / 90 Hz. Formats: A ``%1.2f``, B ``%1.4f``, C ``%1.0f``. Printing rules of the reference
code (``tabulateStiffnessDampingVariationPUB.m``):

* C: a model VAF is bold if ``round(VAF) < 78``; the Kirsch cell prints 78 (the range minimum).
* D: the lower edge prints the Kirsch "4" unless ``lb > round(4 + 1) = 5`` (then the model's
  ``lb``, bold); the upper edge prints ``bw`` unless ``ub < round(bw - 1)`` (then the model's
  ``ub``, bold). ``lb``/``ub`` are means over forces in Hz.
"""

from __future__ import annotations

import html
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from reports import paper_values as pv
from reports._io import atomic_write_csv, atomic_write_text

#: The paper's columns; any other model in a summary gets a column after them.
COLUMNS: tuple[str, ...] = ("kirsch", "vexat", "hill")
COLUMN_TITLE: dict[str, str] = {"kirsch": "Kirsch et al.", "vexat": "Model (VEXAT)", "hill": "Hill"}


def table_columns(summary: pd.DataFrame) -> tuple[str, ...]:
    """The paper's columns followed by every other model of ``summary`` (sorted)."""
    extra = sorted(set(summary["model"].astype(str)) - set(COLUMNS)) if len(summary) else []
    return (*COLUMNS, *extra)


def _columns_of(cells: pd.DataFrame) -> tuple[str, ...]:
    return tuple(dict.fromkeys(cells["column"]))
FORMATS: dict[str, str] = {"A": "%1.2f", "B": "%1.4f", "C": "%1.0f", "D": "%1.0f"}
VAF_BOLD_BELOW_PERCENT = 78.0
TABLE_STEM: dict[str, str] = {"elastic": "table4_elastic_tendon", "rigid": "table5_rigid_tendon"}
TEX_BLOCK_TITLE: dict[str, str] = {
    "A": r"A. Norm. stiffness $K/F$ (1/mm)",
    "B": r"B. Norm. damping $\beta/F$ (s/mm)",
    "C": r"C. VAF (\%)",
    "D": r"D. Bandwidth (Hz) s.t. coherence$^2 > 0.67$",
}

#: Acceptance rule: model -> block -> ("rel" | "abs" | "equal", tolerance).
TOLERANCE: dict[str, dict[str, tuple[str, float]]] = {
    "vexat": {"A": ("rel", 0.10), "B": ("rel", 0.10), "C": ("abs", 5.0), "D": ("equal", 0.0)},
    "hill": {"A": ("rel", 0.20), "B": ("rel", 0.20), "C": ("abs", 8.0), "D": ("equal", 0.0)},
}


def matlab_round(x: float) -> float:
    """Round half away from zero, as MATLAB's ``round`` (NaN stays NaN)."""
    return math.copysign(math.floor(abs(x) + 0.5), x) if math.isfinite(x) else x


@dataclass(frozen=True)
class Cell:
    """A printed table cell: a sequence of (text, bold) parts."""

    parts: tuple[tuple[str, bool], ...]

    @property
    def text(self) -> str:
        """The plain printed text."""
        return "".join(t for t, _ in self.parts)

    @property
    def bold(self) -> bool:
        """True if any part is printed bold."""
        return any(b for _, b in self.parts)

    def to_html(self) -> str:
        """HTML, bold parts in ``<b>``."""
        return "".join(f"<b>{html.escape(t)}</b>" if b else html.escape(t) for t, b in self.parts)

    def to_tex(self) -> str:
        """LaTeX, bold parts in ``\\textbf``."""
        parts = ((t.replace("\u00b1", r"$\pm$"), b) for t, b in self.parts)
        return "".join(rf"\textbf{{{t}}}" if b else t for t, b in parts)


BLANK = Cell(())


def number_cell(block: str, value: float, bold_rule: bool = False) -> Cell:
    """Block A, B or C cell for a mean ``value`` (blank if NaN).

    ``bold_rule`` applies the VAF rule (bold if ``round(value) < 78``).
    """
    if not math.isfinite(value):
        return BLANK
    bold = bold_rule and matlab_round(value) < VAF_BOLD_BELOW_PERCENT
    return Cell(((FORMATS[block] % value, bold),))


def band_cell(lo_hz: float, hi_hz: float, bandwidth_hz: float) -> Cell:
    """Block D cell with the reference printing quirk (see module docstring)."""
    if not (math.isfinite(lo_hz) and math.isfinite(hi_hz)):
        return BLANK
    fmt = FORMATS["D"]
    if lo_hz > matlab_round(pv.KIRSCH_BAND_LO_HZ + 1.0):
        lo = (fmt % lo_hz, True)
    else:
        lo = (fmt % pv.KIRSCH_BAND_LO_HZ, False)
    if hi_hz < matlab_round(bandwidth_hz - 1.0):
        hi = (fmt % hi_hz, True)
    else:
        hi = (fmt % bandwidth_hz, False)
    return Cell((lo, ("-", False), hi))


def _lookup(summary: pd.DataFrame, tendon: str, model: str, amp: float, bw: float) -> pd.Series:
    sel = summary[
        (summary["tendon"] == tendon)
        & (summary["model"] == model)
        & np.isclose(summary["amplitude_mm"].astype(float), amp)
        & np.isclose(summary["bandwidth_hz"].astype(float), bw)
    ]
    if sel.empty:
        return pd.Series(dtype=float)
    return sel.iloc[0]


def _by_model(summary: pd.DataFrame, tendon: str) -> dict[str, pd.DataFrame]:
    """The rows of one tendon grouped by model (file order kept), for repeated lookups."""
    sub = summary[summary["tendon"] == tendon]
    return {str(m): g for m, g in sub.groupby("model", sort=False)}


def _lookup_grouped(
    groups: dict[str, pd.DataFrame], model: str, amp: float, bw: float
) -> pd.Series:
    """:func:`_lookup` on :func:`_by_model`'s groups (the same first match, ~50x faster)."""
    g = groups.get(model)
    if g is None:
        return pd.Series(dtype=float)
    sel = g[np.isclose(g["amplitude_mm"].astype(float), amp)
            & np.isclose(g["bandwidth_hz"].astype(float), bw)]  # fmt: skip
    if sel.empty:
        return pd.Series(dtype=float)
    return sel.iloc[0]


def _get(row: pd.Series, column: str) -> float:
    value = row.get(column, math.nan)
    return float(value) if value is not None and pd.notna(value) else math.nan


def spread_cell(cell: Cell, block: str, sd: float) -> Cell:
    """``cell`` followed by `` ± sd`` in the block's format (unchanged if blank or sd NaN)."""
    if not cell.parts or not math.isfinite(sd):
        return cell
    return Cell((*cell.parts, (" \u00b1 " + FORMATS[block] % sd, False)))


def _spread_lookup(spread: pd.DataFrame | None, tendon: str) -> dict[tuple, float]:
    """(block, model, amplitude_mm, bandwidth_hz) -> the ensemble SD of one tendon's cells."""
    if spread is None or spread.empty:
        return {}
    sub = spread[spread["tendon"] == tendon]
    return {
        (r.block, str(r.model), float(r.amplitude_mm), float(r.bandwidth_hz)): float(r.sd)
        for r in sub.itertuples(index=False)
    }


def table_cells(
    summary: pd.DataFrame, tendon: str, spread: pd.DataFrame | None = None
) -> pd.DataFrame:
    """The cells of Table 4 (``tendon="elastic"``) or 5 (``"rigid"``) in long form.

    Parameters
    ----------
    summary : pandas.DataFrame
        ``summary.csv`` rows (including the ``kirsch`` rows).
    tendon : {"elastic", "rigid"}
    spread : pandas.DataFrame, optional
        A seed ensemble's ``ensemble_summary.csv``
        (:func:`reports.ensemble.ensemble_summary`): every model cell of blocks A-C then
        prints ``mean ± SD`` (the pooled mean of ``summary``; the SD over the seeds of the
        per-seed cell, in the block's format), and the table gains an ``sd`` column. None (one
        seed): the paper's layout exactly.

    Returns
    -------
    pandas.DataFrame
        Columns ``table, tendon, block, column, amplitude_mm, bandwidth_hz, value, band_lo_hz,
        band_hi_hz, text, bold`` (and ``sd`` with ``spread``) and ``cell`` (the
        :class:`Cell`), in paper order. ``bold`` follows the mean alone.
    """
    if tendon not in pv.TENDONS:
        raise ValueError(f"tendon: got {tendon!r}, allowed values are {', '.join(pv.TENDONS)}")
    rows = []
    sds = _spread_lookup(spread, tendon)
    groups = _by_model(summary, tendon)
    columns = table_columns(summary)
    for block in pv.BLOCKS:
        for amp in pv.AMPLITUDES_MM:
            for column in columns:
                for bw in pv.BANDWIDTHS_HZ:
                    row = _lookup_grouped(groups, column, amp, bw)
                    value = lo = hi = math.nan
                    if block == "D":
                        lo, hi = _get(row, "band_lo_hz"), _get(row, "band_hi_hz")
                        cell = band_cell(lo, hi, bw)
                    elif block == "C" and column == "kirsch":
                        value = _get(row, "min_vaf_percent")
                        cell = number_cell(block, value)
                    else:
                        value = _get(row, pv.BLOCK_QUANTITY[block])
                        cell = number_cell(block, value, bold_rule=(block == "C"))
                    sd = sds.get((block, column, float(amp), float(bw)), math.nan)
                    cell = spread_cell(cell, block, sd)
                    rows.append(
                        {
                            "table": pv.TABLE_NUMBER[tendon], "tendon": tendon, "block": block,
                            "column": column, "amplitude_mm": amp, "bandwidth_hz": bw,
                            "value": value, "band_lo_hz": lo, "band_hi_hz": hi,
                            "text": cell.text, "bold": cell.bold, "cell": cell,
                        } | ({"sd": sd} if spread is not None else {})
                    )  # fmt: skip
    out = pd.DataFrame(rows)
    if spread is not None:  # sd beside value, the cell last as without a spread
        out = out[[*out.columns.drop(["sd", "cell"]).insert(7, "sd"), "cell"]]
    return out


def _cell_grid(cells: pd.DataFrame) -> dict[tuple[str, float, str, float], Cell]:
    return {(r.block, r.amplitude_mm, r.column, r.bandwidth_hz): r.cell for r in cells.itertuples()}


def table_html(cells: pd.DataFrame, caption: str = "") -> str:
    """The table as an HTML ``<table>`` fragment in the paper's layout (bold as ``<b>``)."""
    grid = _cell_grid(cells)
    columns = _columns_of(cells)
    bw_heads = "".join(f"<th>{bw:g} Hz</th>" for _ in columns for bw in pv.BANDWIDTHS_HZ)
    out = ['<table class="paper-table">']
    if caption:
        out.append(f"<caption>{html.escape(caption)}</caption>")
    heads = "".join(
        f'<th colspan="3">{html.escape(COLUMN_TITLE.get(c, c))}</th>' for c in columns
    )
    out.append(f"<thead><tr><th></th>{heads}</tr></thead>")
    for block in pv.BLOCKS:
        out.append(f'<tbody><tr class="block"><th>{html.escape(pv.BLOCK_TITLE[block])}</th>')
        out.append(f"{bw_heads}</tr>")
        for amp in pv.AMPLITUDES_MM:
            tds = "".join(
                f"<td>{grid[(block, amp, c, bw)].to_html()}</td>"
                for c in columns
                for bw in pv.BANDWIDTHS_HZ
            )
            out.append(f"<tr><th>{amp:g} mm</th>{tds}</tr>")
        out.append("</tbody>")
    out.append("</table>")
    return "\n".join(out)


def table_tex(cells: pd.DataFrame, caption: str = "") -> str:
    """The table as a LaTeX ``tabular`` (in a ``table`` float), bold as ``\\textbf``."""
    grid = _cell_grid(cells)
    columns = _columns_of(cells)
    bw_heads = " & ".join(f"{bw:g}Hz" for _ in columns for bw in pv.BANDWIDTHS_HZ)
    lines = [
        r"\begin{table}[h]",
        r"\centering",
        r"\begin{tabular}{l" + "|rrr" * len(columns) + "}",
        r"\hline",
        " & " + " & ".join(
            rf"\multicolumn{{3}}{{c}}{{{COLUMN_TITLE.get(c, c)}}}" for c in columns
        ) + r" \\",
    ]  # fmt: skip
    for block in pv.BLOCKS:
        lines += [r"\hline", f"{TEX_BLOCK_TITLE[block]} & {bw_heads} \\\\", r"\hline"]
        for amp in pv.AMPLITUDES_MM:
            tds = " & ".join(
                grid[(block, amp, c, bw)].to_tex() for c in columns for bw in pv.BANDWIDTHS_HZ
            )
            lines.append(f"{amp:g} mm & {tds} \\\\")
    lines += [r"\hline", r"\end{tabular}"]
    if caption:
        tex_caption = caption.replace("\u00b1", r"$\pm$")
        lines.append(rf"\caption{{{tex_caption}}}")
    lines += [r"\end{table}", ""]
    return "\n".join(lines)


def table_caption(tendon: str, n_seeds: int | None = None) -> str:
    """A short caption naming the table and its tendon (and, for a seed ensemble of
    ``n_seeds`` > 1 waveform draws, what the ± is)."""
    text = (
        f"Table {pv.TABLE_NUMBER[tendon]} ({tendon} tendon): means over the forces of K/F, "
        "beta/F, VAF and the coherence-squared > 0.67 band; bold = worse than Kirsch et al."
    )
    if n_seeds is not None and n_seeds > 1:
        text += (
            f" Model cells A-C: mean over {n_seeds} waveform seeds and the forces \u00b1 SD "
            "over the seeds of the per-seed cell (the band: the pooled mean)."
        )
    return text


def paper_comparison(summary: pd.DataFrame) -> pd.DataFrame:
    """Every model cell of the paper's Tables 4 and 5 beside ours.

    Parameters
    ----------
    summary : pandas.DataFrame
        ``summary.csv`` rows.

    Returns
    -------
    pandas.DataFrame
        One row per (table, block, model in {vexat, hill}, amplitude, bandwidth) with
        ``paper_text, paper_value, ours_text, ours_value, abs_diff, rel_diff, tolerance,
        within_tolerance``. Blocks A/B: within if ``rel_diff <= tol`` (VEXAT 10 %, Hill 20 %)
        or our cell prints as the paper's; C: ``abs_diff <= tol`` points (VEXAT 5, Hill 8);
        D: the printed band equals the paper's. Missing values are never within tolerance.
    """
    paper = pv.paper_cells()
    paper = paper[paper["model"] != "kirsch"]
    ours = pd.concat([table_cells(summary, t) for t in pv.TENDONS], ignore_index=True)
    ours = ours.set_index(["tendon", "block", "column", "amplitude_mm", "bandwidth_hz"])
    rows = []
    for r in paper.itertuples(index=False):
        mine = ours.loc[(r.tendon, r.block, r.model, r.amplitude_mm, r.bandwidth_hz)]
        kind, tol = TOLERANCE[r.model][r.block]
        ours_value = float(mine["value"])
        abs_diff = abs(ours_value - r.paper_value)
        rel_diff = abs_diff / abs(r.paper_value) if r.paper_value else math.nan
        if kind == "equal":
            within = mine["text"] == r.paper_text
            label = "equal as printed"
        elif kind == "abs":
            within = bool(abs_diff <= tol)
            label = f"abs <= {tol:g}"
        else:
            within = bool(rel_diff <= tol) or (
                math.isfinite(ours_value) and mine["text"] == r.paper_text
            )
            label = f"rel <= {tol:g}"
        rows.append(
            {
                "table": r.table, "tendon": r.tendon, "block": r.block, "model": r.model,
                "amplitude_mm": r.amplitude_mm, "bandwidth_hz": r.bandwidth_hz,
                "paper_text": r.paper_text, "paper_value": r.paper_value,
                "ours_text": mine["text"], "ours_value": ours_value,
                "abs_diff": abs_diff, "rel_diff": rel_diff, "tolerance": label,
                "within_tolerance": bool(within),
            }
        )  # fmt: skip
    return pd.DataFrame(rows)


def standalone_html(title: str, body: str) -> str:
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title>"
        "<style>table{border-collapse:collapse}td,th{padding:2px 6px;text-align:right}"
        "tr.block th{text-align:left;border-top:1px solid #444}</style></head>\n"
        f"<body>\n{body}\n</body></html>\n"
    )


def write_paper_tables(
    summary: pd.DataFrame,
    out_dir: str | os.PathLike[str],
    spread: pd.DataFrame | None = None,
) -> list[Path]:
    """Write Tables 4 and 5 (CSV, HTML, TeX) and ``paper_comparison.csv`` into ``out_dir``.

    Parameters
    ----------
    summary : pandas.DataFrame
        ``summary.csv`` rows (see :func:`reports.summarise`).
    out_dir : path-like
        Created if needed.
    spread : pandas.DataFrame, optional
        A seed ensemble's ``ensemble_summary.csv``: the tables print mean ± SD
        (:func:`table_cells`). ``paper_comparison.csv`` compares the means either way.

    Returns
    -------
    list of Path
        ``table4_elastic_tendon.{csv,html,tex}``, ``table5_rigid_tendon.{csv,html,tex}``,
        ``paper_comparison.csv``. The CSVs are long form (one row per cell, with the printed
        ``text`` and ``bold`` flag).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    n_seeds = int(spread["n_seeds"].max()) if spread is not None and len(spread) else None
    for tendon in pv.TENDONS:
        cells = table_cells(summary, tendon, spread)
        stem = TABLE_STEM[tendon]
        caption = table_caption(tendon, n_seeds)
        written.append(atomic_write_csv(out / f"{stem}.csv", cells.drop(columns="cell")))
        written.append(
            atomic_write_text(
                out / f"{stem}.html", standalone_html(caption, table_html(cells, caption))
            )
        )
        written.append(atomic_write_text(out / f"{stem}.tex", table_tex(cells, caption)))
    written.append(atomic_write_csv(out / "paper_comparison.csv", paper_comparison(summary)))
    return written
