"""``vexatlab models list | show NAME | check NAME|PATH.py | template NAME``.

``list`` prints every registered model: name, where it comes from (built in, an installed
entry point, a ``--model-file``), tendons, states (per tendon), whether it has activation
dynamics, and the keys of its parameter file. ``show NAME`` prints the model's description and
every parameter of its default set with units. ``check NAME|PATH.py`` runs the conformance
suite (:mod:`vexatlab.conformance`): one line per check, exit status 3 when a check
fails. ``--json`` gives the same as JSON for scripts. An unknown NAME is a one-line error with
exit status 2.
"""

from __future__ import annotations

import json
import math
import sys

import click

from vexatlab.commands._errors import EXIT_TRIALS_FAILED
from vexatlab.commands._runs import load_model_files, model_file_option
from vexatlab.models import ModelError, registry


def _model_record(name: str) -> dict:
    m = registry.get(name)
    return {
        "name": m.name,
        "title": m.title,
        "origin": registry.origin(name),
        "description": m.description,
        "tendons": list(m.tendons),
        "states": {t: list(m.state_names(t)) for t in m.tendons},
        "activation_dynamics": bool(m.has_activation_dynamics),
        "analytic_jacobian": bool(m.has_analytic_jacobian),
        "parameter_schema": m.parameter_type.__name__,
        "parameter_file_keys": list(m.parameter_file_keys),
        "options": dict(m.options),
        "presets": list(m.presets),
        "outputs": list(m.output_names),
    }


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _fail(message: str) -> None:
    click.echo(f"Error: {message}", err=True)
    sys.exit(2)


def _model_and_tendon(name: str, tendon: str | None):
    """The registered model ``name`` and a tendon it supports (default: its first)."""
    try:
        m = registry.get(name)
    except ModelError as exc:
        _fail(str(exc))
    tendon = tendon or m.tendons[0]
    if tendon not in m.tendons:
        _fail(f"--tendon = {tendon!r}; model {name!r} allows {', '.join(m.tendons)}")
    return m, tendon


@click.group(name="models")
def command() -> None:
    """List the registered muscle models, or show one's parameters."""


@command.command(name="list")
@model_file_option
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def list_models(as_json: bool) -> None:
    """Every registered model: name, tendons, states, parameter file keys."""
    records = [_model_record(n) for n in registry.names()]
    if as_json:
        click.echo(json.dumps(records, indent=2))
        return
    for r in records:
        click.echo(f"{r['name']}: {r['description']}")
        click.echo(f"  from: {r['origin']}")
        click.echo(f"  tendons: {', '.join(r['tendons'])}")
        for tendon, states in r["states"].items():
            click.echo(f"  states ({tendon}): {', '.join(states) or 'none'}")
        click.echo(f"  activation dynamics: {'yes' if r['activation_dynamics'] else 'no'}")
        click.echo(
            f"  parameter file ({r['parameter_schema']}): {', '.join(r['parameter_file_keys'])}"
        )


@command.command(name="show")
@model_file_option
@click.argument("name")
@click.option("--tendon", default=None, help="Tendon variant of the default set shown.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def show_model(name: str, tendon: str | None, as_json: bool) -> None:
    """A model's description and the parameters of its default set, with units."""
    m, tendon = _model_and_tendon(name, tendon)
    params = m.default_parameters(tendon)
    rows = m.parameter_rows(params)
    if as_json:
        record = _model_record(name) | {
            "default_parameters": getattr(params, "name", None),
            "tendon": tendon,
            "parameters": [{"name": k, "value": _json_value(v), "unit": u} for k, v, u in rows],
        }
        click.echo(json.dumps(record, indent=2))
        return
    click.echo(f"{m.name}: {m.description}")
    click.echo(f"default parameters ({tendon} tendon): {getattr(params, 'name', '')}")
    if m.presets:
        click.echo(f"presets (vexatlab simulate --preset NAME): {', '.join(m.presets)}")
    width = max(len(k) for k, _, _ in rows)
    for key, value, unit in rows:
        text = f"{value!r}" if not isinstance(value, str) else value
        click.echo(f"  {key:<{width}}  {text}{'  [' + unit + ']' if unit else ''}")


@command.command(name="template")
@model_file_option
@click.argument("name")
@click.option("--out", "out_path", required=True, type=click.Path(dir_okay=False),
              help="TOML file to write (the model's default set, to edit).")  # fmt: skip
@click.option("--tendon", default=None, help="Tendon variant of the default set.")
def template_model(name: str, out_path: str, tendon: str | None) -> None:
    """Write a model's default parameter set as a TOML file to edit (for --params)."""
    from pathlib import Path

    m, tendon = _model_and_tendon(name, tendon)
    path = Path(out_path)
    if path.exists():
        _fail(f"--out = {out_path!r} exists; not overwriting it")
    try:
        m.default_parameters(tendon).to_toml(path)
    except OSError as exc:
        _fail(f"--out = {out_path!r} cannot be written ({exc.strerror})")
    click.echo(f"wrote {path} ({name}, {tendon} tendon defaults)")


@command.command(name="check")
@model_file_option
@click.argument("target", metavar="NAME|PATH.py")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the random states and parameter sets.")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def check_model(target: str, seed: int, as_json: bool) -> None:
    """Run the conformance suite on a registered model or a model file: one line per check;
    exit status 3 when one fails."""
    from vexatlab.conformance import run_checks

    name = target
    if target.endswith(".py"):
        before = set(registry.names())
        load_model_files([target])
        new = [n for n in registry.names() if n not in before]
        if new:
            name = new[0]
        else:
            from vexatlab.models.plugins import import_model_file

            name = import_model_file(target)[0].MODEL.name
    else:
        _model_and_tendon(name, None)
    results = run_checks(name, seed=seed)
    failed = [r for r in results if r.status == "fail"]
    if as_json:
        click.echo(json.dumps([r.__dict__ for r in results], indent=2))
    else:
        click.echo(f"{name} ({registry.origin(name)}):")
        for r in results:
            click.echo(f"  {r.line()}")
        click.echo(f"{name}: {len(results) - len(failed)} of {len(results)} checks passed or "
                   f"skipped, {len(failed)} failed")  # fmt: skip
    if failed:
        sys.exit(EXIT_TRIALS_FAILED)
