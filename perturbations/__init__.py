"""Stochastic length-perturbation waveforms (Kirsch, Boskov & Rymer 1994 protocol).

Small pure functions in the style of :mod:`scipy.signal`:

- :func:`reference_waveforms` -- the nine Kirsch waveforms as built by the reference code of
  Millard, Franklin & Herzog (eLife 2023), or the paper-text variant;
- :func:`base_vector`, :func:`butterworth_lowpass`, :func:`shape_waveform`, :func:`time_grid`
  -- the steps, usable on their own;
- :func:`spectral_derivative` -- FFT derivative (correct, or the reference's shifted form);
- :func:`amplitude_spectrum` -- single-sided amplitude spectrum (Fig. 5B);
- :func:`plot_waveforms` -- Fig. 5 style figure.

References
----------
Kirsch RF, Boskov D, Rymer WZ (1994). Muscle stiffness during transient and continuous
movements of cat muscle: perturbation characteristics and physiological relevance. IEEE
Trans Biomed Eng 41(8):758-770.
Millard M, Franklin DW, Herzog W (2023). A three filament mechanistic model of musculotendon
force and impedance. eLife 12:RP88344.
"""

from perturbations.derivative import spectral_derivative
from perturbations.errors import PerturbationInputError
from perturbations.plot import plot_waveforms
from perturbations.spectra import amplitude_spectrum, minus_3db_frequency
from perturbations.waveforms import (
    Waveform,
    WaveformSet,
    base_vector,
    butterworth_lowpass,
    reference_waveforms,
    shape_waveform,
    time_grid,
)

__all__ = [
    "PerturbationInputError",
    "Waveform",
    "WaveformSet",
    "amplitude_spectrum",
    "base_vector",
    "butterworth_lowpass",
    "minus_3db_frequency",
    "plot_waveforms",
    "reference_waveforms",
    "shape_waveform",
    "spectral_derivative",
    "time_grid",
]
