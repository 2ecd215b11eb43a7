"""``vexatlab experiment NAME --out DIR``: run one benchmark experiment of the paper.

Each run writes into DIR one CSV per simulation (``simulations/``), ``metrics.csv``,
``manifest.json``, PNG figures and ``section.html`` (picked up by ``vexatlab report``).
Finished simulations are cached in ``DIR/cache``; rerunning resumes. The experimental data
come from the bundled reference data unless ``--reference-data DIR`` names another folder.
"""

from __future__ import annotations

import importlib
import shlex
import sys
from pathlib import Path

import click

from vexatlab.commands._refdata import reference_data_error, reference_data_option
from vexatlab.commands._runs import (
    exit_if_trials_failed,
    model_file_option,
    progress_options,
    resolve_jobs,
)
from vexatlab.experiments import common

#: experiment name -> module
EXPERIMENTS: dict[str, str] = {
    "herzog-leonard-2002": "vexatlab.experiments.herzog_leonard_2002",
    "leonard-2010": "vexatlab.experiments.leonard_2010",
    "force-length": "vexatlab.experiments.force_length",
    "force-velocity": "vexatlab.experiments.force_velocity",
    "ramp-impedance": "vexatlab.experiments.ramp_impedance",
}
#: the models run when --models is not given (the paper's)
MODELS = common.MODELS
TENDONS = ("elastic", "rigid")


def _split(value: str, allowed: tuple[str, ...], param: str) -> list[str]:
    items = [s.strip() for s in value.split(",") if s.strip()]
    bad = [s for s in items if s not in allowed]
    if bad or not items:
        raise click.BadParameter(
            f"{value!r}; allowed a comma-separated subset of {','.join(allowed)}",
            param_hint=param,
        )
    return list(dict.fromkeys(items))


def _int_list(value: str | None, allowed: tuple[int, ...], param: str) -> list[int] | None:
    if value is None:
        return None
    try:
        items = [int(s) for s in value.split(",") if s.strip()]
    except ValueError:
        items = []
    if not items or any(i not in allowed for i in items):
        raise click.BadParameter(
            f"{value!r}; allowed a comma-separated subset of {','.join(map(str, allowed))}",
            param_hint=param,
        )
    return list(dict.fromkeys(items))


@click.command(name="experiment")
@model_file_option
@click.argument("name", type=click.Choice(list(EXPERIMENTS)))
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Output folder (created; reruns resume from its cache).",
)
@click.option(
    "--models",
    default=",".join(MODELS),
    show_default=True,
    help="Comma-separated registered models (vexatlab models list); a model that lacks what "
    "the experiment needs is listed 'not applicable' with the reason.",
)
@click.option(
    "--tendons",
    default="elastic,rigid",
    show_default=True,
    help="Comma-separated subset of elastic,rigid (leonard-2010: rigid only).",
)
@reference_data_option
@click.option(
    "--jobs",
    type=click.IntRange(min=1),
    default=None,
    help="Worker processes [default: number of CPUs; capped at them].",
)
@click.option("--quick", is_flag=True, help="Coarse variant (fewer lengths/speeds/trials; "
              "ramp-impedance: fewer realisations, elastic tendon unless --tendons is given). "
              "A --speeds, --trials or --tendons given with it is honoured.")
@click.option(
    "--speeds",
    default=None,
    help="herzog-leonard-2002: nominal ramp speeds, subset of 3,9,27 (mm/s).",
)
@click.option(
    "--trials", default=None, help="herzog-leonard-2002: trials, subset of 1,2,3 (3 = 0->9 mm)."
)
@click.option(
    "--rt-prestretch",
    type=click.Choice(["reference", "none"]),
    default="reference",
    show_default=True,
    help="herzog-leonard-2002 rigid tendon: add the elastic-tendon stretch at the "
    "nominal force to the path (reference code) or not (spec Discrepancy 1).",
)
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@progress_options
def command(
    name: str,
    out_dir: Path,
    models: str,
    tendons: str,
    reference_data: Path | None,
    jobs: int | None,
    quick: bool,
    speeds: str | None,
    trials: str | None,
    rt_prestretch: str,
    no_progress: bool,
) -> None:
    """Run the benchmark experiment NAME into --out DIR.

    NAME is one of herzog-leonard-2002 (paper Figs 9, 17, 18), leonard-2010 (Fig. 10),
    force-length (Fig. 12), force-velocity (Fig. 11) or ramp-impedance (K(t) and B(t) along
    the Herzog & Leonard 9 mm/s active stretch by ensemble identification).
    """
    from vexatlab.experiments import common

    model_list = _split(models, common.allowed_models(), "--models")
    tendon_list = _split(tendons, TENDONS, "--tendons")
    ctx = click.get_current_context()
    tendons_given = ctx.get_parameter_source("tendons") not in (
        None, click.core.ParameterSource.DEFAULT)  # fmt: skip
    if name == "ramp-impedance" and quick and not tendons_given:
        tendon_list = ["elastic"]  # the quick set's tendon, unless --tendons says otherwise
    options: dict[str, object] = {"quick": quick}
    if name == "herzog-leonard-2002":
        options["speeds"] = _int_list(speeds, (3, 9, 27), "--speeds")
        options["trials"] = _int_list(trials, (1, 2, 3), "--trials")
        options["rt_prestretch"] = rt_prestretch
    elif speeds is not None or trials is not None:
        raise click.UsageError("--speeds and --trials apply to herzog-leonard-2002 only")
    if name == "leonard-2010":
        if "elastic" in tendon_list and tendons_given:
            raise click.BadParameter("leonard-2010 has a rigid tendon only", param_hint="--tendons")
        tendon_list = ["rigid"]
    from vexatlab.refdata import ReferenceDataError

    if reference_data is not None and name in ("herzog-leonard-2002", "leonard-2010"):
        # the simulated protocol (start length, ramp and stimulation times, Leonard failure
        # points) are the reference implementation's constants, not read from the folder
        click.echo(
            f"note: --reference-data changes the experimental data {name} is compared with; "
            "the simulated protocol keeps the reference implementation's constants", err=True
        )
    experiment = importlib.import_module(EXPERIMENTS[name])
    try:
        common.require_some_model(experiment, model_list, tendon_list, options)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--models") from None
    try:
        manifest = common.run_experiment(
            experiment,
            out_dir,
            models=model_list,
            tendons=tendon_list,
            reference_data=reference_data,
            jobs=resolve_jobs(jobs),
            progress=not no_progress,
            options=options,
            command=shlex.join(["vexatlab", *sys.argv[1:]]) if sys.argv else "",
        )
    except ReferenceDataError as exc:
        raise reference_data_error(exc, reference_data) from None
    counts = manifest["counts"]
    for row in manifest.get("not_applicable", []):
        click.echo(f"{name}: {row['model']} ({row['tendon']} tendon): {row['reason']}")
    click.echo(
        f"{name}: {counts['ok']}/{counts['total']} simulations ok "
        f"({counts['cached']} cached, {counts.get('retried', 0)} failed before and retried, "
        f"{counts['failed']} failed) in {manifest['wall_s']:.1f} s "
        f"-> {out_dir}"
    )
    for note in manifest.get("notes", []):
        click.echo(f"  {note}")
    exit_if_trials_failed(counts, "simulations")
