"""Stochastic length-perturbation waveforms of the Kirsch, Boskov & Rymer (1994) protocol.

By default the waveforms are built exactly as the reference implementation of Millard,
Franklin & Herzog (eLife 2023, RP88344; ``simulation/getPerturbationWaveforms.m``) builds them
(spec kirsch1994 §1):

1. one standard-normal vector of ``N = 2048`` samples (seeded numpy generator),
2. demeaned over MATLAB samples ``P .. N - P`` (1-based, inclusive; ``P = 200``),
3. ``P`` leading and ``P + 1`` trailing samples set to zero,
4. filtered forward (causal, zero initial state) by a 2nd-order Butterworth low-pass with
   ``wn = bw / (fs / 2)`` (``scipy.signal.butter`` + ``scipy.signal.lfilter``),
5. scaled so that the **signed** maximum equals the amplitude ``A``.

One base vector feeds all nine waveforms (0.4/0.8/1.6 mm x 15/35/90 Hz), so waveforms of the
same bandwidth differ only by a scale factor.

The paper text (§3.1) describes "random numbers with a range of [-1, 1]" and "scaling the
range to the desired limit"; these are available as ``noise="uniform"`` and
``scaling="range"`` (both set by ``variant="paper"``).

MATLAB's own ``randn`` stream (``rng(0, 'twister')``, Mersenne twister + ziggurat) cannot be
reproduced with numpy, so the published waveform itself is not reproduced bit for bit: only
the construction is. The reference's first values after ``rng(0,'twister')`` are
0.5377, 1.8339, -2.2588, ...; numpy's ``default_rng(0)`` gives different numbers.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy import signal

from perturbations.derivative import DERIVATIVE_VARIANTS, DerivativeVariant, spectral_derivative
from perturbations.errors import PerturbationInputError

Variant = Literal["reference", "paper"]
Noise = Literal["normal", "uniform"]
Scaling = Literal["signed-max", "range"]
TimeGrid = Literal["reference", "uniform"]

VARIANTS: tuple[str, ...] = ("reference", "paper")
NOISES: tuple[str, ...] = ("normal", "uniform")
SCALINGS: tuple[str, ...] = ("signed-max", "range")
TIME_GRIDS: tuple[str, ...] = ("reference", "uniform")

#: Defaults of the reference implementation (``main_KirschBoskovRymer1994.m`` L103-111).
DEFAULT_FS_HZ = 333.0
DEFAULT_N_SAMPLES = 2048
DEFAULT_PADDING = 200
DEFAULT_AMPLITUDES_MM: tuple[float, ...] = (0.4, 0.8, 1.6)
DEFAULT_BANDWIDTHS_HZ: tuple[float, ...] = (15.0, 35.0, 90.0)
FILTER_ORDER = 2


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise PerturbationInputError(
            f"{name}: got {value!r}, allowed values are {', '.join(allowed)}"
        )
    return value


def _check_fs(fs_hz: float) -> float:
    try:
        fs = float(fs_hz)
    except (TypeError, ValueError):
        raise PerturbationInputError(f"fs_hz: got {fs_hz!r}, must be a number > 0") from None
    if not (np.isfinite(fs) and fs > 0):
        raise PerturbationInputError(f"fs_hz: got {fs_hz!r}, must be a finite number > 0")
    return fs


def _check_samples(n_samples: int, padding: int) -> tuple[int, int]:
    if isinstance(n_samples, bool) or int(n_samples) != n_samples:
        raise PerturbationInputError(f"n_samples: got {n_samples!r}, must be an integer")
    if isinstance(padding, bool) or int(padding) != padding:
        raise PerturbationInputError(f"padding: got {padding!r}, must be an integer")
    n, p = int(n_samples), int(padding)
    if p < 0:
        raise PerturbationInputError(f"padding: got {p}, must be >= 0")
    if n < 2 * p + 3:
        raise PerturbationInputError(
            f"n_samples: got {n}, must be >= 2*padding + 3 = {2 * p + 3} "
            f"(padding {p} leading and {p + 1} trailing zeros plus at least 2 random samples)"
        )
    return n, p


def time_grid(
    n_samples: int = DEFAULT_N_SAMPLES,
    fs_hz: float = DEFAULT_FS_HZ,
    grid: TimeGrid = "reference",
) -> NDArray[np.float64]:
    """Sample times of a waveform, in s.

    Parameters
    ----------
    n_samples : int, default 2048
        Number of samples ``N`` (>= 2).
    fs_hz : float, default 333.0
        Nominal sample rate in Hz (> 0).
    grid : {"reference", "uniform"}, default "reference"
        ``"reference"``: ``t_i = i (N / fs) / (N - 1)``, i.e. the record spans ``N / fs``
        exactly and the step is ``3.00447 ms`` instead of ``1 / 333 s = 3.00300 ms`` (the
        reference quirk, spec kirsch1994 §1.1). ``"uniform"``: ``t_i = i / fs``.

    Returns
    -------
    ndarray, shape (N,)
    """
    fs = _check_fs(fs_hz)
    _choice("time_grid", grid, TIME_GRIDS)
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 2:
        raise PerturbationInputError(f"n_samples: got {n_samples!r}, must be an integer >= 2")
    n = int(n_samples)
    i = np.arange(n, dtype=float)
    if grid == "reference":
        return i * ((n / fs) / (n - 1))
    return i / fs


def base_vector(
    seed: int = 0,
    n_samples: int = DEFAULT_N_SAMPLES,
    padding: int = DEFAULT_PADDING,
    noise: Noise = "normal",
) -> NDArray[np.float64]:
    """The random base vector ``xo`` shared by all waveforms (dimensionless).

    Parameters
    ----------
    seed : int, default 0
        Seed of ``numpy.random.default_rng`` (>= 0).
    n_samples : int, default 2048
        Number of samples ``N``.
    padding : int, default 200
        ``P``: samples ``0 .. P-1`` and ``N-P-1 .. N-1`` (0-based) are zero, i.e. ``P``
        leading and ``P + 1`` trailing zeros, as MATLAB's ``xo(1:P) = 0; xo(N-P:N) = 0``.
    noise : {"normal", "uniform"}, default "normal"
        ``"normal"``: ``rng.standard_normal(N)`` (the reference's ``randn``);
        ``"uniform"``: ``rng.uniform(-1, 1, N)`` (the paper text).

    Returns
    -------
    ndarray, shape (N,)
        Demeaned over 0-based samples ``P-1 .. N-P-1`` (MATLAB ``xo(P:N-P)``), **then**
        zero-padded, so the mean of the non-zero samples is not exactly 0 (spec §1.2).
    """
    n, p = _check_samples(n_samples, padding)
    _choice("noise", noise, NOISES)
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise PerturbationInputError(f"seed: got {seed!r}, must be an integer >= 0")
    rng = np.random.default_rng(int(seed))
    xo = rng.standard_normal(n) if noise == "normal" else rng.uniform(-1.0, 1.0, n)
    if p == 0:
        xo -= xo.mean()
        return xo
    interior = slice(p - 1, n - p)
    xo[interior] -= xo[interior].mean()
    xo[:p] = 0.0
    xo[n - p - 1 :] = 0.0
    return xo


def butterworth_lowpass(
    bandwidth_hz: float, fs_hz: float = DEFAULT_FS_HZ, order: int = FILTER_ORDER
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Digital Butterworth low-pass coefficients ``(b, a)`` as MATLAB ``butter(order, wn)``.

    Parameters
    ----------
    bandwidth_hz : float
        Cut-off (-3 dB) frequency in Hz, ``0 < bandwidth_hz < fs_hz / 2``.
    fs_hz : float, default 333.0
        Sample rate in Hz.
    order : int, default 2
        Filter order.

    Returns
    -------
    b, a : ndarray
        ``scipy.signal.butter(order, bandwidth_hz / (fs_hz / 2))`` (bilinear, prewarped).
        For 15/35/90 Hz at 333 Hz: ``b = [0.0166123, 0.0332245, 0.0166123]``,
        ``a = [1, -1.6037408, 0.6701898]`` etc. (spec kirsch1994 §1.3).
    """
    fs = _check_fs(fs_hz)
    bw = float(bandwidth_hz)
    if not (np.isfinite(bw) and 0.0 < bw < fs / 2.0):
        raise PerturbationInputError(
            f"bandwidth_hz: got {bandwidth_hz!r}, must be in (0, fs/2) = (0, {fs / 2:g}) Hz"
        )
    b, a = signal.butter(order, bw / (0.5 * fs), btype="low")
    return np.asarray(b, dtype=float), np.asarray(a, dtype=float)


def shape_waveform(
    xo: NDArray[np.float64],
    amplitude_mm: float,
    bandwidth_hz: float,
    fs_hz: float = DEFAULT_FS_HZ,
    scaling: Scaling = "signed-max",
) -> NDArray[np.float64]:
    """Filter a base vector forward and scale it; returns the length change in m.

    Parameters
    ----------
    xo : ndarray, shape (N,)
        Base vector (see :func:`base_vector`).
    amplitude_mm : float
        Amplitude ``A`` in mm (> 0).
    bandwidth_hz : float
        Butterworth cut-off in Hz.
    fs_hz : float, default 333.0
        Sample rate in Hz.
    scaling : {"signed-max", "range"}, default "signed-max"
        ``"signed-max"``: ``x <- x (A / 1000) / max(x)`` (reference; the most negative
        excursion may exceed ``-A``). ``"range"``: ``x <- x (A / 1000) / max|x|``, so that
        ``x`` lies in ``[-A, A]`` (paper text: "scaling the range to the desired limit").
    """
    amp = float(amplitude_mm)
    if not (np.isfinite(amp) and amp > 0):
        raise PerturbationInputError(f"amplitude_mm: got {amplitude_mm!r}, must be > 0 mm")
    _choice("scaling", scaling, SCALINGS)
    b, a = butterworth_lowpass(bandwidth_hz, fs_hz)
    x = signal.lfilter(b, a, np.asarray(xo, dtype=float))
    peak = np.max(x) if scaling == "signed-max" else np.max(np.abs(x))
    if not peak > 0:
        raise PerturbationInputError(
            "xo: the filtered base vector has no positive maximum; cannot scale to amplitude_mm"
        )
    return x * ((amp / 1000.0) / peak)


@dataclass(frozen=True)
class Waveform:
    """One perturbation waveform.

    Attributes
    ----------
    amplitude_mm : float
        Amplitude ``A`` in mm (signed maximum, or max |x| with ``scaling="range"``).
    bandwidth_hz : float
        Butterworth cut-off in Hz.
    length_m : ndarray
        Length change ``x(t)`` in m.
    velocity_m_per_s : ndarray
        Spectral derivative ``x'(t)`` in m/s.
    """

    amplitude_mm: float
    bandwidth_hz: float
    length_m: NDArray[np.float64] = field(repr=False)
    velocity_m_per_s: NDArray[np.float64] = field(repr=False)

    @property
    def label(self) -> str:
        """Column stem, e.g. ``"1.6mm_90hz"``."""
        return f"{self.amplitude_mm:g}mm_{self.bandwidth_hz:g}hz"


@dataclass(frozen=True)
class WaveformSet:
    """All waveforms built from one base vector, on one time grid.

    Attributes
    ----------
    time_s : ndarray, shape (N,)
        Sample times in s.
    waveforms : list of Waveform
        In the reference order: amplitude outer, bandwidth inner.
    fs_hz : float
        Nominal sample rate in Hz.
    settings : dict
        Every option used (seed, variant, noise, scaling, time grid, derivative, ...).
    base : ndarray, shape (N,)
        The shared random base vector.
    """

    time_s: NDArray[np.float64] = field(repr=False)
    waveforms: list[Waveform]
    fs_hz: float
    settings: dict[str, Any]
    base: NDArray[np.float64] = field(repr=False, default_factory=lambda: np.empty(0))

    def get(self, amplitude_mm: float, bandwidth_hz: float) -> Waveform:
        """The waveform with this amplitude (mm) and bandwidth (Hz); ``KeyError`` if absent."""
        for w in self.waveforms:
            if np.isclose(w.amplitude_mm, amplitude_mm) and np.isclose(
                w.bandwidth_hz, bandwidth_hz
            ):
                return w
        available = ", ".join(w.label for w in self.waveforms)
        raise KeyError(
            f"no waveform with amplitude_mm={amplitude_mm!r}, bandwidth_hz={bandwidth_hz!r}; "
            f"available: {available}"
        )

    def to_dataframe(self) -> pd.DataFrame:
        """Columns ``time_s``, then ``length_<A>mm_<bw>hz_m`` and
        ``velocity_<A>mm_<bw>hz_m_per_s`` for each waveform (the ``waveforms.csv`` layout)."""
        cols: dict[str, NDArray[np.float64]] = {"time_s": self.time_s}
        for w in self.waveforms:
            cols[f"length_{w.label}_m"] = w.length_m
            cols[f"velocity_{w.label}_m_per_s"] = w.velocity_m_per_s
        return pd.DataFrame(cols)


def _versions() -> dict[str, str]:
    out = {"numpy": np.__version__}
    for pkg in ("scipy", "vexatlab"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover
            out[pkg] = "unknown"
    return out


def reference_waveforms(
    seed: int = 0,
    fs_hz: float = DEFAULT_FS_HZ,
    n_samples: int = DEFAULT_N_SAMPLES,
    padding: int = DEFAULT_PADDING,
    amplitudes_mm: tuple[float, ...] | list[float] = DEFAULT_AMPLITUDES_MM,
    bandwidths_hz: tuple[float, ...] | list[float] = DEFAULT_BANDWIDTHS_HZ,
    variant: Variant = "reference",
    *,
    noise: Noise | None = None,
    scaling: Scaling | None = None,
    time_grid_kind: TimeGrid = "reference",
    derivative: DerivativeVariant = "correct",
) -> WaveformSet:
    """The Kirsch-protocol stochastic perturbation waveforms (spec kirsch1994 §1).

    Parameters
    ----------
    seed : int, default 0
        Seed of ``numpy.random.default_rng`` for the single base vector (>= 0). MATLAB's
        ``rng(0, 'twister')`` + ``randn`` stream cannot be reproduced by numpy.
    fs_hz : float, default 333.0
        Nominal sample rate in Hz (used by the filter design and the derivative).
    n_samples : int, default 2048
        Samples per waveform ``N``.
    padding : int, default 200
        ``P`` leading and ``P + 1`` trailing zero samples.
    amplitudes_mm : sequence of float, default (0.4, 0.8, 1.6)
        Amplitudes in mm (> 0).
    bandwidths_hz : sequence of float, default (15, 35, 90)
        Butterworth cut-offs in Hz, in ``(0, fs/2)``.
    variant : {"reference", "paper"}, default "reference"
        ``"reference"``: standard-normal numbers, signed-max scaling (the reference code).
        ``"paper"``: uniform [-1, 1] numbers and range scaling (the paper text, §3.1).
    noise : {"normal", "uniform"}, optional
        Overrides the random-number distribution implied by ``variant``.
    scaling : {"signed-max", "range"}, optional
        Overrides the amplitude scaling implied by ``variant``.
    time_grid_kind : {"reference", "uniform"}, default "reference"
        Time grid; ``"reference"`` reproduces the ``(N / fs) / (N - 1)`` step quirk.
    derivative : {"correct", "reference"}, default "correct"
        Variant of :func:`perturbations.spectral_derivative` used for the velocities;
        ``"reference"`` reproduces the reference's one-bin frequency shift.

    Returns
    -------
    WaveformSet
        Waveforms in the reference order (amplitude outer, bandwidth inner).

    Examples
    --------
    >>> ws = reference_waveforms()
    >>> w = ws.get(1.6, 90)
    >>> float(w.length_m[:200].max()), round(float(w.length_m.max()) * 1000, 12)
    (0.0, 1.6)
    """
    _choice("variant", variant, VARIANTS)
    noise = noise if noise is not None else ("normal" if variant == "reference" else "uniform")
    scaling = (
        scaling if scaling is not None else ("signed-max" if variant == "reference" else "range")
    )
    _choice("noise", noise, NOISES)
    _choice("scaling", scaling, SCALINGS)
    _choice("derivative", derivative, DERIVATIVE_VARIANTS)
    fs = _check_fs(fs_hz)
    n, p = _check_samples(n_samples, padding)
    amps = [float(a) for a in amplitudes_mm]
    bws = [float(b) for b in bandwidths_hz]
    if not amps:
        raise PerturbationInputError("amplitudes_mm: empty; give at least one amplitude > 0 mm")
    if not bws:
        raise PerturbationInputError("bandwidths_hz: empty; give at least one bandwidth in Hz")
    for a in amps:
        if not (np.isfinite(a) and a > 0):
            raise PerturbationInputError(f"amplitudes_mm: got {a!r}, each must be > 0 mm")
    for b in bws:
        if not (np.isfinite(b) and 0 < b < fs / 2):
            raise PerturbationInputError(
                f"bandwidths_hz: got {b!r}, each must be in (0, fs/2) = (0, {fs / 2:g}) Hz"
            )
    xo = base_vector(seed, n, p, noise)
    t = time_grid(n, fs, time_grid_kind)
    waves = []
    for a in amps:
        for b in bws:
            x = shape_waveform(xo, a, b, fs, scaling)
            v = spectral_derivative(x, fs, derivative)
            waves.append(Waveform(a, b, x, v))
    settings: dict[str, Any] = {
        "seed": int(seed),
        "generator": "numpy.random.default_rng",
        "fs_hz": fs,
        "n_samples": n,
        "padding": p,
        "leading_zeros": p,
        "trailing_zeros": p + 1 if p > 0 else 0,
        "amplitudes_mm": amps,
        "bandwidths_hz": bws,
        "variant": variant,
        "noise": noise,
        "scaling": scaling,
        "time_grid": time_grid_kind,
        "derivative": derivative,
        "filter": f"scipy.signal.butter({FILTER_ORDER}, bw/(fs/2)) + lfilter (forward, causal)",
        "versions": _versions(),
    }
    return WaveformSet(time_s=t, waveforms=waves, fs_hz=fs, settings=settings, base=xo)
