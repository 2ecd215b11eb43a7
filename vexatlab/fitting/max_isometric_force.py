"""Maximum isometric force f_o^M of the cat soleus from Herzog & Leonard (2002)
(spec experiments.md (e) step 1, model.md §5.1; reference
``getFelineSoleusMusculotendonProperties``).

f_o = (max F43 − F_passive(ℓ_o,left)) / cos α(ℓ_o,left), where

* F43 is the isometric trial at 0 mm and its maximum is taken as the force at the left edge of
  the plateau, ℓ_o,left = ℓ_o (1 − L̃_B,half) (bare *half* length, as the code);
* the path length of that sample is L43 + ℓ_o,left cos α + ℓ̃^T(cos α) ℓ_s^T (the tendon at
  one normalised force, the reference's older 2019 tendon curve);
* the passive force is read from rows 2440–5454 (1-based, as in the file) of the untimed F50/L50
  tail of ``dataHerzogLeonard2002Figure6and7A.csv`` — the sample whose fibre length (tendon
  stretched by F50·cos α/max F43) is nearest ℓ_o,left.

Expected: 21.4981342564 N.

References
----------
Herzog W., Leonard T. R. (2002) J. Exp. Biol. 205:1275–1283.
Millard M., Franklin D. W., Herzog W. (2023) eLife 12:RP88344, Table 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vexatlab.fitting.passive_force_length import (
    CAT_SOLEUS_ARCHITECTURE,
    FILES,
    tendon_force_length_curve_2019,
)
from vexatlab.provenance import file_record
from vexatlab.refdata import read_format_b, reference_data_root, reference_file

__all__ = ["MaxIsometricForceFit", "PASSIVE_ROWS_1_BASED", "fit_max_isometric_force"]

#: Rows of the F50/L50 tail read as the passive record (1-based data rows, reference).
PASSIVE_ROWS_1_BASED = (2440, 5454)
EXPECTED_N = 21.4981342564


@dataclass(frozen=True)
class MaxIsometricForceFit:
    max_isometric_force_N: float
    peak_isometric_force_N: float
    passive_force_N: float
    passive_row_1_based: int
    pennation_angle_left_rad: float
    files: list[dict] = field(default_factory=list)

    def parameter_updates(self) -> dict[str, float]:
        return {"max_isometric_force_N": self.max_isometric_force_N}

    def to_dict(self) -> dict:
        return {
            "max_isometric_force_N": self.max_isometric_force_N,
            "peak_isometric_force_N": self.peak_isometric_force_N,
            "passive_force_N": self.passive_force_N,
            "passive_row_1_based": self.passive_row_1_based,
            "pennation_angle_left_rad": self.pennation_angle_left_rad,
        }


def fit_max_isometric_force(
    reference_data: str | Path | None = None, architecture: dict | None = None
) -> MaxIsometricForceFit:
    """f_o^M [N] from the 0 mm isometric trial and the passive tail record."""
    arch = dict(CAT_SOLEUS_ARCHITECTURE if architecture is None else architecture)
    root = reference_data_root(reference_data)
    path = reference_file(root, FILES["herzog_leonard_2002_fig6_7a"])
    hl = read_format_b(path, include_untimed=True)
    f43, l43, f50, l50 = hl["F43_N"], hl["L43_mm"], hl["F50_N"], hl["L50_mm"]
    lo = arch["optimal_fiber_length_m"]
    lts = arch["tendon_slack_length_m"]
    h = lo * math.sin(arch["pennation_angle_rad"])
    tendon = tendon_force_length_curve_2019(arch["tendon_strain_at_one_norm_force"])
    i_max = int(np.nanargmax(f43))
    ft_max = float(f43[i_max])
    lce_left = lo * (1.0 - arch["myosin_bare_half_length_norm"])
    cos_left = math.sqrt(lce_left**2 - h * h) / lce_left
    path0 = l43[i_max] * 1e-3 + lce_left * cos_left + tendon.x_given_y(cos_left) * lts
    r0, r1 = PASSIVE_ROWS_1_BASED
    if len(f50) < r1:
        raise ValueError(f"{path.name}: {len(f50)} rows; the passive record needs rows {r0}-{r1}")
    best_k, best_err = -1, math.inf
    for k in range(r0 - 1, r1):
        lt = tendon.x_given_y(f50[k] * cos_left / ft_max) * lts
        lat = path0 + l50[k] * 1e-3 - lt
        lce = math.hypot(lat, h)
        if abs(lce - lce_left) < abs(best_err):
            best_k, best_err = k, lce - lce_left
    fp = float(f50[best_k])
    return MaxIsometricForceFit(
        max_isometric_force_N=(ft_max - fp) / cos_left,
        peak_isometric_force_N=ft_max,
        passive_force_N=fp,
        passive_row_1_based=best_k + 1,
        pennation_angle_left_rad=math.acos(cos_left),
        files=[file_record(path, root)],
    )
