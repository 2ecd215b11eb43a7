"""Tables 4 and 5 of Millard, Franklin & Herzog (eLife 2023) as printed in the paper.

These are **facts from the paper**, typed in by hand from its text (Table 4: elastic tendon,
Table 5: rigid tendon), not results of this project. Each block is stored as the printed
strings, row by row (0.4 / 0.8 / 1.6 mm) and column by column (15 / 35 / 90 Hz), so that the
typing can be checked against the paper at a glance. An empty string is a blank cell.

Columns: ``"kirsch"`` (Kirsch et al. 1994, identical in both tables), ``"vexat"`` (the paper's
"Model" column) and ``"hill"``. Blocks: ``"A"`` norm. stiffness K/F (1/mm), ``"B"`` norm.
damping beta/F (s/mm), ``"C"`` VAF (%), ``"D"`` bandwidth (Hz) s.t. coherence^2 > 0.67.

The Kirsch VAF is printed as one merged cell "78-99%"; the reference code fills every cell with
the lower bound (78) and uses the range [78, 99] % for the Fig. 8 bar (spec kirsch1994.md §5.2).
"""

from __future__ import annotations

import math

import pandas as pd

AMPLITUDES_MM: tuple[float, ...] = (0.4, 0.8, 1.6)
BANDWIDTHS_HZ: tuple[float, ...] = (15.0, 35.0, 90.0)
TENDONS: tuple[str, ...] = ("elastic", "rigid")
TABLE_NUMBER: dict[str, int] = {"elastic": 4, "rigid": 5}
BLOCKS: tuple[str, ...] = ("A", "B", "C", "D")

#: Block -> column name of summary.csv holding the block's quantity (D: lower/upper band edge).
BLOCK_QUANTITY: dict[str, str] = {
    "A": "norm_stiffness_per_mm",
    "B": "norm_damping_s_per_mm",
    "C": "vaf_percent",
    "D": "band_hz",
}
BLOCK_TITLE: dict[str, str] = {
    "A": "A. Norm. stiffness K/F (1/mm)",
    "B": "B. Norm. damping \u03b2/F (s/mm)",
    "C": "C. VAF (%)",
    "D": "D. Bandwidth (Hz) s.t. coherence\u00b2 > 0.67",
}

KIRSCH_VAF_RANGE_PERCENT: tuple[float, float] = (78.0, 99.0)
KIRSCH_BAND_LO_HZ: float = 4.0

Block = tuple[tuple[str, str, str], ...]

KIRSCH: dict[str, Block] = {
    "A": (("0.56", "0.85", "0.87"), ("0.46", "", ""), ("0.28", "0.38", "0.50")),
    "B": (
        ("0.0118", "0.0049", "0.0038"),
        ("0.0118", "0.0049", "0.0038"),
        ("0.0118", "0.0049", "0.0038"),
    ),
    "C": (("78-99%",) * 3,) * 3,
    "D": (("4-15", "4-35", "4-90"),) * 3,
}

#: PAPER[tendon][model][block]: the model columns of Table 4 (elastic) and Table 5 (rigid).
PAPER: dict[str, dict[str, dict[str, Block]]] = {
    "elastic": {
        "vexat": {
            "A": (("0.33", "0.32", "0.28"), ("0.30", "0.30", "0.24"), ("0.22", "0.23", "0.19")),
            "B": (
                ("0.0059", "0.0044", "0.0039"),
                ("0.0060", "0.0044", "0.0039"),
                ("0.0062", "0.0045", "0.0039"),
            ),
            "C": (("64", "74", "86"), ("74", "85", "94"), ("76", "91", "97")),
            "D": (("4-15", "4-35", "4-90"),) * 3,
        },
        "hill": {
            "A": (("0.45", "1.02", "1.68"), ("0.30", "0.66", "1.37"), ("0.18", "0.36", "0.96")),
            "B": (
                ("0.0196", "0.0105", "0.0029"),
                ("0.0157", "0.0098", "0.0033"),
                ("0.0112", "0.0079", "0.0029"),
            ),
            "C": (("28", "44", "75"), ("37", "38", "68"), ("48", "35", "62")),
            "D": (("4-15", "4-35", "4-90"), ("4-15", "4-35", "7-90"), ("4-15", "4-35", "7-90")),
        },
    },
    "rigid": {
        "vexat": {
            "A": (("0.32", "0.31", "0.28"), ("0.30", "0.29", "0.25"), ("0.23", "0.23", "0.20")),
            "B": (
                ("0.0054", "0.0042", "0.0038"),
                ("0.0055", "0.0042", "0.0038"),
                ("0.0057", "0.0043", "0.0039"),
            ),
            "C": (("86", "96", "99"), ("85", "96", "99"), ("82", "95", "99")),
            "D": (("4-15", "4-35", "4-90"),) * 3,
        },
        "hill": {
            "A": (("0.05", "0.01", "0.01"), ("0.05", "0.00", "0.01"), ("0.04", "0.00", "0.02")),
            "B": (
                ("0.0217", "0.0172", "0.0125"),
                ("0.0148", "0.0111", "0.0078"),
                ("0.0094", "0.0068", "0.0046"),
            ),
            "C": (("95", "92", "88"), ("89", "86", "83"), ("85", "82", "79")),
            "D": (("4-15", "4-35", "13-90"),) * 3,
        },
    },
}


def _number(text: str) -> float:
    """The printed number, or NaN for a blank or non-numeric (band, range) cell."""
    try:
        return float(text)
    except ValueError:
        return math.nan


def paper_cells() -> pd.DataFrame:
    """Every cell of the paper's Tables 4 and 5 in long form.

    Returns
    -------
    pandas.DataFrame
        Columns ``table`` (4 | 5), ``tendon``, ``block`` (A-D), ``model``
        ("kirsch" | "vexat" | "hill"), ``amplitude_mm``, ``bandwidth_hz``, ``paper_text`` (as
        printed) and ``paper_value`` (the printed number; NaN for blocks D, the Kirsch VAF and
        blank cells). Sorted by table, block, model, amplitude, bandwidth.
    """
    rows = []
    for tendon in TENDONS:
        columns = {"kirsch": KIRSCH, **PAPER[tendon]}
        for model, blocks in columns.items():
            for block in BLOCKS:
                for i, amp in enumerate(AMPLITUDES_MM):
                    for j, bw in enumerate(BANDWIDTHS_HZ):
                        text = blocks[block][i][j]
                        rows.append(
                            {
                                "table": TABLE_NUMBER[tendon],
                                "tendon": tendon,
                                "block": block,
                                "model": model,
                                "amplitude_mm": amp,
                                "bandwidth_hz": bw,
                                "paper_text": text,
                                "paper_value": _number(text) if block != "D" else math.nan,
                            }
                        )
    df = pd.DataFrame(rows)
    return df.sort_values(
        ["table", "block", "model", "amplitude_mm", "bandwidth_hz"], kind="mergesort"
    ).reset_index(drop=True)


def kirsch_value(block: str, amplitude_mm: float, bandwidth_hz: float) -> float:
    """Kirsch et al.'s printed value for block A or B (NaN where the paper has none)."""
    i = _index(AMPLITUDES_MM, amplitude_mm)
    j = _index(BANDWIDTHS_HZ, bandwidth_hz)
    return _number(KIRSCH[block][i][j])


def _index(grid: tuple[float, ...], value: float) -> int:
    for k, g in enumerate(grid):
        if math.isclose(g, value, rel_tol=1e-9, abs_tol=1e-9):
            return k
    raise KeyError(f"{value!r} not in {grid}")
