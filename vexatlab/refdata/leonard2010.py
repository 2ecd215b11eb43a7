"""Readers of the Leonard, Joumaa & Herzog (2010) Fig. 2 data (``leonard2010/``, Format A).

Every reader takes the reference-data folder (``root``; default: the bundled data).

References
----------
Leonard TR, Joumaa V, Herzog W (2010). An activatable molecular spring reduces muscle tearing
during extreme stretching. J Biomech 43:3063-3066.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vexatlab.refdata.errors import ReferenceDataError
from vexatlab.refdata.formats import read_format_a
from vexatlab.refdata.locate import reference_data_root, reference_file

__all__ = [
    "FOLDER",
    "FailurePoint",
    "INSET",
    "MAIN",
    "OPTIMAL_SARCOMERE_LENGTH_UM",
    "REFERENCE_STRESS_KPA",
    "ljh2010_envelopes",
    "ljh2010_failure_points",
]

FOLDER = "leonard2010"
MAIN = "fig_LeonardJoumaaHerzog2010_Fig2_Main.csv"
INSET = "fig_LeonardJoumaaHerzog2010_Fig2_Inset.csv"
#: Normalisation used by Millard et al. (2023) for the Leonard et al. (2010) data.
OPTIMAL_SARCOMERE_LENGTH_UM = 2.2
REFERENCE_STRESS_KPA = 200.0


@dataclass(frozen=True)
class FailurePoint:
    """Mean ± SD of a failure point, normalised (ℓ/ℓ_o, f/f_o)."""

    length_norm: float
    length_sd_norm: float
    force_norm: float
    force_sd_norm: float


def ljh2010_failure_points(
    root: str | os.PathLike[str] | None = None,
) -> dict[str, FailurePoint]:
    """Active and passive failure points of Leonard et al. (2010) Fig. 2 (main panel).

    The bar ends are digitised; the mean is their midpoint, the SD half their distance.
    Lengths are divided by 2.2 µm, stresses by 200 kPa (Millard et al. 2023).

    Parameters
    ----------
    root : path-like, optional
        Reference-data folder (default: the bundled data).

    Returns
    -------
    dict
        ``{"active": FailurePoint, "passive": FailurePoint}``.
    """
    path = reference_file(reference_data_root(root), f"{FOLDER}/{MAIN}")
    blocks = read_format_a(path)
    need = ("Curve1", "Curve2", "Curve3", "Curve4")
    if any(k not in blocks or blocks[k].shape[0] != 2 for k in need):
        raise ReferenceDataError(f"{path}: expected blocks {need} of 2 points each")
    sl, st = OPTIMAL_SARCOMERE_LENGTH_UM, REFERENCE_STRESS_KPA
    out = {}
    for role, horiz, vert in (("active", "Curve1", "Curve2"), ("passive", "Curve3", "Curve4")):
        h, v = blocks[horiz], blocks[vert]
        out[role] = FailurePoint(
            length_norm=float(h[:, 0].mean()) / sl,
            length_sd_norm=float(abs(h[1, 0] - h[0, 0]) / 2.0) / sl,
            force_norm=float(v[:, 1].mean()) / st,
            force_sd_norm=float(abs(v[1, 1] - v[0, 1]) / 2.0) / st,
        )
    return out


def ljh2010_envelopes(
    root: str | os.PathLike[str] | None = None,
) -> dict[str, NDArray[np.float64]]:
    """The ±SD envelopes of the inset (normalised length, force), sorted by length.

    Parameters
    ----------
    root : path-like, optional
        Reference-data folder (default: the bundled data).

    Returns
    -------
    dict
        ``active_lower``, ``active_upper``, ``passive_lower``, ``passive_upper`` ->
        arrays of shape (n, 2).
    """
    path = reference_file(reference_data_root(root), f"{FOLDER}/{INSET}")
    blocks = read_format_a(path)
    names = {
        "Curve1": "active_lower",
        "Curve2": "active_upper",
        "Curve3": "passive_lower",
        "Curve4": "passive_upper",
    }
    out = {}
    for key, name in names.items():
        if key not in blocks:
            raise ReferenceDataError(f"{path}: missing series {key}")
        pts = blocks[key][np.argsort(blocks[key][:, 0], kind="stable")]
        out[name] = np.column_stack(
            [pts[:, 0] / OPTIMAL_SARCOMERE_LENGTH_UM, pts[:, 1] / REFERENCE_STRESS_KPA]
        )
    return out
