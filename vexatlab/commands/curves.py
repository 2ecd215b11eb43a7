"""``vexatlab curves``: tabulate (``curves.csv``) and plot (``curves.png``) a set's curves."""

from __future__ import annotations

import json
from pathlib import Path

import click

from vexatlab.commands._runs import model_file_option

PRESETS = ("cat-soleus-elastic", "cat-soleus-rigid", "rabbit-psoas-linear", "rabbit-psoas-wlc")


@click.command(name="curves")
@model_file_option
@click.option(
    "--preset",
    default=None,
    help="Built-in parameter set (default: cat-soleus-elastic).",
)
@click.option(
    "--params",
    "params_file",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Parameter set written as TOML (MuscleParameters.to_toml); excludes --preset.",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Output directory (created if missing).",
)
@click.option(
    "--points",
    "n_points",
    default=401,
    show_default=True,
    type=click.IntRange(min=400, max=100000),
    help="Samples per curve (over its domain and 10 % beyond each end).",
)
@click.option(
    "--model",
    "model",
    default=None,
    help="A registered model whose curves are closed-form (e.g. degroote2016); --preset then "
    "names one of its presets and --params takes its parameter file.",
)
def command(
    preset: str | None, params_file: Path | None, out_dir: Path, n_points: int, model: str | None
) -> None:
    """Tabulate and plot a parameter set's curves.

    Writes OUT/curves.csv (long format: curve, x, value, slope), OUT/curves.png (force-length
    with passive, force-velocity, titin + ECM decomposition, tendon, compressive),
    OUT/params.toml (the set used) and OUT/curves_manifest.json (source, units, versions).
    """
    from vexatlab.models import registry
    from vexatlab.params.muscle import MuscleParameters

    if model is not None and model not in registry.names(MuscleParameters):
        _model_curves(model, preset, params_file, out_dir, n_points)
        return
    from vexatlab._io import atomic_write_bytes, atomic_write_text
    from vexatlab.curves.plot import curves_figure_png
    from vexatlab.curves.tabulate import CURVE_AXES, tabulate_curves
    from vexatlab.params.muscle import MuscleParameters
    from vexatlab.presets import by_name
    from vexatlab.provenance import versions

    if preset is not None and params_file is not None:
        raise click.UsageError("give either --preset or --params, not both")
    if preset is not None and preset not in PRESETS:
        raise click.BadParameter(f"{preset!r}; allowed: {', '.join(PRESETS)}",
                                 param_hint="--preset")  # fmt: skip
    if params_file is not None:
        if not params_file.is_file():
            raise click.BadParameter(
                f"file {str(params_file)!r} does not exist", param_hint="--params"
            )
        try:
            p = MuscleParameters.from_toml(params_file)
        except ValueError as exc:
            raise click.BadParameter(str(exc).splitlines()[0], param_hint="--params") from None
        source = {"params_file": str(params_file)}
    else:
        preset = preset or "cat-soleus-elastic"
        p = by_name(preset)
        source = {"preset": preset}
    if model is not None and p.model != model:
        # a muscle-schema model named with a set of another: never tabulate the other's curves
        raise click.BadParameter(
            f"--model {model!r}, but the parameter set is for {p.model!r} (use --params with a "
            f"{model} set, e.g. from 'vexatlab muscle new --model {model}')",
            param_hint="--model",
        )
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise click.BadParameter(
            f"cannot create {str(out_dir)!r}: {exc.strerror}", param_hint="--out"
        ) from None

    table = tabulate_curves(p, n_points)
    atomic_write_text(out_dir / "curves.csv", table.to_csv(index=False, float_format="%.17g"))
    atomic_write_bytes(out_dir / "curves.png", curves_figure_png(p))
    p.to_toml(out_dir / "params.toml")
    manifest = {
        "command": "vexatlab curves",
        **source,
        "parameter_set": p.name,
        "points_per_curve": n_points,
        "domain": "knot range [x_end] widened by 10 % of its width on each side",
        "columns": {
            "curve": "curve name",
            "x": "curve argument (see units)",
            "value": "curve value",
            "slope": "d value / d x",
        },
        "units": {name: {"x": ax[0], "value": ax[1]} for name, ax in CURVE_AXES.items()},
        "curves": {
            name: {"x_end": list(c.x_end), "n_segments": c.n_segments}
            for name, c in p.curves.items()
        },
        "versions": versions(),
    }
    atomic_write_text(
        out_dir / "curves_manifest.json", json.dumps(manifest, indent=2, ensure_ascii=False) + "\n"
    )
    click.echo(f"wrote {out_dir / 'curves.csv'} ({len(table)} rows), {out_dir / 'curves.png'}")


def _model_curves(model: str, preset, params_file, out_dir: Path, n_points: int) -> None:
    """``curves --model NAME`` for a model with closed-form curves (``Model.curve_functions``)."""
    import numpy as np
    import pandas as pd

    from vexatlab._io import atomic_write_bytes, atomic_write_text
    from vexatlab.curves.plot import curve_functions_figure_png
    from vexatlab.models import registry
    from vexatlab.provenance import versions

    if model not in registry.names():
        raise click.BadParameter(f"{model!r}; allowed: {', '.join(registry.names())}",
                                 param_hint="--model")  # fmt: skip
    spec = registry.get(model)
    if preset is not None and params_file is not None:
        raise click.UsageError("give either --preset or --params, not both")
    if params_file is not None:
        try:
            params = registry.load_parameters(params_file)
        except (OSError, ValueError) as exc:
            raise click.BadParameter(str(exc).splitlines()[0], param_hint="--params") from None
        if not isinstance(params, spec.parameter_type):
            raise click.BadParameter(f"{params_file} is not a {model} parameter file",
                                     param_hint="--params")  # fmt: skip
        source = {"params_file": str(params_file)}
    elif preset is not None:
        if preset not in spec.presets:
            allowed = ", ".join(spec.presets) or "none"
            raise click.BadParameter(f"{preset!r}; allowed for {model}: {allowed}",
                                     param_hint="--preset")  # fmt: skip
        params, source = spec.presets[preset](), {"preset": preset}
    else:
        params, source = spec.default_parameters(spec.tendons[0]), {"preset": "default"}
    functions = spec.curve_functions(params)
    if not functions:
        raise click.BadParameter(f"model {model!r} has no curves to tabulate", param_hint="--model")
    rows = []
    for fn in functions:
        lo, hi = fn.domain
        pad = 0.1 * (hi - lo)
        for x in np.linspace(lo - pad, hi + pad, n_points):
            value, slope = fn.evaluate(float(x))
            rows.append((fn.name, float(x), float(value), float(slope)))
    table = pd.DataFrame(rows, columns=["curve", "x", "value", "slope"])
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise click.BadParameter(f"cannot create {str(out_dir)!r}: {exc.strerror}",
                                 param_hint="--out") from None  # fmt: skip
    atomic_write_text(out_dir / "curves.csv", table.to_csv(index=False, float_format="%.17g"))
    atomic_write_bytes(out_dir / "curves.png", curve_functions_figure_png(spec.title, functions,
                                                                          table))  # fmt: skip
    params.to_toml(out_dir / "params.toml")
    manifest = {
        "command": "vexatlab curves",
        "model": model,
        **source,
        "parameter_set": getattr(params, "name", None),
        "points_per_curve": n_points,
        "domain": "each curve's domain widened by 10 % of its width on each side",
        "columns": {
            "curve": "curve name",
            "x": "curve argument (see units)",
            "value": "curve value",
            "slope": "d value / d x",
        },  # fmt: skip
        "units": {fn.name: {"x": fn.x_label, "value": fn.value_label} for fn in functions},
        "curves": {fn.name: {"domain": list(fn.domain)} for fn in functions},
        "versions": versions(),
    }
    atomic_write_text(out_dir / "curves_manifest.json",
                      json.dumps(manifest, indent=2, ensure_ascii=False) + "\n")  # fmt: skip
    click.echo(f"wrote {out_dir / 'curves.csv'} ({len(table)} rows), {out_dir / 'curves.png'}")

