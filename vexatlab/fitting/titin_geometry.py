"""Titin segment geometry from Trombitás et al. (1998) (spec experiments.md (e) step 2, App. B.3).

1. Least-squares lines y = A·SL + b through Trombitás Fig. 5: series ``a`` (Z-line → IgP/PEVK
   boundary) and ``b`` (Z-line → PEVK/IgD boundary), lengths in µm.
2. Uniform-Ig-domain adjustment (human soleus, 68 IgP / 2174 PEVK / 22 IgD): the PEVK line is
   b − a; the Ig total is [0.5, 0] − PEVK − [0, half-myosin] − [0, T12], split 68 : 22.
3. Scaling to another titin (``scaleTitinElongationFunction``): the PEVK line is scaled by
   (N_PEVK/(N_IgP+N_IgD)) / (its human value); the Ig remainder is rebuilt with the target's
   half-myosin and T12 lengths and split by the target's domain counts.
4. Normalised coefficients (Table 2 of the paper): A is dimensionless (µm per µm of sarcomere
   length), b is divided by the optimal sarcomere length.

References
----------
Trombitás K., Greaser M., French G., Granzier H. (1998) PEVK extension of human soleus muscle
titin revealed by immunolabeling with the anti-titin antibody 9D10. J. Struct. Biol.
122:188–196.
Prado L. G. et al. (2005) Isoform diversity of giant proteins in relation to passive and
active contractile properties of rabbit skeletal muscles. J. Gen. Physiol. 126:461–480.
Millard M., Franklin D. W., Herzog W. (2023) eLife 12:RP88344, Appendix B.3 and Table 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vexatlab.provenance import file_record
from vexatlab.refdata import read_format_a, reference_data_root, reference_file
from vexatlab.refdata.prado2005 import read_prado_2005

__all__ = [
    "FILES",
    "SARCOMERES",
    "TitinGeometryFit",
    "TitinSegmentLines",
    "fit_titin_geometry",
    "fit_trombitas_lines",
    "plot_titin_geometry",
    "scale_titin_lines",
    "uniform_ig_lines",
]

FILES = {
    "trombitas_fig5": "trombitas1998/Trombitas1998_Figure5.csv",
    "prado_titin_isoforms": (
        "prado2005/PradoMakarenkoAndresenKrugerOpitzLinke2005_TitinSegments.csv"
    ),
}

#: Ig domain and PEVK residue contour lengths, [µm] (25 nm, 0.38 nm).
IG_DOMAIN_CONTOUR_UM = 25.0e-3
PEVK_RESIDUE_CONTOUR_UM = 0.38e-3
#: Z-line to T12 rigid length, [µm] (Trombitás et al.; assumed the same in every animal).
T12_LENGTH_UM = 0.1
#: Human soleus titin (Trombitás et al. 1998): IgP domains, PEVK residues, IgD domains.
HUMAN_TITIN = (68.0, 2174.0, 22.0)

#: Sarcomere geometry per animal: optimal sarcomere length and half-myosin length, [µm]
#: (spec model.md §4.3, §5.1, §5.3: cat 2.425 / 0.8, rabbit 2.46 / 0.815, human 2.725 / 0.8).
SARCOMERES = {
    "human": {"optimal_sarcomere_length_um": 2.725, "half_myosin_length_um": 0.8},
    "cat": {"optimal_sarcomere_length_um": 2.425, "half_myosin_length_um": 0.8},
    "rabbit": {"optimal_sarcomere_length_um": 2.46, "half_myosin_length_um": 0.815},
}


@dataclass(frozen=True)
class TitinSegmentLines:
    """Segment length lines ℓ = A·SL + b (µm) for IgP, PEVK and free IgD."""

    igp: tuple[float, float]
    pevk: tuple[float, float]
    igd: tuple[float, float]

    def z_to_pevk_proximal(self, t12_um: float) -> tuple[float, float]:
        return (self.igp[0], self.igp[1] + t12_um)


@dataclass(frozen=True)
class TitinAnimal:
    """Normalised titin geometry of one animal (one column of Table 2)."""

    animal: str
    optimal_sarcomere_length_um: float
    half_myosin_length_um: float
    igp_domains: float
    pevk_residues: float
    igd_domains: float
    lines_um: TitinSegmentLines
    #: normalised coefficients (A, b/ℓopt) per segment
    igp_coefficients: tuple[float, float]
    pevk_coefficients: tuple[float, float]
    igd_coefficients: tuple[float, float]
    #: contour lengths ÷ ℓopt
    igp_contour_length_norm: float
    pevk_contour_length_norm: float
    igd_contour_length_norm: float
    #: segment lengths at the optimal sarcomere length ÷ ℓopt
    igp_length_at_optimum_norm: float
    pevk_length_at_optimum_norm: float
    igd_free_length_at_optimum_norm: float

    @property
    def stretch_rates(self) -> tuple[float, float, float]:
        """A^IgP, A^PEVK, A^IgD (the last as 0.5 − A^IgP − A^PEVK, as in the reference)."""
        a_p, a_e = self.igp_coefficients[0], self.pevk_coefficients[0]
        return (a_p, a_e, 0.5 - (a_p + a_e))

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "lines_um"}
        d["lines_um"] = {
            "igp": self.lines_um.igp,
            "pevk": self.lines_um.pevk,
            "igd": self.lines_um.igd,
        }
        d["stretch_rates"] = dict(zip(("igp", "pevk", "igd"), self.stretch_rates, strict=True))
        return d


@dataclass(frozen=True)
class TitinGeometryFit:
    """Result of :func:`fit_titin_geometry`."""

    line_a_um: tuple[float, float]
    line_b_um: tuple[float, float]
    animals: dict[str, TitinAnimal]
    data_a: np.ndarray
    data_b: np.ndarray
    files: list[dict] = field(default_factory=list)

    def table2(self) -> dict[str, dict[str, tuple[float, float]]]:
        """{animal: {segment: (A, b)}} — the normalised coefficients of the paper's Table 2."""
        return {
            name: {
                "IgP": a.igp_coefficients,
                "PEVK": a.pevk_coefficients,
                "IgD": a.igd_coefficients,
            }
            for name, a in self.animals.items()
        }

    def parameter_updates(self, animal: str = "cat") -> dict[str, float]:
        """Sarcomere fields of the named animal set by this fit (``MuscleParameters.replace``
        names)."""
        a = self.animals[animal]
        s_p, s_e, s_d = a.stretch_rates
        return {
            "number_of_igp_domains": a.igp_domains,
            "number_of_pevk_residues": a.pevk_residues,
            "number_of_igd_domains": a.igd_domains,
            "igp_stretch_rate": s_p,
            "pevk_stretch_rate": s_e,
            "igd_free_stretch_rate": s_d,
            "igp_contour_length_norm": a.igp_contour_length_norm,
            "pevk_contour_length_norm": a.pevk_contour_length_norm,
            "igd_free_contour_length_norm": a.igd_contour_length_norm,
        }

    def to_dict(self) -> dict:
        return {
            "trombitas_line_a_um": {"slope": self.line_a_um[0], "intercept_um": self.line_a_um[1]},
            "trombitas_line_b_um": {"slope": self.line_b_um[0], "intercept_um": self.line_b_um[1]},
            "table2": self.table2(),
            "animals": {k: v.to_dict() for k, v in self.animals.items()},
        }


def _line_fit(xy: np.ndarray) -> tuple[float, float]:
    """Least-squares line (slope, intercept) — the reference's ``pinv(AᵀA)Aᵀb``."""
    a = np.column_stack([xy[:, 0], np.ones(len(xy))])
    coef, *_ = np.linalg.lstsq(a, xy[:, 1], rcond=None)
    return float(coef[0]), float(coef[1])


def fit_trombitas_lines(
    fig5: dict[str, np.ndarray],
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Lines through Trombitás Fig. 5 series ``a`` and ``b`` (µm vs µm)."""
    for key in ("a", "b"):
        if key not in fig5:
            raise ValueError(f"Trombitás Fig. 5: series {key!r} missing (labels {list(fig5)})")
    return _line_fit(fig5["a"]), _line_fit(fig5["b"])


def uniform_ig_lines(
    line_a: tuple[float, float],
    line_b: tuple[float, float],
    half_myosin_um: float,
    t12_um: float = T12_LENGTH_UM,
    domains: tuple[float, float, float] = HUMAN_TITIN,
) -> TitinSegmentLines:
    """Human segment lines with the same elongation per Ig domain in IgP and IgD."""
    n_p, _, n_d = domains
    pevk = np.subtract(line_b, line_a)
    ig_total = (
        np.array([0.5, 0.0]) - pevk - np.array([0.0, half_myosin_um]) - np.array([0.0, t12_um])
    )
    igp = ig_total * n_p / (n_p + n_d)
    igd = ig_total * n_d / (n_p + n_d)
    return TitinSegmentLines(tuple(igp), tuple(pevk), tuple(igd))  # type: ignore[arg-type]


def scale_titin_lines(
    reference: TitinSegmentLines,
    reference_domains: tuple[float, float, float],
    domains: tuple[float, float, float],
    half_myosin_um: float,
    t12_um: float = T12_LENGTH_UM,
) -> TitinSegmentLines:
    """Scale the reference segment lines to a titin with other domain counts."""
    n_p, n_e, n_d = domains
    r_p, r_e, r_d = reference_domains
    for name, v in zip(("igp_domains", "pevk_residues", "igd_domains"), domains, strict=True):
        if not v > 0:
            raise ValueError(f"{name} = {v!r}; allowed range (0, inf)")
    ratio = (n_e / (n_p + n_d)) / (r_e / (r_p + r_d))
    pevk = np.asarray(reference.pevk) * ratio
    ig_total = (
        np.array([0.5, 0.0]) - pevk - np.array([0.0, half_myosin_um]) - np.array([0.0, t12_um])
    )
    igp = ig_total * n_p / (n_p + n_d)
    igd = ig_total * n_d / (n_p + n_d)
    return TitinSegmentLines(tuple(igp), tuple(pevk), tuple(igd))  # type: ignore[arg-type]


def _animal(
    name: str,
    lines: TitinSegmentLines,
    domains: tuple[float, float, float],
    t12_um: float = T12_LENGTH_UM,
) -> TitinAnimal:
    geo = SARCOMERES[name]
    lopt = geo["optimal_sarcomere_length_um"]
    hm = geo["half_myosin_length_um"]
    n_p, n_e, n_d = domains

    def norm(line: tuple[float, float]) -> tuple[float, float]:
        return (float(line[0]), float(line[1] / lopt))

    l_igp = lines.igp[0] * lopt + lines.igp[1]
    l_pevk = lines.pevk[0] * lopt + lines.pevk[1]
    l_igd_total = 0.5 * lopt - (t12_um + l_igp + l_pevk)
    l_igd_fixed = min(hm, l_igd_total)
    l_igd_free = max(l_igd_total - l_igd_fixed, 0.0)
    half = t12_um + l_igp + l_pevk + l_igd_total
    if abs(half - 0.5 * lopt) > 1e-3:  # pragma: no cover - consistency check of the reference
        raise ValueError(f"{name}: titin segments sum to {half} µm, not half a sarcomere")
    return TitinAnimal(
        animal=name,
        optimal_sarcomere_length_um=lopt,
        half_myosin_length_um=hm,
        igp_domains=float(n_p),
        pevk_residues=float(n_e),
        igd_domains=float(n_d),
        lines_um=lines,
        igp_coefficients=norm(lines.igp),
        pevk_coefficients=norm(lines.pevk),
        igd_coefficients=norm(lines.igd),
        igp_contour_length_norm=n_p * IG_DOMAIN_CONTOUR_UM / lopt,
        pevk_contour_length_norm=n_e * PEVK_RESIDUE_CONTOUR_UM / lopt,
        igd_contour_length_norm=n_d * IG_DOMAIN_CONTOUR_UM / lopt,
        igp_length_at_optimum_norm=l_igp / lopt,
        pevk_length_at_optimum_norm=l_pevk / lopt,
        igd_free_length_at_optimum_norm=l_igd_free / lopt,
    )


def rabbit_isoform_mix(rows: list[dict]) -> tuple[float, float, float]:
    """Fraction-weighted rabbit psoas titin composition from the Prado et al. table."""
    rabbit = [r for r in rows if r["animal"] == "rabbit" and r["muscle"] == "psoas"]
    if not rabbit:
        raise ValueError("Prado 2005 table: no rabbit psoas rows")
    w = np.array([r["fraction"] for r in rabbit])
    if abs(w.sum() - 1.0) > 1e-9:
        raise ValueError(f"Prado 2005 table: rabbit psoas fractions sum to {w.sum()}, not 1")
    return tuple(  # type: ignore[return-value]
        float(np.dot(w, [r[k] for r in rabbit]))
        for k in ("igp_domains", "pevk_residues", "igd_domains")
    )


def fit_titin_geometry(reference_data: str | Path | None = None) -> TitinGeometryFit:
    """Trombitás line fits and the titin geometry of human, cat (scaled) and rabbit titin.

    Cat titin is human soleus titin with every domain count scaled by 2.425/2.725 (the ratio of
    optimal sarcomere lengths); rabbit psoas titin is the Prado et al. isoform mix
    (0.7·3300 kD + 0.3·3400 kD = 45.1 / 695 / 22).
    """
    root = reference_data_root(reference_data)
    paths = {k: reference_file(root, v) for k, v in FILES.items()}
    fig5 = read_format_a(paths["trombitas_fig5"])
    line_a, line_b = fit_trombitas_lines(fig5)
    human_geo = SARCOMERES["human"]
    human = uniform_ig_lines(line_a, line_b, human_geo["half_myosin_length_um"])
    scale_cat = (
        SARCOMERES["cat"]["optimal_sarcomere_length_um"] / human_geo["optimal_sarcomere_length_um"]
    )
    cat_domains = tuple(n * scale_cat for n in HUMAN_TITIN)
    rabbit_domains = rabbit_isoform_mix(read_prado_2005(paths["prado_titin_isoforms"]))
    animals = {"human": _animal("human", human, HUMAN_TITIN)}
    for name, doms in (("cat", cat_domains), ("rabbit", rabbit_domains)):
        lines = scale_titin_lines(
            human, HUMAN_TITIN, doms, SARCOMERES[name]["half_myosin_length_um"]
        )
        animals[name] = _animal(name, lines, doms)  # type: ignore[arg-type]
    return TitinGeometryFit(
        line_a_um=line_a,
        line_b_um=line_b,
        animals=animals,
        data_a=fig5["a"],
        data_b=fig5["b"],
        files=[file_record(p, root) for p in paths.values()],
    )


def plot_titin_geometry(fit: TitinGeometryFit):
    """Figure: Trombitás Fig. 5 data with the fitted lines and the adjusted human boundaries."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    ax.plot(fit.data_a[:, 0], fit.data_a[:, 1], ".", ms=3, color="0.6", label="a: Z → IgP/PEVK")
    ax.plot(fit.data_b[:, 0], fit.data_b[:, 1], ".", ms=3, color="0.3", label="b: Z → PEVK/IgD")
    sl = np.linspace(2.2, 4.6, 10)
    for line, style, lab in ((fit.line_a_um, "--", "a fit"), (fit.line_b_um, "-", "b fit")):
        ax.plot(
            sl,
            line[0] * sl + line[1],
            style,
            color="C3",
            label=f"{lab}: {line[0]:.4f} SL {line[1]:+.4f}",
        )
    h = fit.animals["human"].lines_um
    zp = h.z_to_pevk_proximal(T12_LENGTH_UM)
    ax.plot(sl, zp[0] * sl + zp[1], ":", color="C0", label="uniform-Ig IgP/PEVK boundary")
    ax.set_xlabel("sarcomere length (µm)")
    ax.set_ylabel("distance from Z-line (µm)")
    ax.set_title("Titin segment elongation (Trombitás et al. 1998)")
    ax.legend(frameon=False, fontsize=7)
    fig.tight_layout()
    return fig
