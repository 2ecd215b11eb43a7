"""The label of a study's comparisons with the cat soleus data when its muscle is another.

The Kirsch et al. (1994) values and the paper's Tables 4/5 are cat soleus numbers. A study run
on another muscle (``--params`` with another maximum isometric force or optimal fibre length)
still lays its cells beside them; the tables that do so then carry the note (the study
manifest's :data:`MUSCLE_NOTE_KEY`, written by the study) in a last ``reference_note`` column,
and the report prints it above the ranking.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from reports._io import atomic_write_text

#: The study manifest's key of the note (absent when every model's muscle is the cat soleus).
MUSCLE_NOTE_KEY = "muscle_note"
#: The column the labelled tables end with.
NOTE_COLUMN = "reference_note"
#: The CSV tables whose cells are laid beside the cat soleus data or the paper's numbers.
LABELLED_TABLES = (
    "ranking.csv",
    "paper_comparison.csv",
    "table4_elastic_tendon.csv",
    "table5_rigid_tendon.csv",
    "comparison_tables.csv",
    # a seed ensemble's: each model cell's spread, and the paper's values placed in it
    "ensemble_summary.csv",
    "paper_ensemble_by_block.csv",
    "paper_ensemble_outside.csv",
)


def label_tables(files: Iterable[Path], note: str) -> None:
    """Append the column :data:`NOTE_COLUMN` = ``note`` to each of :data:`LABELLED_TABLES`
    among ``files`` (nothing when ``note`` is empty: the cat soleus's own tables are left
    byte for byte as they are)."""
    if not note:
        return
    for path in (Path(f) for f in files):
        if path.name not in LABELLED_TABLES or not path.is_file():
            continue
        table = pd.read_csv(path, dtype=str, keep_default_na=False)
        table[NOTE_COLUMN] = note
        atomic_write_text(path, table.to_csv(index=False, lineterminator="\n"))
