"""The Kirsch et al. (1994) digitised series the study figures overlay, as plain data.

:mod:`reports` never reads input files: the caller parses the reference data (in vexatlab:
:func:`vexatlab.refdata.kirsch1994.read_kirsch1994`) and passes a :class:`KirschData`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray


@dataclass(frozen=True, eq=False)
class KirschData:
    """Kirsch et al. (1994) digitised figures, parsed.

    Attributes
    ----------
    fig3 : mapping
        Fig. 3 (1.6 mm, 5 N): ``{"gain" | "phase" | "coherence": {bandwidth_hz: (n, 2)}}``;
        x is frequency (Hz), y gain (N/mm), phase (deg) or coherence^2; sorted by frequency.
    fig12 : mapping
        Fig. 12 (0.8 mm, 35 Hz): ``{"K" | "D": {"soleus" | "mg": (n, 2)}}``; x is force (N),
        y stiffness (N/mm) or damping (N s/mm); sorted by force.
    normalised : pandas.DataFrame
        K/F (Figs. 9A+9B pooled) and B/F (Fig. 10) per waveform: columns ``amplitude_mm,
        bandwidth_hz, quantity`` (``"norm_stiffness_per_mm"`` | ``"norm_damping_s_per_mm"``),
        ``mean, min, max, n_points``.
    """

    fig3: Mapping[str, Mapping[float, NDArray[np.float64]]]
    fig12: Mapping[str, Mapping[str, NDArray[np.float64]]]
    normalised: pd.DataFrame
