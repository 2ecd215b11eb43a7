"""System identification: Welch frequency responses, coherence, band selection, fits, VAF.

Small pure functions in the style of :mod:`scipy.signal`, usable on any uniformly sampled
input/output recording:

- :func:`frequency_response` -- H1 = G_yx / G_xx, coherence^2, confidence bounds
  (MATLAB ``cpsd``/``tfestimate`` parity defaults; scipy ``csd``/``welch`` underneath);
- :func:`select_band` -- coherence-based analysis band (reference or paper-text rule), by
  default ending at the input's power bandwidth (:func:`input_bandwidth`);
- :func:`fit_spring_damper` -- K + j omega B (optionally - omega^2 M) by Levenberg-Marquardt;
- :func:`fit_intervals` -- confidence intervals of K, B (M): segment jackknife corrected
  for the overlap of Welch segments;
- :func:`impulse_response` -- two-sided correlation IRF with pseudo-inverse (MDL) order
  selection and bounds (Westwick & Kearney 2003), its FRF and K/B/M fit;
- :func:`ensemble_impedance` -- time-varying K(t), B(t), VAF(t) by least squares across
  aligned realisations;
- :func:`vaf`, :func:`vaf_time`, :func:`vaf_gain`, :func:`vaf_phase` -- variance accounted for;
- :func:`analyse` -- the whole per-trial pipeline of Millard, Franklin & Herzog (2023), with
  the reference's defaults (the Kirsch study's parity path);
- :func:`analyse_recording` -- the same for a user's own recording, with defaults for real
  data (mean removed, least squares on the coherent bins, a delay estimated) and checks
  (clipping, stationarity of the input for the intervals);
- :func:`fs_from_time` -- sample rate of a uniform, increasing time vector.

References
----------
Bendat JS, Piersol AG (2010). Random Data: Analysis and Measurement Procedures, 4th ed. Wiley.
Kirsch RF, Boskov D, Rymer WZ (1994). IEEE Trans Biomed Eng 41(8):758-770.
Koopmans LH (1995). The Spectral Analysis of Time Series. Academic Press.
Millard M, Franklin DW, Herzog W (2023). eLife 12:RP88344, Appendix D.
Welch PD (1967). IEEE Trans Audio Electroacoust 15(2):70-73.
"""

from sysid._validate import fs_from_time
from sysid.band import Band, input_bandwidth, select_band
from sysid.confidence import ConfidenceBounds, frf_confidence
from sysid.ensemble import EnsembleImpedance, ensemble_impedance
from sysid.errors import SysIdInputError
from sysid.fit import ImpedanceFit, fit_spring_damper, model_response
from sysid.frf import FrequencyResponse, frequency_response, matlab_welch_defaults
from sysid.intervals import ParameterIntervals, fit_intervals
from sysid.irf import ImpulseResponse, impulse_response
from sysid.plot import plot_frf
from sysid.recording import analyse_recording
from sysid.result import Analysis, analyse
from sysid.vaf import vaf, vaf_gain, vaf_phase, vaf_time

__all__ = [
    "Analysis",
    "Band",
    "ConfidenceBounds",
    "EnsembleImpedance",
    "FrequencyResponse",
    "ImpedanceFit",
    "ImpulseResponse",
    "ParameterIntervals",
    "SysIdInputError",
    "analyse",
    "analyse_recording",
    "ensemble_impedance",
    "fit_intervals",
    "fit_spring_damper",
    "frequency_response",
    "impulse_response",
    "input_bandwidth",
    "frf_confidence",
    "fs_from_time",
    "matlab_welch_defaults",
    "model_response",
    "plot_frf",
    "select_band",
    "vaf",
    "vaf_gain",
    "vaf_phase",
    "vaf_time",
]
