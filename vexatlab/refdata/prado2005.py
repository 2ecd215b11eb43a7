"""Reader of the Prado et al. (2005) titin isoform table (``prado2005/``, Format C).

References
----------
Prado LG, Makarenko I, Andresen C, Krüger M, Opitz CA, Linke WA (2005). Isoform diversity of
giant proteins in relation to passive and active contractile properties of rabbit skeletal
muscles. J Gen Physiol 126:461-480.
"""

from __future__ import annotations

import os
from typing import Any

from vexatlab.refdata.formats import read_format_c

__all__ = ["COLUMNS", "read_prado_2005"]

#: file column -> key of :func:`read_prado_2005`'s rows (numeric columns).
COLUMNS: dict[str, str] = {
    "massInkD": "mass_kD",
    "IgP": "igp_domains",
    "PEVK": "pevk_residues",
    "IgD": "igd_domains",
    "fraction": "fraction",
}


def read_prado_2005(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read the Prado et al. 2005 titin isoform table.

    Parameters
    ----------
    path : path-like
        ``prado2005/PradoMakarenkoAndresenKrugerOpitzLinke2005_TitinSegments.csv``.

    Returns
    -------
    list of dict
        One per isoform: ``mass_kD``, ``igp_domains``, ``pevk_residues``, ``igd_domains``,
        ``fraction`` (floats) and ``animal``, ``muscle`` (text).

    Raises
    ------
    ReferenceDataError
        If the file is missing or malformed (see :func:`~vexatlab.refdata.formats.read_format_c`).
    """
    rows = read_format_c(path, numeric=tuple(COLUMNS), required=("animal", "muscle"))
    return [
        {**{key: row[col] for col, key in COLUMNS.items()},
         "animal": row["animal"], "muscle": row["muscle"]}
        for row in rows
    ]  # fmt: skip
