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
from vexatlab.commands._runs import (
    exit_if_trials_failed,
    model_file_option,
    progress_options,
    resolve_jobs,
)
from vexatlab.commands.experiment import EXPERIMENTS
from vexatlab.commands.study import given, models_and_tendons, parse_forces


def parse_params(
    values: tuple[str, ...], models: list[str], tendons: list[str] | None = None
) -> dict[str, str]:
    """``--params NAME=FILE`` (repeatable) -> {model: absolute path}, each file read and checked
    against its model before any trial runs; what a muscle file gives the model's other tendon
    (of ``tendons``) is printed (:func:`vexatlab.experiments.kirsch1994.params_file_use`)."""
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
            for line in k94.params_file_use(resolved, [name], tendons or list(k94.TENDONS)):
                click.echo(line, err=True)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--params") from None
        out[name] = resolved
    return out


@click.command(name="compare")
@model_file_option
@click.option("--models", default=None,
              help="Comma list of registered models [default: every registered model].")
@click.option("--tendons", default="elastic,rigid", show_default=True,
              help="Comma list: elastic,rigid (a model runs the variants it has).")
@click.option("--protocol", type=click.Choice(["kirsch1994", *EXPERIMENTS, "all"]),
              default="kirsch1994", show_default=True,
              help="The protocol every model runs (herzog-leonard-2002: the lengthening ramps, "
              "force traces against the experiment; the others: `vexatlab experiment NAME`); a "
              "model that lacks what it needs is listed 'not applicable' with the reason; "
              "all: kirsch1994, herzog-leonard-2002, force-length, force-velocity and "
              "leonard-2010, one ranking per experiment and one overall, in one report.html).")
@click.option("--params", "params", multiple=True, metavar="NAME=FILE",
              help="A parameter file for one model (repeatable) in place of its preset.")
@click.option("--forces-n", default="2.5:1:11.5", show_default=True,
              help="Nominal forces in N: start:step:stop or a comma list, run as given. Not "
              "given, the cat soleus protocol's forces follow each model's muscle (the same "
              "fractions of its maximum isometric force; the manifest lists them).")
@click.option("--quick", is_flag=True,
              help="Reduced set: 2 forces (those of `study --quick`, scaled to each model's "
              "muscle like the full set; a --forces-n given is run instead), every chosen "
              "tendon.")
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
    from vexatlab.experiments.kirsch1994_study import determinacy_warning, run_study
    from vexatlab.models import registry
    from vexatlab.refdata import ReferenceDataError

    if protocol not in ("kirsch1994", "all"):
        kirsch_only = [f"--{n.replace('_', '-')}" for n in ("forces_n", "variant", "seed")
                       if given(n)]  # fmt: skip
        if kirsch_only:
            raise click.UsageError(
                f"{', '.join(kirsch_only)} apply to --protocol kirsch1994 and all only "
                f"({protocol} runs its own protocol)"
            )
    if protocol == "all":
        _benchmark(models, tendons, params, quick, forces_n, variant, seed, reference_data, jobs,
                   progress, out_dir)  # fmt: skip
        return
    if protocol != "kirsch1994":
        _experiment_comparison(protocol, models, tendons, params, quick, reference_data, jobs,
                               progress, out_dir)  # fmt: skip
        return
    models_l, tendons_l = models_and_tendons(models or ",".join(k94.MODELS), tendons)
    # --forces-n given is honoured (N, as given), also with --quick; not given, the protocol's
    # forces (quick: those of `study --quick`) follow each model's muscle
    forces = parse_forces(forces_n)
    forces_arg = forces if given("forces_n") else None
    params_files = parse_params(params, models_l, tendons_l)
    try:
        manifest = run_study(
            out_dir,
            models=models_l,
            tendons=tendons_l,
            forces_N=forces_arg,
            quick=quick,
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
    if manifest.get("muscle_note"):
        click.echo(f"warning: {manifest['muscle_note']}", err=True)
    poorly = determinacy_warning(manifest.get("poorly_determined"))
    if poorly:
        click.echo(poorly, err=True)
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


def _experiment_comparison(protocol, models, tendons, params, quick, reference_data, jobs,
                           progress, out_dir) -> None:  # fmt: skip
    """``--protocol NAME`` (an experiment): the experiment over the chosen models, a model that
    cannot serve it listed "not applicable" with the reason; for herzog-leonard-2002 each
    model's force RMSE against the recordings (ramp and recovery), best first."""
    import importlib
    import shlex

    import pandas as pd

    from vexatlab.experiments import common
    from vexatlab.experiments.paper import part_options
    from vexatlab.models import registry
    from vexatlab.refdata import ReferenceDataError

    if params:
        raise click.BadParameter(
            f"{protocol} runs each model's own cat soleus (or fibril) set; --params applies to "
            "--protocol kirsch1994", param_hint="--params",
        )  # fmt: skip
    chosen = [m.strip() for m in (models or ",".join(registry.names())).split(",") if m.strip()]
    unknown = [m for m in chosen if m not in registry.names()]
    if unknown or not chosen:
        raise click.BadParameter(
            f"{', '.join(unknown) or '(none)'}: not registered; registered models: "
            f"{', '.join(registry.names())}", param_hint="--models",
        )  # fmt: skip
    tendon_list = [t.strip() for t in tendons.split(",") if t.strip()]
    if not tendon_list or any(t not in common.TENDONS for t in tendon_list):
        raise click.BadParameter(f"{tendons!r}: allowed a comma list of elastic,rigid",
                                 param_hint="--tendons")  # fmt: skip
    experiment = importlib.import_module(EXPERIMENTS[protocol])
    if protocol == "leonard-2010":
        tendon_list = ["rigid"]
    # --quick: the experiment's quick set (Herzog & Leonard: 9 mm/s trial 3), else all of it
    options = part_options(protocol, quick)
    try:
        common.require_some_model(experiment, chosen, tendon_list, options)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--models") from None
    try:
        manifest = common.run_experiment(
            experiment, out_dir, models=chosen, tendons=tendon_list,
            reference_data=reference_data, jobs=resolve_jobs(jobs), progress=progress,
            options=options, command=shlex.join(["vexatlab", *sys.argv[1:]]),
        )  # fmt: skip
    except ReferenceDataError as exc:
        raise reference_data_error(exc, reference_data) from None
    for row in manifest.get("not_applicable", []):
        click.echo(f"{registry.title(row['model'])} ({row['tendon']} tendon): {row['reason']}")
    if protocol == "herzog-leonard-2002":
        metrics = pd.read_csv(Path(out_dir) / "metrics.csv")
        metrics = metrics[metrics["status"] == "ok"]
        rmse = (metrics.groupby(["model", "tendon"])[["rmse_ramp_N", "rmse_recovery_N"]].mean()
                .assign(mean=lambda d: d.mean(axis=1)).sort_values("mean"))  # fmt: skip
        for (model, tendon), r in rmse.iterrows():
            click.echo(f"{registry.title(model)} ({tendon} tendon): force RMSE against Herzog & "
                       f"Leonard 2002, ramp {r['rmse_ramp_N']:.2f} N, recovery "
                       f"{r['rmse_recovery_N']:.2f} N (mean over the trials)")  # fmt: skip
    else:
        for note in manifest.get("notes", []):
            click.echo(f"  {note}")
    c = manifest["counts"]
    click.echo(f"compare ({protocol}): {len(chosen)} models, {c['total']} simulations "
               f"({c['cached']} cached, {c['failed']} failed, "
               f"{len(manifest.get('not_applicable', []))} model/tendon pairs not applicable) in "
               f"{manifest['wall_s']:.1f} s -> {out_dir}")  # fmt: skip
    exit_if_trials_failed(c, "simulations")


def _benchmark(models, tendons, params, quick, forces_n, variant, seed, reference_data, jobs,
               progress, out_dir) -> None:  # fmt: skip
    """``--protocol all``: every chosen model on every experiment it can run, ranked per
    experiment and overall, in one report (:mod:`vexatlab.experiments.benchmark`)."""
    from vexatlab.experiments import benchmark
    from vexatlab.experiments.kirsch1994_study import run_study
    from vexatlab.models import registry
    from vexatlab.refdata import ReferenceDataError

    chosen = models or ",".join(registry.names())
    models_l, tendons_l = models_and_tendons(chosen, tendons)
    # as --protocol kirsch1994: a --forces-n given is run as given (also with --quick); not
    # given, the protocol's forces follow each model's muscle
    forces = parse_forces(forces_n) if given("forces_n") else None
    params_files = parse_params(params, models_l, tendons_l)
    n_jobs = resolve_jobs(jobs)
    command_line = " ".join(["vexatlab", *sys.argv[1:]])

    def kirsch(out: Path) -> dict:
        return run_study(out, models=models_l, tendons=tendons_l, forces_N=forces, quick=quick,
                         jobs=n_jobs,
                         seed=seed, variant=variant, reference_data=reference_data,
                         params_files=params_files, progress=progress, command=command_line,
                         build_report=False)  # fmt: skip

    try:
        record = benchmark.run_all(
            Path(out_dir), models=models_l, tendons=tendons_l, quick=quick, jobs=n_jobs,
            reference_data=reference_data, progress=progress, command=command_line,
            kirsch=kirsch, echo=click.echo,
        )  # fmt: skip
    except ReferenceDataError as exc:
        raise reference_data_error(exc, reference_data) from None
    for _, r in record["overall"].iterrows():
        ranks = ", ".join(f"{p} {r[p]}" for p in benchmark.SCORES if p in r.index and r[p])
        click.echo(f"{registry.title(r['model'])} ({r['tendon']} tendon): mean rank "
                   f"{r['mean_rank']:.2f} over {r['n_ranked']} ranked experiment(s) "
                   f"({ranks}){' [reference model]' if r['reference'] else ''}")  # fmt: skip
    split = ", ".join(f"{p} {t:.1f} s" for p, t in record["parts_wall_s"].items())
    click.echo(f"compare (all): {len(models_l)} models in {record['wall_s']:.1f} s ({split}) -> "
               f"{out_dir}/report.html")  # fmt: skip
    failed = sum(c.get("failed", 0) for c in record["counts"].values())
    exit_if_trials_failed({"failed": failed, "total": sum(c.get("total", 0) for c in
                           record["counts"].values())}, "trials")  # fmt: skip
