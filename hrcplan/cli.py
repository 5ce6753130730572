"""The ``hrcplan`` command line. Each command is thin: parse -> library call -> emit.

Command modules under :mod:`hrcplan.commands` each expose ``register(app, groups)``; plugins add
theirs through the entry-point group ``hrcplan.commands`` (a ``register`` function each).
A user's mistake raises :class:`~hrcplan.errors.InputError`, which click shows as one line, exit code 2.
"""

from __future__ import annotations

from importlib.metadata import entry_points

import typer

from hrcplan import __version__
from hrcplan.commands import compare, core, planning, prediction, simulate, view

COMMANDS_GROUP = "hrcplan.commands"
app = typer.Typer(
    name="hrcplan",
    help="Human-aware motion planning for a robot arm sharing a workstation with a person.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # errors as one plain line on stderr, not a box
    context_settings={"help_option_names": ["-h", "--help"]},  # inherited by every command and group
)
groups = {
    "dataset": typer.Typer(help="Make datasets: synthetic human motions, expert paths.", no_args_is_help=True),
    "train": typer.Typer(help="Train the predictor or the graph planner.", no_args_is_help=True),
    "eval": typer.Typer(help="Evaluate trained models.", no_args_is_help=True),
}
for name, group in groups.items():
    app.add_typer(group, name=name)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hrcplan {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    """Human-aware motion planning for a robot arm sharing a workstation with a person."""


for module in (core, planning, prediction, compare, simulate, view):
    module.register(app, groups)
for entry in entry_points(group=COMMANDS_GROUP):  # plugins' own commands, e.g. `train planner`
    entry.load()(app, groups)


def main() -> None:
    """Console-script entry point."""
    app()
