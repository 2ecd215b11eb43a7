"""`vexatlab compare`: the Kirsch et al. (1994) protocol on every chosen model, side by side.

The comparison is the Kirsch study (:mod:`vexatlab.experiments.kirsch1994_study`: the same
trials, cache, tables and figures) over any registered models, each with the cat-soleus preset
or its own parameter file (``--params NAME=FILE``), with the per-trial ``comparison.csv``,
``comparison_tables.{csv,html,tex}`` and the ranking against the cat soleus that every study
report opens with.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from vexatlab.commands._refdata import reference_data_error, reference_data_option
from vexatlab.commands._runs import exit_if_trials_failed, progress_options, resolve_jobs
from vexatlab.commands.study import models_and_tendons, parse_forces


def parse_params(values: tuple[str, ...], models: list[str]) -> dict[str, str]:
    """``--params NAME=FILE`` (repeatable) -> {model: absolute path}, each file read and checked
    against its model before any trial runs."""
    from vexatlab.experiments import kirsch1994 as k94

    out: dict[str, str] = {}
    for value in values:
        name, sep, file = value.partition("=")
        name, file = name.strip(), file.strip()
        if not sep or not name or not file:
            raise click.BadParameter(f"{value!r}: expected NAME=FILE, e.g. hill=my_hill.toml",
                                     param_hint="--params")  # fmt: skip
        if name not in models:
            raise click.BadParameter(
                f"{value!r}: model {name!r} is not among --models ({', '.join(models)})",
                param_hint="--params",
            )
        if name in out:
            raise click.BadParameter(f"{value!r}: a second file for model {name!r}",
                                     param_hint="--params")  # fmt: skip
        path = Path(file)
        if not path.is_file():
            raise click.BadParameter(f"{value!r}: {file!r} is not a file", param_hint="--params")
        resolved = str(path.resolve())
        try:
            k94.check_params_file(resolved, [name])
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--params") from None
        out[name] = resolved
    return out


@click.command(name="compare")
@click.option("--models", default=None,
              help="Comma list of registered models [default: every registered model].")
@click.option("--tendons", default="elastic,rigid", show_default=True,
              help="Comma list: elastic,rigid (a model runs the variants it has).")
@click.option("--protocol", type=click.Choice(["kirsch1994", "herzog-leonard-2002"]),
              default="kirsch1994", show_default=True,
              help="The protocol every model runs (herzog-leonard-2002: the lengthening ramps, "
              "force traces against the experiment; muscle models only).")
@click.option("--params", "params", multiple=True, metavar="NAME=FILE",
              help="A parameter file for one model (repeatable) in place of its preset.")
@click.option("--forces-n", default="2.5:1:11.5", show_default=True,
              help="Nominal forces in N: start:step:stop or a comma list.")
@click.option("--quick", is_flag=True,
              help="Reduced set: 2 forces (those of `study --quick`), every chosen tendon.")
@click.option("--variant", type=click.Choice(["reference", "paper"]), default="reference",
              show_default=True, help="Reproduce the reference code, or the paper text.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the waveform base vector.")
@reference_data_option
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: all cores; capped at them].")
@click.option("--progress/--no-progress", default=True, show_default=True)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output folder (created; an existing comparison there is resumed).")
@progress_options
def command(models, tendons, protocol, params, forces_n, quick, variant, seed, reference_data,
            jobs, progress, out_dir) -> None:
    """Run one protocol on several models and rank them against the cat soleus.

    Writes comparison.csv (one row per trial), comparison_tables.{csv,html,tex} (Tables 4/5
    with one column block per model), ranking.csv, the figures and report.html, whose first
    section says which model is closest to Kirsch et al. (1994) and by how much.
    """
    import pandas as pd

    from reports.comparison import SCORE_DEFINITION, headline
    from vexatlab.experiments import kirsch1994 as k94
    from vexatlab.experiments.kirsch1994_study import QUICK_FORCES_N, run_study
    from vexatlab.models import registry
    from vexatlab.refdata import ReferenceDataError

    if protocol == "herzog-leonard-2002":
        _ramp_comparison(models, tendons, params, quick, reference_data, jobs, progress, out_dir)
        return
    models_l, tendons_l = models_and_tendons(models or ",".join(k94.MODELS), tendons)
    forces = list(QUICK_FORCES_N) if quick else parse_forces(forces_n)
    params_files = parse_params(params, models_l)
    try:
        manifest = run_study(
            out_dir,
            models=models_l,
            tendons=tendons_l,
            forces_N=forces,
            jobs=resolve_jobs(jobs),
            seed=seed,
            variant=variant,
            reference_data=reference_data,
            params_files=params_files,
            progress=progress,
            command=" ".join(["vexatlab", *sys.argv[1:]]),
        )
    except ReferenceDataError as exc:
        raise reference_data_error(exc, reference_data) from None
    for line in headline(pd.read_csv(out_dir / "ranking.csv"), label=registry.title):
        click.echo(line)
    click.echo(f"Ranking: {SCORE_DEFINITION}.")
    c = manifest["counts"]
    click.echo(
        f"compare ({protocol}): {len(models_l)} models, {c['total']} trials ({c['cached']} from "
        f"cache, {c['computed']} computed), {c['ok']} ok, {c['failed']} failed, "
        f"{manifest['wall_s']:.1f} s -> {out_dir}/report.html"
    )
    exit_if_trials_failed(c, "trials")


def _ramp_comparison(models, tendons, params, quick, reference_data, jobs, progress,
                     out_dir) -> None:  # fmt: skip
    """``--protocol herzog-leonard-2002``: the experiment over the chosen muscle models, and
    each model's force RMSE against the recordings (ramp and recovery), best first."""
    import shlex

    import pandas as pd

    from vexatlab.experiments import common
    from vexatlab.experiments import herzog_leonard_2002 as hl
    from vexatlab.models import registry
    from vexatlab.refdata import ReferenceDataError

    if params:
        raise click.BadParameter(
            "herzog-leonard-2002 runs the cat soleus presets; --params applies to --protocol "
            "kirsch1994", param_hint="--params",
        )
    chosen = [m.strip() for m in (models or ",".join(common.MODELS)).split(",") if m.strip()]
    unable = [m for m in chosen if m not in common.MODELS]
    if unable or not chosen:
        raise click.BadParameter(
            f"{', '.join(unable) or '(none)'}: herzog-leonard-2002 runs the muscle models on "
            f"the cat-soleus presets ({', '.join(common.MODELS)}); registered models: "
            f"{', '.join(registry.names())}", param_hint="--models",
        )
    tendon_list = [t.strip() for t in tendons.split(",") if t.strip()]
    if not tendon_list or any(t not in common.TENDONS for t in tendon_list):
        raise click.BadParameter(f"{tendons!r}: allowed a comma list of elastic,rigid",
                                 param_hint="--tendons")  # fmt: skip
    options = {"quick": quick, "speeds": [3, 9, 27], "trials": [1, 2, 3],
               "rt_prestretch": "reference"}  # fmt: skip
    try:
        manifest = common.run_experiment(
            hl, out_dir, models=chosen, tendons=tendon_list, reference_data=reference_data,
            jobs=resolve_jobs(jobs), progress=progress, options=options,
            command=shlex.join(["vexatlab", *sys.argv[1:]]),
        )  # fmt: skip
    except ReferenceDataError as exc:
        raise reference_data_error(exc, reference_data) from None
    metrics = pd.read_csv(Path(out_dir) / "metrics.csv")
    rmse = (metrics.groupby(["model", "tendon"])[["rmse_ramp_N", "rmse_recovery_N"]].mean()
            .assign(mean=lambda d: d.mean(axis=1)).sort_values("mean"))  # fmt: skip
    for (model, tendon), r in rmse.iterrows():
        click.echo(f"{registry.title(model)} ({tendon} tendon): force RMSE against Herzog & "
                   f"Leonard 2002, ramp {r['rmse_ramp_N']:.2f} N, recovery "
                   f"{r['rmse_recovery_N']:.2f} N (mean over the trials)")  # fmt: skip
    c = manifest["counts"]
    click.echo(f"compare (herzog-leonard-2002): {len(chosen)} models, {c['total']} simulations "
               f"({c['cached']} cached, {c['failed']} failed) in {manifest['wall_s']:.1f} s -> "
               f"{out_dir}")  # fmt: skip
    exit_if_trials_failed(c, "simulations")
