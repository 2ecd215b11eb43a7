"""`vexatlab study kirsch1994`: the stochastic-perturbation study of paper §3.1 end to end."""

from __future__ import annotations

import math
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

#: Most nominal forces one study runs (each force is ~36 trials).
MAX_FORCES = 1000


def parse_forces(text: str) -> list[float]:
    """Parse ``start:step:stop`` (inclusive, MATLAB style) or a comma list of forces in N.

    At most :data:`MAX_FORCES` forces, each finite, > 0 N and given once.
    """
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3 or not all(math.isfinite(p) for p in parts):
                raise ValueError
            start, step, stop = parts
            if step <= 0 or stop < start:
                raise ValueError
            count = (stop - start) / step + 1
            if count > MAX_FORCES:
                raise click.BadParameter(
                    f"{text!r} gives {count:.3g} forces; allowed at most {MAX_FORCES}",
                    param_hint="--forces-n",
                )
            n = int(round((stop - start) / step)) + 1
            values = [round(start + i * step, 10) for i in range(n)]
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise click.BadParameter(
            f"{text!r}: expected start:step:stop (e.g. 2.5:1:11.5) or a comma list of forces in N",
            param_hint="--forces-n",
        ) from None
    if not values or any(not (0 < v < math.inf) for v in values):
        raise click.BadParameter(
            f"{text!r}: every force must be finite and > 0 N", param_hint="--forces-n"
        )
    if len(values) > MAX_FORCES:
        raise click.BadParameter(
            f"{text!r} gives {len(values)} forces; allowed at most {MAX_FORCES}",
            param_hint="--forces-n",
        )
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        raise click.BadParameter(
            f"{text!r}: force(s) {', '.join(f'{v:g}' for v in repeated)} N given more than "
            "once; give each force once", param_hint="--forces-n",
        )
    return values


#: Most seeds one ensemble runs (each seed is a whole study).
MAX_SEEDS = 1000


def parse_seeds(text: str) -> list[int]:
    """``--seeds``: ``start:stop`` (inclusive) or a comma list of distinct integers >= 0, at
    most :data:`MAX_SEEDS` of them."""
    try:
        if ":" in text:
            start, stop = (int(p) for p in text.split(":"))
            if start < 0 or stop < start:
                raise ValueError
            if stop - start + 1 > MAX_SEEDS:
                raise click.BadParameter(f"{text!r} gives {stop - start + 1} seeds; allowed at "
                                         f"most {MAX_SEEDS}", param_hint="--seeds")  # fmt: skip
            values = list(range(start, stop + 1))
        else:
            values = [int(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise click.BadParameter(f"{text!r}: expected start:stop (e.g. 0:19) or a comma list of "
                                 "integers >= 0", param_hint="--seeds") from None  # fmt: skip
    if not values or any(v < 0 for v in values) or len(set(values)) != len(values):
        raise click.BadParameter(f"{text!r}: expected distinct integers >= 0",
                                 param_hint="--seeds")  # fmt: skip
    if len(values) > MAX_SEEDS:
        raise click.BadParameter(f"{text!r} gives {len(values)} seeds; allowed at most "
                                 f"{MAX_SEEDS}", param_hint="--seeds")  # fmt: skip
    return values


def given(name: str) -> bool:
    """True when the user gave option ``name`` (a click parameter name) on the command line
    (or through the environment), False when it kept its default."""
    source = click.get_current_context().get_parameter_source(name)
    return source not in (None, click.core.ParameterSource.DEFAULT)


def _retried(counts: dict) -> str:
    n = counts.get("retried", 0)
    return f", of which {n} had failed before and were retried" if n else ""


def models_and_tendons(models: str, tendons: str) -> tuple[list[str], list[str]]:
    """``--models`` and ``--tendons`` of a Kirsch study: registered names, each model with at
    least one of the tendons (a note on stderr for the tendon variants a model lacks)."""
    from vexatlab.experiments import kirsch1994 as k94
    from vexatlab.models import registry

    models_l = _csv_choice(models, registry.names(), "--models")
    tendons_l = _csv_choice(tendons, k94.TENDONS, "--tendons")
    for model in models_l:
        supported = registry.get(model).tendons
        if not set(supported) & set(tendons_l):
            raise click.BadParameter(
                f"model {model!r} has none of the tendons {','.join(tendons_l)} (it has "
                f"{', '.join(supported)})", param_hint="--tendons"
            )
        skipped = [t for t in tendons_l if t not in supported]
        if skipped:
            click.echo(
                f"note: model {model!r} has no {', '.join(skipped)} tendon variant; those "
                "trials are not run", err=True
            )
    return models_l, tendons_l


def _csv_choice(text: str, allowed: tuple[str, ...], hint: str) -> list[str]:
    values = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in values if v not in allowed]
    if bad or not values:
        raise click.BadParameter(
            f"{text!r}: allowed a comma list of {', '.join(allowed)}", param_hint=hint
        )
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        raise click.BadParameter(
            f"{text!r}: {', '.join(repeated)} given more than once", param_hint=hint
        )
    return values


@click.command(name="study")
@model_file_option
@click.argument("name", type=click.Choice(["kirsch1994"]))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output folder (created; an existing study there is resumed).")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: all cores; capped at them].")
@click.option("--models", default="vexat,hill", show_default=True,
              help="Comma list of registered models (`vexatlab models list`).")
@click.option("--tendons", default="elastic,rigid", show_default=True,
              help="Comma list: elastic,rigid.")
@click.option("--forces-n", default="2.5:1:11.5", show_default=True,
              help="Nominal forces in N: start:step:stop or a comma list. Given, they are run "
              "as given (N). Not given, the protocol's forces follow the muscle: the cat "
              "soleus protocol's 2.5:1:11.5 N are the same fractions (0.116-0.535) of the "
              "maximum isometric force of a --params muscle (written to the manifest).")
@click.option("--quick", is_flag=True,
              help="Reduced smoke-test set: 2 forces (3.5 and 8.5 N of the cat soleus, scaled "
              "like the full set), elastic tendon (plus the Fig-3 trials); a --forces-n or "
              "--tendons given with it is honoured.")
@reference_data_option
@click.option("--variant", type=click.Choice(["reference", "paper"]), default="reference",
              show_default=True, help="Reproduce the reference code, or the paper text.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the waveform base vector.")
@click.option("--seeds", default=None,
              help="A seed ensemble in place of --seed: start:stop (inclusive, e.g. 0:19) or a "
              "comma list; every table cell as mean, SD and 2.5/97.5 % quantiles over them.")
@click.option("--params", "params_file", type=click.Path(exists=True, dir_okay=False),
              default=None, help="A TOML parameter set used in place of the cat soleus presets: "
              "as written for its own model and tendon; its architecture and its values that "
              "differ from the cat soleus defaults for the other tendon and models (a warning "
              "names the values a model cannot use). The default forces follow its maximum "
              "isometric force; a comparison with the cat soleus data is labelled.")
@click.option("--vexat-initialiser", type=click.Choice(["greedy", "equilibrium"]), default=None,
              help="Elastic-tendon VEXAT start state: the reference's greedy halving search "
              "(reference variant; it locks onto a slack tendon from ~8.5 N up, as the "
              "published runs did) or the exact equilibrium (paper variant).")
@click.option("--progress/--no-progress", default=True, show_default=True)
@progress_options
def command(name, out_dir, jobs, models, tendons, forces_n, quick, reference_data, variant,
            seed, seeds, params_file, vexat_initialiser, progress) -> None:
    """Run a batch study. NAME: kirsch1994 (paper Tables 4, 5 and Figs 5-8, 16)."""
    from vexatlab.experiments import kirsch1994 as k94
    from vexatlab.experiments.kirsch1994_study import determinacy_warning, run_study
    from vexatlab.refdata import ReferenceDataError

    models_l, tendons_l = models_and_tendons(models, tendons)
    forces = parse_forces(forces_n)
    # an option the user gave is honoured, with or without --quick (which only chooses the
    # forces and the tendons the user left at their defaults)
    forces_arg = forces if given("forces_n") else None
    tendons_arg = tendons_l if given("tendons") else None
    seed_list = parse_seeds(seeds) if seeds is not None else None
    if seed_list is not None and given("seed"):
        raise click.UsageError("give --seed or --seeds, not both")
    if params_file:
        try:
            k94.check_params_file(str(Path(params_file).resolve()), models_l)
            run_tendons = tendons_arg or (["elastic"] if quick else list(k94.TENDONS))
            for line in k94.params_file_use(params_file, models_l, run_tendons):
                click.echo(line, err=True)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--params") from None
    try:
        manifest = run_study(
            out_dir,
            models=models_l,
            tendons=tendons_arg,
            forces_N=forces_arg,
            quick=quick,
            jobs=resolve_jobs(jobs),
            seed=seed,
            seeds=seed_list,
            variant=variant,
            reference_data=reference_data,
            params_file=str(Path(params_file).resolve()) if params_file else None,
            vexat_initialiser=vexat_initialiser,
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
    c = manifest["counts"]
    click.echo(
        f"kirsch1994: {c['total']} trials ({c['cached']} from cache, {c['computed']} computed"
        f"{_retried(c)}), "
        f"{c['ok']} ok, {c['failed']} failed, {manifest['wall_s']:.1f} s -> {out_dir}/report.html"
    )
    exit_if_trials_failed(c, "trials")
