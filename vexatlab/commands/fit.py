"""`vexatlab fit ...`: the model-fitting chain of the paper's Appendix B (issue 6).

Every subcommand reads the digitised reference data shipped with vexatlab, or the folder
``--reference-data DIR`` laid out the same way, and writes into ``--out DIR``:

* ``<fit>.toml`` — a complete parameter set (the base set with the fitted values applied),
  loadable by ``MuscleParameters.from_toml`` and every ``--params`` option;
* ``<fit>.json`` — inputs, data files (with SHA-256), fitted values, the expected values and
  their relative errors, software versions;
* ``<fit>.png`` — data vs fitted curve.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from vexatlab.commands._refdata import reference_data_option


def _out_option(f):
    return click.option(
        "--out",
        "out_dir",
        type=click.Path(file_okay=False, path_type=Path),
        default=Path("fit-results"),
        show_default=True,
        help="Output folder (created).",
    )(f)


def _base_options(f):
    f = click.option(
        "--tendon",
        type=click.Choice(["elastic", "rigid"]),
        default="elastic",
        show_default=True,
        help="Tendon model of the base parameter set.",
    )(f)
    f = click.option(
        "--params",
        "params_file",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        help="Base TOML parameter set the fitted values are applied to "
        "[default: the cat soleus preset].",
    )(f)
    return f


def _usage_errors(fn):
    """Turn ValueError (bad input, bad data) into a one-line click error, exit status 2."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except click.ClickException:
            raise
        except (ValueError, FileNotFoundError) as exc:
            raise click.UsageError(str(exc).splitlines()[0] if str(exc) else repr(exc)) from None

    return wrapper


def _base_params(params_file: Path | None, tendon: str):
    from vexatlab.params import MuscleParameters
    from vexatlab.presets import cat_soleus

    if params_file is not None:
        if not params_file.is_file():
            raise ValueError(f"--params {str(params_file)!r}: no such file")
        return MuscleParameters.from_toml(params_file), str(params_file)
    return cat_soleus(tendon=tendon, fit="fig12", model="vexat"), f"cat_soleus({tendon!r}, 'fig12')"


def _relative_errors(measured: dict[str, float], expected: dict[str, float]) -> dict[str, Any]:
    out = {}
    for k, e in expected.items():
        if k in measured and e:
            out[k] = {
                "expected": e,
                "measured": measured[k],
                "relative_error": (measured[k] - e) / abs(e),
            }
    return out


def write_fit_outputs(
    name: str,
    out_dir: Path,
    *,
    result: dict,
    updates: dict[str, float],
    base,
    base_label: str,
    inputs: dict,
    files: list[dict],
    figure,
    expected: dict[str, float] | None = None,
    reference_record: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write ``<name>.toml``, ``<name>.json`` and ``<name>.png`` into ``out_dir``."""
    from vexatlab._io import atomic_write_json, save_png
    from vexatlab.provenance import provenance

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: out_dir / f"{name}.{k}" for k in ("toml", "json", "png")}
    params = base.replace(**updates) if updates else base
    updates = {k: v for k, v in updates.items() if isinstance(v, int | float)}
    params = params.replace(notes=(params.notes + f"; fit {name}").lstrip("; "))
    params.to_toml(paths["toml"])
    save_png(figure, paths["png"])
    measured = {k: v for k, v in result.items() if isinstance(v, int | float)}
    payload = {
        "fit": name,
        "inputs": {
            **inputs,
            "base_parameters": base_label,
            "reference_data": reference_record,
        },
        "data_files": files,
        "result": result,
        "parameter_updates": updates,
        "expected": _relative_errors(measured, expected or {}),
        "outputs": {k: str(p) for k, p in paths.items()},
        "versions": provenance(),
    }
    atomic_write_json(paths["json"], payload)
    return paths


def _echo_summary(
    name: str, paths: dict[str, Path], values: dict[str, float], expected: dict[str, float]
) -> None:
    parts = []
    for k, v in values.items():
        e = expected.get(k)
        parts.append(f"{k} = {v:.6g}" + (f" (expected {e:g})" if e is not None else ""))
    click.echo(f"fit {name}: " + ", ".join(parts) + f" -> {paths['toml']}")


@click.group(name="fit")
def command() -> None:
    """Fit model parameters to the digitised experimental data (paper Appendix B)."""


# --------------------------------------------------------------------------------------------


def run_tendon_damping(reference_data, out_dir, params_file, tendon) -> dict:
    from vexatlab.fitting.tendon_damping import fit_tendon_damping, plot_tendon_damping
    from vexatlab.refdata import reference_data_record, reference_data_root

    root = reference_data_root(reference_data)
    fit = fit_tendon_damping(root)
    base, label = _base_params(params_file, tendon)
    expected = {"tendon_damping_linear_s": 0.05658}
    paths = write_fit_outputs(
        "tendon_damping",
        out_dir,
        result=fit.to_dict(),
        updates=fit.parameter_updates(),
        base=base,
        base_label=label,
        inputs={"loads_N": list(fit.loads_N), "frequencies_Hz": list(fit.frequencies_Hz)},
        files=fit.files,
        figure=plot_tendon_damping(fit),
        expected=expected,
        reference_record=reference_data_record(reference_data),
    )
    _echo_summary(
        "tendon-damping", paths, {"tendon_damping_linear_s": fit.tendon_damping_linear_s}, expected
    )
    return {"fit": fit, "paths": paths}


@command.command(name="tendon-damping")
@reference_data_option
@_out_option
@_base_options
@_usage_errors
def tendon_damping_cmd(reference_data, out_dir, params_file, tendon) -> None:
    """Tendon damping U from Netti et al. 1996 (spec (d)); expected U = 0.05658 s."""
    run_tendon_damping(reference_data, out_dir, params_file, tendon)


# --------------------------------------------------------------------------------------------


def run_titin_geometry(reference_data, out_dir, params_file, tendon, animal="cat") -> dict:
    from vexatlab.fitting.titin_geometry import fit_titin_geometry, plot_titin_geometry
    from vexatlab.refdata import reference_data_record, reference_data_root

    root = reference_data_root(reference_data)
    fit = fit_titin_geometry(root)
    base, label = _base_params(params_file, tendon)
    human = fit.table2()["human"]
    result = fit.to_dict()
    flat = {
        "human_IgP_A": human["IgP"][0],
        "human_IgP_b": human["IgP"][1],
        "human_PEVK_A": human["PEVK"][0],
        "human_PEVK_b": human["PEVK"][1],
        "human_IgD_A": human["IgD"][0],
        "human_IgD_b": human["IgD"][1],
        "trombitas_a_slope": fit.line_a_um[0],
        "trombitas_a_intercept_um": fit.line_a_um[1],
        "trombitas_b_slope": fit.line_b_um[0],
        "trombitas_b_intercept_um": fit.line_b_um[1],
    }
    for a, nm in (("cat", "cat"), ("rabbit", "rabbit")):
        s = fit.animals[a].stretch_rates
        flat.update(
            {
                f"{nm}_igp_stretch_rate": s[0],
                f"{nm}_pevk_stretch_rate": s[1],
                f"{nm}_igd_stretch_rate": s[2],
            }
        )
    result.update(flat)
    # Table 2 (human, 3 decimals) and the reference's scaled stretch rates (spec §5.1, §5.3)
    expected = {
        "human_IgP_A": 0.177,
        "human_IgP_b": -0.101,
        "human_PEVK_A": 0.266,
        "human_PEVK_b": -0.197,
        "human_IgD_A": 0.057,
        "human_IgD_b": -0.033,
        "trombitas_a_slope": 0.1564,
        "trombitas_a_intercept_um": -0.1371,
        "trombitas_b_slope": 0.4226,
        "trombitas_b_intercept_um": -0.6737,
        "cat_igp_stretch_rate": 0.176649547,
        "cat_pevk_stretch_rate": 0.266199129,
        "cat_igd_stretch_rate": 0.0571513239,
        "rabbit_igp_stretch_rate": 0.259346,
        "rabbit_pevk_stretch_rate": 0.114144,
        "rabbit_igd_stretch_rate": 0.126510,
    }
    updates = fit.parameter_updates(animal) if animal == "cat" else {}
    paths = write_fit_outputs(
        "titin_geometry",
        out_dir,
        result=result,
        updates=updates,
        base=base,
        base_label=label,
        inputs={"animal_for_parameter_file": animal},
        files=fit.files,
        figure=plot_titin_geometry(fit),
        expected=expected,
        reference_record=reference_data_record(reference_data),
    )
    click.echo("fit titin-geometry: Table 2 (A, b normalised by the optimal sarcomere length)")
    for a, segs in fit.table2().items():
        click.echo(
            "  "
            + a.ljust(7)
            + "  ".join(f"{seg} {v[0]:.4f}/{v[1]:+.4f}" for seg, v in segs.items())
        )
    click.echo(f"  -> {paths['toml']}")
    return {"fit": fit, "paths": paths}


@command.command(name="titin-geometry")
@reference_data_option
@_out_option
@_base_options
@_usage_errors
def titin_geometry_cmd(reference_data, out_dir, params_file, tendon) -> None:
    """Trombitás 1998 line fits and Table 2 for human, cat and rabbit titin (spec (e) step 2)."""
    run_titin_geometry(reference_data, out_dir, params_file, tendon)


# --------------------------------------------------------------------------------------------


def _architecture_for_data(base) -> dict:
    a = base.architecture
    return {
        "max_isometric_force_N": a.max_isometric_force_N,
        "optimal_fiber_length_m": a.optimal_fiber_length_m,
        "pennation_angle_rad": a.pennation_angle_rad,
        "tendon_slack_length_m": a.tendon_slack_length_m,
        "tendon_strain_at_one_norm_force": a.tendon_strain_at_one_norm_force,
        "myosin_bare_half_length_norm": base.sarcomere.myosin_bare_half_length_norm,
    }


def run_passive_force_length(reference_data, out_dir, params_file, tendon) -> dict:
    from vexatlab.fitting.passive_force_length import (
        fit_passive_force_length,
        fit_rigid_tendon_passive,
        plot_passive_force_length,
    )
    from vexatlab.refdata import reference_data_record, reference_data_root

    root = reference_data_root(reference_data)
    base, label = _base_params(params_file, tendon)
    arch = _architecture_for_data(base)
    fit = fit_passive_force_length(root, architecture=arch)
    result = fit.to_dict()
    if base.tendon == "rigid":
        rt = fit_rigid_tendon_passive(fit, architecture=arch)
        result["rigid_tendon_refit"] = rt.to_dict()
        updates = rt.parameter_updates()
        values = {
            "length_zero_norm": rt.length_zero_norm,
            "length_toe_norm": rt.length_toe_norm,
            "k_toe": rt.k_toe,
        }
        expected = {
            "length_zero_norm": 0.867659554,
            "length_toe_norm": 1.418979465,
            "k_toe": 3.558014340,
        }
        result.update({f"rigid_{k}": v for k, v in values.items()})
        expected_out = {f"rigid_{k}": v for k, v in expected.items()}
    else:
        updates = fit.parameter_updates()
        values = {
            "length_zero_norm": fit.length_zero_norm,
            "length_toe_norm": fit.length_toe_norm,
            "k_toe": fit.k_toe,
        }
        expected = {
            "length_zero_norm": 0.871524586,
            "length_toe_norm": 1.386577198,
            "k_toe": 3.883098448,
        }
        expected_out = expected
    paths = write_fit_outputs(
        "passive_force_length" + ("_RT" if base.tendon == "rigid" else ""),
        out_dir,
        result=result,
        updates=updates,
        base=base,
        base_label=label,
        inputs={"architecture": fit.architecture, "optimizer": fit.optimizer},
        files=fit.files,
        figure=plot_passive_force_length(fit),
        expected=expected_out,
        reference_record=reference_data_record(reference_data),
    )
    _echo_summary(f"passive-force-length ({base.tendon} tendon)", paths, values, expected)
    return {"fit": fit, "paths": paths}


def run_max_isometric_force(reference_data, out_dir, params_file, tendon) -> dict:
    from vexatlab.fitting.max_isometric_force import EXPECTED_N, fit_max_isometric_force
    from vexatlab.refdata import reference_data_record, reference_data_root

    root = reference_data_root(reference_data)
    base, label = _base_params(params_file, tendon)
    fit = fit_max_isometric_force(root, architecture=_architecture_for_data(base))
    expected = {"max_isometric_force_N": EXPECTED_N}
    paths = write_fit_outputs(
        "max_isometric_force",
        out_dir,
        result=fit.to_dict(),
        updates=fit.parameter_updates(),
        base=base,
        base_label=label,
        inputs={"architecture": _architecture_for_data(base)},
        files=fit.files,
        figure=_plot_fiso(root, fit),
        expected=expected,
        reference_record=reference_data_record(reference_data),
    )
    _echo_summary(
        "max-isometric-force", paths, {"max_isometric_force_N": fit.max_isometric_force_N}, expected
    )
    return {"fit": fit, "paths": paths}


def _plot_fiso(root, fit):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vexatlab.fitting.passive_force_length import FILES
    from vexatlab.refdata import read_format_b, reference_file

    hl = read_format_b(reference_file(root, FILES["herzog_leonard_2002_fig6_7a"]))
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.plot(hl["time_s"], hl["F43_N"], "-", lw=1, label="F43 (isometric, 0 mm)")
    ax.axhline(
        fit.peak_isometric_force_N,
        color="C1",
        ls="--",
        label=f"peak {fit.peak_isometric_force_N:.3f} N",
    )
    ax.axhline(
        fit.passive_force_N,
        color="C2",
        ls=":",
        label=f"passive at l_o,left {fit.passive_force_N:.3f} N",
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")
    ax.set_title(f"f_o = {fit.max_isometric_force_N:.4f} N (Herzog & Leonard 2002)")
    ax.legend(frameon=False, fontsize=7)
    fig.tight_layout()
    return fig


@command.command(name="max-isometric-force")
@reference_data_option
@_out_option
@_base_options
@_usage_errors
def max_isometric_force_cmd(reference_data, out_dir, params_file, tendon) -> None:
    """f_o^M from the Herzog & Leonard 2002 isometric and passive records (spec (e) step 1);
    expected 21.4981 N."""
    run_max_isometric_force(reference_data, out_dir, params_file, tendon)


@command.command(name="passive-force-length")
@reference_data_option
@_out_option
@_base_options
@_usage_errors
def passive_force_length_cmd(reference_data, out_dir, params_file, tendon) -> None:
    """f^PE from the Herzog & Leonard 2002 passive stretch (Eq. 48); expected slack 0.8715,
    toe 1.3866, k_toe 3.883 (elastic). With --tendon rigid the rigid-tendon f^PE is refitted
    to the elastic model's passive force along the path (0.8677, 1.4190, 3.558)."""
    run_passive_force_length(reference_data, out_dir, params_file, tendon)


# --------------------------------------------------------------------------------------------


def run_crossbridge(reference_data, out_dir, params_file, tendon, figure, prefit: bool = True):
    from vexatlab.fitting.crossbridge import EXPECTED, fit_crossbridge, plot_crossbridge
    from vexatlab.refdata import reference_data_record, reference_data_root

    root = reference_data_root(reference_data)
    base, label = _base_params(params_file, tendon)
    # the impedance is matched with the reference's pre-fit model unless a file is given
    model_params = base if params_file is not None or not prefit else None
    fit = fit_crossbridge(root, tendon=base.tendon, figure=figure, params=model_params)
    ek, eb = EXPECTED[(base.tendon, figure)]
    expected = {"crossbridge_stiffness_norm": ek, "crossbridge_damping_norm": eb}
    name = f"crossbridge_{figure}_{'ET' if base.tendon == 'elastic' else 'RT'}"
    fit_label = figure
    paths = write_fit_outputs(
        name,
        out_dir,
        result=fit.to_dict(),
        updates={**fit.parameter_updates(), "fit": fit_label},
        base=base,
        base_label=label,
        inputs={
            "tendon": base.tendon,
            "figure": figure,
            "nominal_force_N": 5.0,
            "impedance_model": "base parameter file"
            if model_params is not None
            else "defaultFelineSoleus (reference pre-fit set, calibrated curves)",
        },
        files=fit.files,
        figure=plot_crossbridge(fit),
        expected=expected,
        reference_record=reference_data_record(reference_data),
    )
    _echo_summary(
        f"crossbridge ({figure}, {base.tendon} tendon)",
        paths,
        {
            "crossbridge_stiffness_norm": fit.crossbridge_stiffness_norm,
            "crossbridge_damping_norm": fit.crossbridge_damping_norm,
        },
        expected,
    )
    return {"fit": fit, "paths": paths}


@command.command(name="crossbridge")
@reference_data_option
@_out_option
@_base_options
@click.option(
    "--figure",
    type=click.Choice(["fig12", "fig3"]),
    default="fig12",
    show_default=True,
    help="Kirsch et al. 1994 target: Fig. 12 lines or Fig. 3 gain/phase.",
)
@_usage_errors
def crossbridge_cmd(reference_data, out_dir, params_file, tendon, figure) -> None:
    """XE stiffness and damping from Kirsch et al. 1994 at 5 N (spec (e) step 4); expected
    49.11 / 0.3466 (elastic, Fig. 12), 41.80 / 0.3382 (rigid, Fig. 12), 74.5 / 0.155 (elastic,
    Fig. 3), 59.1 / 0.153 (rigid, Fig. 3)."""
    run_crossbridge(reference_data, out_dir, params_file, tendon, figure)


# --------------------------------------------------------------------------------------------


def run_titin_actin(reference_data, out_dir, params_file, tendon, fit_q, curve_q) -> dict:
    from vexatlab.fitting.titin_actin import EXPECTED, fit_titin_actin, plot_titin_actin
    from vexatlab.refdata import reference_data_record, reference_data_root

    root = reference_data_root(reference_data)
    base, label = _base_params(params_file, tendon)
    model_params = base if params_file is not None else None
    fit = fit_titin_actin(
        root, tendon=base.tendon, params=model_params, curve_q=curve_q, fit_q=fit_q
    )
    expected = {"titin_actin_damping_active_max": EXPECTED[base.tendon]}
    if fit_q:
        expected["pevk_actin_attachment_point"] = 0.625
    name = f"titin_actin_{'ET' if base.tendon == 'elastic' else 'RT'}"
    paths = write_fit_outputs(
        name,
        out_dir,
        result=fit.to_dict(),
        updates=fit.parameter_updates(),
        base=base,
        base_label=label,
        inputs={
            "tendon": base.tendon,
            "fit_q": fit_q,
            "curve_q": None if fit_q else curve_q,
            "simulated_model": "base parameter file"
            if model_params is not None
            else "defaultFelineSoleus (reference pre-fit set, calibrated curves)",
            "trial": fit.trial,
        },
        files=fit.files,
        figure=plot_titin_actin(fit),
        expected=expected,
        reference_record=reference_data_record(reference_data),
    )
    values = {"titin_actin_damping_active_max": fit.titin_actin_damping_active_max}
    if fit_q:
        values["pevk_actin_attachment_point"] = fit.pevk_actin_attachment_point
    _echo_summary(
        f"titin-actin ({base.tendon} tendon, {len(fit.evaluations)} simulations)",
        paths,
        values,
        expected,
    )
    return {"fit": fit, "paths": paths}


@command.command(name="titin-actin")
@reference_data_option
@_out_option
@_base_options
@click.option(
    "--fit-q",
    is_flag=True,
    help="Also fit the titin-actin bond location Q (on the ramp cost) before beta_A.",
)
@click.option(
    "--q",
    "curve_q",
    type=click.FloatRange(0.0, 1.0, min_open=True, max_open=True),
    default=0.625,
    show_default=True,
    help="Q of the titin curves while beta_A is fitted (without --fit-q).",
)
@_usage_errors
def titin_actin_cmd(reference_data, out_dir, params_file, tendon, fit_q, curve_q) -> None:
    """beta_A^PEVK (and optionally Q) from Herzog & Leonard 2002 Fig. 7B trial 3 (spec (e)
    step 3); bounded scalar minimisation, one VEXAT simulation per cost evaluation. Paper:
    71.9 (elastic), 77.7 (rigid), Q = 0.625."""
    run_titin_actin(reference_data, out_dir, params_file, tendon, fit_q, curve_q)


# --------------------------------------------------------------------------------------------


@command.command(name="all")
@reference_data_option
@_out_option
@click.option(
    "--tendons",
    default="elastic,rigid",
    show_default=True,
    help="Comma list of tendon models to build: elastic,rigid.",
)
@_usage_errors
def all_cmd(reference_data, out_dir, tendons) -> None:
    """The whole chain in the reference's order (f_o and passive f^PE, tendon damping,
    titin geometry, titin-actin damping with Q, crossbridge Fig. 12) -> complete cat soleus
    parameter files (cat_soleus_ET.toml, cat_soleus_RT.toml) compared with the presets."""
    from vexatlab.fitting.chain import fit_all

    wanted = [t.strip() for t in tendons.split(",") if t.strip()]
    bad = [t for t in wanted if t not in ("elastic", "rigid")]
    if bad or not wanted:
        raise click.BadParameter(
            f"{tendons!r}: allowed a comma list of elastic, rigid", param_hint="--tendons"
        )
    summary = fit_all(reference_data, out_dir, tendons=wanted, echo=click.echo)
    for tendon, rec in summary["models"].items():
        checked = [r for r in rec["comparison"].values() if r["tolerance"] is not None]
        worst = max(checked, key=lambda r: abs(r["relative_error"]) / r["tolerance"])
        failed = [r["field"] for r in checked if not r["within_tolerance"]]
        click.echo(
            f"fit all ({tendon}): {rec['toml']}; largest deviation from the preset: "
            f"{worst['field']} {worst['relative_error']:+.3%} (tolerance "
            f"{worst['tolerance']:.0%}); "
            + (
                f"OUTSIDE tolerance: {', '.join(failed)}"
                if failed
                else "all fitted values within tolerance"
            )
        )
        for r in rec["comparison"].values():
            if r["tolerance"] is None:
                click.echo(
                    f"  {r['field']} = {r['fitted']:.6g} (preset {r['preset']:.6g}; informational)"
                )
