"""The paper's Tables 4/5 cells against a seed ensemble's spread, before and after issue 24.

Usage::

    python benchmarks/paper_ensemble_agreement.py [ENSEMBLE_SUMMARY.csv]

(default: ``docs/kirsch1994_seeds0-19_ensemble_summary.csv``, the committed 20-seed run of
``vexatlab study kirsch1994 --seeds 0:19``). Prints the old count of ``within_ensemble_95``
(the printed paper value inside our 2.5-97.5 % range, every cell without a number counted as
outside), the new one (:func:`reports.ensemble.paper_verdict`: the range widened by half a
unit of the paper's last printed digit; cells without a number not comparable) per block, and
the cells that remain outside. Reads only the ensemble's quantiles, so it needs no trials.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "docs" / "kirsch1994_seeds0-19_ensemble_summary.csv"


def main(argv: list[str]) -> None:
    from reports import ensemble as ens
    from reports import paper_values as pv

    spread = pd.read_csv(argv[0] if argv else DEFAULT)
    spread = spread.set_index(["tendon", "model", "amplitude_mm", "bandwidth_hz", "block"])
    paper = pv.paper_cells()
    rows = []
    for r in paper[paper["model"] != "kirsch"].itertuples(index=False):
        key = (r.tendon, r.model, r.amplitude_mm, r.bandwidth_hz, r.block)
        lo, hi = spread.loc[key, ["q025", "q975"]] if key in spread.index else (np.nan, np.nan)
        old = bool(np.isfinite(r.paper_value) and lo <= r.paper_value <= hi)
        verdict, half, lo_w, hi_w = ens.paper_verdict(r.paper_text if r.block != "D" else "",
                                                      float(lo), float(hi))  # fmt: skip
        rows.append(r._asdict() | {
            "ensemble_q025": lo, "ensemble_q975": hi, "old_within": old,
            "ensemble_verdict": verdict, "paper_half_unit": half,
            "ensemble_lo_widened": lo_w, "ensemble_hi_widened": hi_w,
        })  # fmt: skip
    cells = pd.DataFrame(rows)
    print(f"before: within_ensemble_95 {int(cells['old_within'].sum())} of {len(cells)} cells")
    by_block = ens.agreement_by_block(cells)
    total = by_block.iloc[-1]
    print(f"after: {total['n_inside']} inside of {total['n_comparable']} comparable "
          f"({total['n_not_comparable']} not comparable)\n")  # fmt: skip
    print(by_block.to_string(index=False))
    outside = cells[cells["ensemble_verdict"] == ens.OUTSIDE]
    print(f"\n{len(outside)} cells outside:")
    columns = ["table", "tendon", "block", "model", "amplitude_mm", "bandwidth_hz", "paper_text",
               "ensemble_lo_widened", "ensemble_hi_widened"]  # fmt: skip
    print(outside[columns].to_string(index=False, float_format=lambda v: f"{v:.5g}"))


if __name__ == "__main__":
    main(sys.argv[1:])
