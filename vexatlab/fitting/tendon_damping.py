"""Tendon damping coefficient U from Netti et al. (1996) (spec experiments.md (d), paper Eq. 32).

The tendon's damping is modelled as a constant multiple of its stiffness, β^T = U·k^T. U is
the least-squares ratio between the loss modulus E″ (Netti Fig. 9) and the storage modulus E′
(Fig. 5) of rabbit Achilles tendon at six static loads, each averaged over 1 and 10 Hz
(linear interpolation on the digitised points). Both moduli are normalised by the largest E′
of Fig. 7 (10 Hz series); the normalisation cancels in U. The reference solves the problem with
MATLAB ``lsqr``; the closed form U = Σk̂β̂/Σk̂² is used here.

References
----------
Netti P., D'Amore A., Ronca D., Ambrosio L., Nicolais L. (1996) Structure-mechanical properties
relationship of natural tendons and ligaments. J. Mater. Sci. Mater. Med. 7:525–530.
Millard M., Franklin D. W., Herzog W. (2023) eLife 12:RP88344, Eq. 32 and Appendix B.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vexatlab.provenance import file_record
from vexatlab.refdata import read_format_a, reference_data_root, reference_file

__all__ = ["FILES", "TendonDampingFit", "fit_tendon_damping", "plot_tendon_damping"]

#: Reference-data files used, relative to the reference-data folder.
FILES = {
    "storage_modulus_vs_frequency": "netti1996/Netti1996Figure5.csv",
    "storage_modulus_vs_load": "netti1996/Netti1996Figure7.csv",
    "loss_modulus_vs_frequency": "netti1996/Netti1996Figure9.csv",
}
#: Static loads of Figs. 5 and 9 (series labels), N.
LOADS_N = (5.0, 10.0, 20.0, 30.0, 40.0, 60.0)
#: Test frequencies averaged for each load, Hz.
FREQUENCIES_HZ = (1.0, 10.0)


@dataclass(frozen=True)
class TendonDampingFit:
    """Result of :func:`fit_tendon_damping`.

    Attributes
    ----------
    tendon_damping_linear_s : float
        U, [s] (damping per unit normalised stiffness).
    storage_modulus_norm, loss_modulus_norm : numpy.ndarray
        k̂_L and β̂_L per load (normalised by ``modulus_scale_MPa``).
    storage_modulus_MPa, loss_modulus_MPa : numpy.ndarray, shape (n_loads, n_frequencies)
        Interpolated E′ and E″ at each load and frequency, [MPa].
    relative_residual : float
        ‖U k̂ − β̂‖ / ‖β̂‖.
    """

    tendon_damping_linear_s: float
    loads_N: np.ndarray
    frequencies_Hz: np.ndarray
    storage_modulus_MPa: np.ndarray
    loss_modulus_MPa: np.ndarray
    storage_modulus_norm: np.ndarray
    loss_modulus_norm: np.ndarray
    modulus_scale_MPa: float
    relative_residual: float
    files: list[dict] = field(default_factory=list)

    def parameter_updates(self) -> dict[str, float]:
        """Fields set by this fit (names accepted by ``MuscleParameters.replace``)."""
        return {"tendon_damping_linear_s": self.tendon_damping_linear_s}

    def to_dict(self) -> dict:
        return {
            "tendon_damping_linear_s": self.tendon_damping_linear_s,
            "relative_residual": self.relative_residual,
            "modulus_scale_MPa": self.modulus_scale_MPa,
            "loads_N": self.loads_N,
            "frequencies_Hz": self.frequencies_Hz,
            "storage_modulus_MPa": self.storage_modulus_MPa,
            "loss_modulus_MPa": self.loss_modulus_MPa,
            "storage_modulus_norm": self.storage_modulus_norm,
            "loss_modulus_norm": self.loss_modulus_norm,
        }


def _interp_sorted(series: np.ndarray, x: float) -> float:
    order = np.argsort(series[:, 0], kind="stable")
    xs, ys = series[order, 0], series[order, 1]
    if not xs[0] <= x <= xs[-1]:
        raise ValueError(f"frequency {x} Hz is outside the digitised range [{xs[0]}, {xs[-1]}] Hz")
    return float(np.interp(x, xs, ys))


def _series_for_load(blocks: dict[str, np.ndarray], load_N: float, name: str) -> np.ndarray:
    for label, arr in blocks.items():
        try:
            if float(label) == load_N:
                return arr
        except ValueError:
            continue
    raise ValueError(f"{name}: no series for the static load {load_N:g} N (labels {list(blocks)})")


def fit_tendon_damping(
    reference_data: str | Path | None = None,
    loads_N: tuple[float, ...] = LOADS_N,
    frequencies_Hz: tuple[float, ...] = FREQUENCIES_HZ,
) -> TendonDampingFit:
    """Fit U = argmin Σ_L (U·k̂_L − β̂_L)² to Netti et al. 1996 Figs. 5, 7 and 9.

    Parameters
    ----------
    reference_data : path-like, optional
        Reference-data folder (default: the bundled data).
    loads_N : tuple of float
        Static loads used (series labels of Figs. 5 and 9), [N].
    frequencies_Hz : tuple of float
        Frequencies at which E′ and E″ are interpolated and averaged, [Hz].

    Returns
    -------
    TendonDampingFit
        Expected U = 0.05658 s (spec (d)); the paper rounds to 0.057.
    """
    root = reference_data_root(reference_data)
    paths = {k: reference_file(root, v) for k, v in FILES.items()}
    fig5 = read_format_a(paths["storage_modulus_vs_frequency"])
    fig7 = read_format_a(paths["storage_modulus_vs_load"])
    fig9 = read_format_a(paths["loss_modulus_vs_frequency"])
    if "10Hz" not in fig7:
        raise ValueError(f"Netti Fig. 7: series '10Hz' missing (labels {list(fig7)})")
    scale = float(np.max(fig7["10Hz"][:, 1]))
    e1 = np.array(
        [
            [_interp_sorted(_series_for_load(fig5, L, "Fig. 5"), f) for f in frequencies_Hz]
            for L in loads_N
        ]
    )
    e2 = np.array(
        [
            [_interp_sorted(_series_for_load(fig9, L, "Fig. 9"), f) for f in frequencies_Hz]
            for L in loads_N
        ]
    )
    k_hat = e1.mean(axis=1) / scale
    b_hat = e2.mean(axis=1) / scale
    u = float(np.dot(k_hat, b_hat) / np.dot(k_hat, k_hat))
    resid = float(np.linalg.norm(u * k_hat - b_hat) / np.linalg.norm(b_hat))
    return TendonDampingFit(
        tendon_damping_linear_s=u,
        loads_N=np.asarray(loads_N, dtype=float),
        frequencies_Hz=np.asarray(frequencies_Hz, dtype=float),
        storage_modulus_MPa=e1,
        loss_modulus_MPa=e2,
        storage_modulus_norm=k_hat,
        loss_modulus_norm=b_hat,
        modulus_scale_MPa=scale,
        relative_residual=resid,
        files=[file_record(p, root) for p in paths.values()],
    )


def plot_tendon_damping(fit: TendonDampingFit):
    """Figure: E″ vs E′ per load (data) and the fitted line E″ = U·E′."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    ax.plot(
        fit.storage_modulus_norm, fit.loss_modulus_norm, "o", label="Netti 1996 (mean of 1, 10 Hz)"
    )
    for L, k, b in zip(fit.loads_N, fit.storage_modulus_norm, fit.loss_modulus_norm, strict=True):
        ax.annotate(f"{L:g} N", (k, b), textcoords="offset points", xytext=(4, -10), fontsize=7)
    k = np.linspace(0.0, 1.05 * fit.storage_modulus_norm.max(), 50)
    ax.plot(
        k,
        fit.tendon_damping_linear_s * k,
        "-",
        label=f"fit U = {fit.tendon_damping_linear_s:.5f} s",
    )
    ax.set_xlabel("normalised storage modulus k̂ = E′/E′max")
    ax.set_ylabel("normalised loss modulus β̂ = E″/E′max")
    ax.set_title("Tendon damping (Netti et al. 1996)")
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig
