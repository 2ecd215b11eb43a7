"""The ``vexatlab`` command line.

Each command lives in its own module under :mod:`vexatlab.commands` and is imported only when it
is invoked (or when ``--help`` lists it), so ``vexatlab --help`` stays fast and a broken optional
command cannot take the others down.
"""

from __future__ import annotations

import importlib

import click

from vexatlab.commands._errors import (
    EXIT_INTERRUPTED,
    USER_ERRORS,
    InputError,
    debug_enabled,
    describe_error,
)

# command name -> (module, attribute, one-line help used when listing)
_PKG = "vexatlab.commands"
COMMANDS: dict[str, tuple[str, str, str]] = {
    "curves": (f"{_PKG}.curves", "command", "Tabulate and plot a parameter set's curves."),
    "perturb": (f"{_PKG}.perturb", "command", "Generate the stochastic length waveforms."),
    "simulate": (f"{_PKG}.simulate", "command", "Simulate one trial and write its CSV."),
    "sysid-ensemble": (
        f"{_PKG}.sysid_cmd",
        "ensemble_command",
        "Time-varying K(t), B(t) of an ensemble of realisations.",
    ),
    "sysid": (f"{_PKG}.sysid_cmd", "command", "Frequency response and K, B fit of a recording."),
    "paper": (f"{_PKG}.paper", "command", "Everything the paper reports, in one folder."),
    "sweep": (f"{_PKG}.sweep", "command", "K/F, beta/F, VAF over a grid of model parameters."),
    "study": (f"{_PKG}.study", "command", "Run a batch study (kirsch1994)."),
    "compare": (f"{_PKG}.compare", "command", "Run one protocol on several models; rank them."),
    "experiment": (f"{_PKG}.experiment", "command", "Run a benchmark experiment."),
    "report": (f"{_PKG}.report", "command", "(Re)build report.html from results on disk."),
    "fit": (f"{_PKG}.fit", "command", "Fit model parameters to experimental data (App. B)."),
    "muscle": (f"{_PKG}.muscle", "command", "Build a parameter set for your own muscle."),
    "models": (f"{_PKG}.models", "command", "List the registered models; show one's parameters."),
}


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(COMMANDS)

    def resolve_command(self, ctx: click.Context, args: list[str]):  # noqa: ANN201
        """Register the ``--model-file`` models first: a command module's choices of models
        are complete when it is imported."""
        from vexatlab.commands._runs import load_model_files, model_files_in

        files = model_files_in(args[1:])
        if files and args and args[0] in COMMANDS:
            load_model_files(files)
        return super().resolve_command(ctx, args)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return None
        module_name, attr, _ = COMMANDS[cmd_name]
        module = importlib.import_module(module_name)
        return getattr(module, attr)

    def invoke(self, ctx: click.Context):  # noqa: ANN201 - click's signature
        """Run the command; turn an error a user or the OS can cause into one line, exit 2."""
        try:
            return super().invoke(ctx)
        except (click.exceptions.ClickException, click.exceptions.Exit, click.exceptions.Abort):
            raise
        except KeyboardInterrupt:
            click.echo("\nInterrupted: finished trials are kept; rerun to resume.", err=True)
            ctx.exit(EXIT_INTERRUPTED)
        except USER_ERRORS as exc:
            if debug_enabled(ctx):
                raise
            raise InputError(
                f"{describe_error(exc)}  [{type(exc).__name__}; --debug or VEXATLAB_DEBUG=1 "
                "shows the traceback]"
            ) from None

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, help_text) for name, (_, _, help_text) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup)
@click.version_option(package_name="vexatlab")
@click.option("--debug", is_flag=True,
              help="Show the full traceback of an error (also: VEXATLAB_DEBUG=1).")
def main(debug: bool) -> None:
    """vexatlab: measure and compare the mechanical impedance of muscle models.

    The VEXAT, Hill, EHTM and De Groote 2016 musculotendon models and any model you
    register (`vexatlab models list`), stochastic length perturbations, Welch frequency
    responses, impulse responses and spring-damper fits (Millard, Franklin & Herzog, eLife
    2023), compared on the experimenters' protocols.

    Exit status: 0 all good; 2 bad input or an OS error (one line on stderr); 3 the run
    completed but some trials failed; 130 interrupted; 1 an internal error (a bug).
    """


if __name__ == "__main__":  # pragma: no cover
    main()
