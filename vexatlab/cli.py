"""The ``vexatlab`` command line.

Each command lives in its own module under :mod:`vexatlab.commands` and is imported only when it
is invoked (or when ``--help`` lists it), so ``vexatlab --help`` stays fast and a broken optional
command cannot take the others down.
"""

from __future__ import annotations

import importlib

import click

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
    "study": (f"{_PKG}.study", "command", "Run a batch study (kirsch1994)."),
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

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return None
        module_name, attr, _ = COMMANDS[cmd_name]
        module = importlib.import_module(module_name)
        return getattr(module, attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, help_text) for name, (_, _, help_text) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup)
@click.version_option(package_name="vexatlab")
def main() -> None:
    """vexatlab: measure and compare the mechanical impedance of muscle models.

    VEXAT and Hill musculotendon models, stochastic length perturbations, Welch
    frequency responses, spring-damper fits (Millard, Franklin & Herzog, eLife 2023).
    """


if __name__ == "__main__":  # pragma: no cover
    main()
