"""`vexatlab muscle ...`: build a parameter set for your own muscle (issue 6).

* ``muscle new`` — from the five architectural numbers and the paper's normalised defaults;
* ``muscle from-opensim`` — from a Millard2012EquilibriumMuscle, DeGrooteFregly2016Muscle or
  Thelen2003Muscle in an OpenSim ``.osim`` file;
* ``muscle to-opensim`` — a Hill (OpenSim curves), De Groote or Thelen set as a one-muscle
  ``.osim``.

Both write a TOML file that ``MuscleParameters.from_toml`` and every ``--params`` option load,
plus a JSON record (``<out>.json``) of the inputs, what was mapped and what was not.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import click

from vexatlab.models import registry
from vexatlab.params import MuscleParameters

#: Registered models on the MuscleParameters schema (the ones a muscle file can be made for).
_MUSCLE_MODELS = list(registry.names(MuscleParameters))


def _usage_errors(fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except click.ClickException:
            raise
        except ValueError as exc:
            raise click.UsageError(str(exc).splitlines()[0]) from None

    return wrapper


def _write(params, out: Path, record: dict) -> Path:
    from vexatlab._io import atomic_write_json
    from vexatlab.provenance import provenance

    out.parent.mkdir(parents=True, exist_ok=True)
    params.to_toml(out)
    json_path = out.with_suffix(".json")
    atomic_write_json(json_path, {**record, "output": str(out), "versions": provenance()})
    return json_path


@click.group(name="muscle")
def command() -> None:
    """Build a VEXAT + Hill parameter set for your own muscle."""


@command.command(name="new")
@click.option(
    "--max-isometric-force-N",
    "force_N",
    type=float,
    required=True,
    help="Maximum isometric force f_o^M [N].",
)
@click.option(
    "--optimal-fiber-length-m",
    "fiber_m",
    type=float,
    required=True,
    help="Optimal fibre length l_o^M [m] (metres: above 1 m is refused as millimetres).",
)
@click.option(
    "--pennation-deg",
    "pennation_deg",
    type=float,
    required=True,
    help="Pennation angle at the optimal fibre length [deg], in [0, 90).",
)
@click.option(
    "--max-contraction-velocity",
    "vmax",
    type=float,
    required=True,
    help="Maximum shortening velocity [optimal fibre lengths/s].",
)
@click.option(
    "--tendon-slack-length-m",
    "tendon_m",
    type=float,
    required=True,
    help="Tendon slack length l_s^T [m] (metres: above 2 m is refused as millimetres).",
)
@click.option(
    "--tendon",
    type=click.Choice(["elastic", "rigid"]),
    default="elastic",
    show_default=True,
    help="Tendon model.",
)
@click.option(
    "--model",
    type=click.Choice(_MUSCLE_MODELS),
    default="vexat",
    show_default=True,
    help="Normalised defaults of the fitted VEXAT set or of the Hill model's set.",
)
@click.option(
    "--activation-time-constant-s",
    type=float,
    default=None,
    help="tau_A [s] (default: cat soleus 0.113).",
)
@click.option(
    "--deactivation-time-constant-s",
    type=float,
    default=None,
    help="tau_D [s] (default: cat soleus 0.142).",
)
@click.option("--name", default="muscle", show_default=True, help="Name stored in the file.")
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Output TOML file.",
)
@_usage_errors
def new_cmd(
    force_N,
    fiber_m,
    pennation_deg,
    vmax,
    tendon_m,
    tendon,
    model,
    activation_time_constant_s,
    deactivation_time_constant_s,
    name,
    out,
) -> None:
    """A complete parameter set from the five architectural parameters and the paper's
    normalised cat soleus defaults (Table 1 F-I)."""
    from vexatlab.fitting.architecture import muscle_from_architecture

    if not (math.isfinite(pennation_deg) and 0.0 <= pennation_deg < 90.0):
        raise click.BadParameter(
            f"{pennation_deg!r} is outside the allowed range [0, 90) deg",
            param_hint="--pennation-deg",
        )
    params = muscle_from_architecture(
        force_N,
        fiber_m,
        math.radians(pennation_deg),
        vmax,
        tendon_m,
        tendon=tendon,
        model=model,
        name=name,
        activation_time_constant_s=activation_time_constant_s,
        deactivation_time_constant_s=deactivation_time_constant_s,
    )
    record = {
        "command": "muscle new",
        "inputs": {
            "max_isometric_force_N": force_N,
            "optimal_fiber_length_m": fiber_m,
            "pennation_deg": pennation_deg,
            "max_contraction_velocity_lo_per_s": vmax,
            "tendon_slack_length_m": tendon_m,
            "tendon": tendon,
            "model": model,
            "activation_time_constant_s": activation_time_constant_s,
            "deactivation_time_constant_s": deactivation_time_constant_s,
        },
        "defaults": f"cat soleus {model} {tendon}-tendon normalised parameters",
    }
    json_path = _write(params, out, record)
    click.echo(f"muscle new: {name} ({model}, {tendon} tendon) -> {out} ({json_path.name})")


@command.command(name="from-opensim")
@click.argument("model_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--muscle", "muscle", required=True, help="Name of the muscle in the model.")
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Output TOML file.",
)
@click.option(
    "--tendon",
    type=click.Choice(["elastic", "rigid"]),
    default=None,
    help="Tendon model [default: rigid if ignore_tendon_compliance is true, else elastic].",
)
@click.option(
    "--model",
    type=click.Choice([*_MUSCLE_MODELS, "degroote2016"]),
    default=None,
    help="Model to import onto [default: the one that runs the OpenSim class faithfully: hill "
    "for Millard2012EquilibriumMuscle, degroote2016 for DeGrooteFregly2016Muscle]. Another "
    "model keeps only the architecture (every curve property is then unmapped).",
)
@click.option(
    "--use-opensim-defaults",
    is_flag=True,
    hidden=True,
    help="No effect (kept for old scripts): OpenSim's own rule always applies, a property the "
    "muscle omits comes from the file's <defaults> block, else from the class default.",
)
@click.option(
    "--allow-unmapped",
    is_flag=True,
    help="Import even if some properties that change the simulation cannot be carried "
    "(they are listed); without it, they are an error naming them.",
)
@_usage_errors
def from_opensim_cmd(
    model_file, muscle, out, tendon, model, use_opensim_defaults, allow_unmapped
) -> None:
    """Read a Millard2012EquilibriumMuscle, DeGrooteFregly2016Muscle or Thelen2003Muscle from
    MODEL_FILE (.osim, plain XML; no OpenSim needed) and write the vexatlab parameter set that
    runs it: every property that changes a simulation is carried, or named as an error. A
    property the muscle omits comes from the file's <defaults> block, else from OpenSim's class
    default, as in OpenSim; the output and the JSON record say which."""
    from vexatlab.muscle_io import muscle_parameters_from_osim
    from vexatlab.provenance import file_record

    params, m = muscle_parameters_from_osim(
        model_file,
        muscle,
        tendon=tendon,
        model=model,
        use_opensim_defaults=use_opensim_defaults,
        allow_unmapped=allow_unmapped,
    )
    model_name = registry.model_of(params) or model
    record = {
        "command": "muscle from-opensim",
        "inputs": {
            "model_file": file_record(model_file),
            "muscle": muscle,
            "tendon": getattr(params, "tendon", tendon),
            "model": model_name,
            "use_opensim_defaults": use_opensim_defaults,
            "allow_unmapped": allow_unmapped,
        },
        "mapping": m.to_dict(),
    }
    json_path = _write(params, out, record)
    click.echo(
        f"muscle from-opensim: {muscle} ({m.type}, OpenSim document {m.opensim_version}) "
        f"-> {out} ({model_name} model; {json_path.name})"
    )
    for k, v in m.values.items():
        if k not in m.unmapped:
            click.echo(f"  mapped   {k} = {v!r} ({m.origins.get(k, 'file')})")
    for k, v in m.ignored.items():
        click.echo(f"  ignored  {k}: {v}")
    for k, v in m.unmapped.items():
        click.echo(f"  UNMAPPED {k} = {v} (not carried: --allow-unmapped)", err=True)
    for note in m.notes:
        click.echo(f"  note: {note}")
    for warning in m.warnings:
        click.echo(f"  WARNING {warning}", err=True)


@command.command(name="to-opensim")
@click.argument("params_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Output .osim file (a one-muscle model: a block on a slider joint).",
)
@click.option("--muscle-name", default="muscle", show_default=True, help="The muscle's name.")
@click.option(
    "--tendon",
    type=click.Choice(["elastic", "rigid"]),
    default=None,
    help="Tendon model; must be the set's own (every set states its tendon) [default: it].",
)
@click.option(
    "--opensim-curves",
    is_flag=True,
    help="Write a hill set that has the reference's curves on OpenSim's default curve families "
    "(the curve differences are printed); without it such a set is refused.",
)
@_usage_errors
def to_opensim_cmd(params_file, out, muscle_name, tendon, opensim_curves) -> None:
    """Write PARAMS_FILE (a hill set with an [opensim] table, a degroote2016 or a thelen2003
    set) as a one-muscle OpenSim model that OpenSim 4 loads (``opensim.Model(path)``)."""
    from vexatlab.muscle_io.opensim_write import write_osim
    from vexatlab.provenance import file_record

    params = registry.load_parameters(params_file)
    out.parent.mkdir(parents=True, exist_ok=True)
    export = write_osim(out, params, muscle_name=muscle_name, tendon=tendon,
                        opensim_curves=opensim_curves)  # fmt: skip
    from vexatlab._io import atomic_write_json
    from vexatlab.provenance import provenance

    record = {
        "command": "muscle to-opensim",
        "inputs": {"params_file": file_record(params_file), "muscle_name": muscle_name,
                   "tendon": tendon, "opensim_curves": opensim_curves},  # fmt: skip
        "opensim_class": export.opensim_class,
        "curve_differences": export.curve_differences,
        "notes": list(export.notes),
        "output": str(out),
        "versions": provenance(),
    }
    atomic_write_json(out.with_suffix(".json"), record)
    cls = export.opensim_class
    click.echo(f"muscle to-opensim: {params_file} -> {out} ({cls} {muscle_name!r})")
    for name, gap in export.curve_differences.items():
        click.echo(f"  WARNING {name}: OpenSim's default curve differs by up to {gap:.3g}",
                   err=True)  # fmt: skip
    for note in export.notes:
        click.echo(f"  note: {note}")
