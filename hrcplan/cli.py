"""The ``hrcplan`` command line. Each command is thin: parse -> library call -> emit.

Command modules under :mod:`hrcplan.commands` each expose ``register(app, groups)``; plugins add
theirs through the entry-point group ``hrcplan.commands`` (a ``register`` function each).

Exit codes: 0 done; 1 ran but found no solution; 2 bad input or usage (one line
``hrcplan: error: FILE: KEY: PROBLEM`` on stderr); 3 an internal error, a bug (one line; ``--debug``
or ``HRCPLAN_DEBUG=1`` prints the traceback too); 130 interrupted; 141 stdout closed by its reader.
"""

from __future__ import annotations

import os
import sys
import traceback
import warnings
from importlib.metadata import entry_points
from typing import Any, Sequence

import typer
from typer._click import exceptions as click_exc
from typer.core import TyperGroup

from hrcplan import __version__
from hrcplan.commands import compare, core, planning, prediction, simulate, view
from hrcplan.errors import InputError, printable

COMMANDS_GROUP = "hrcplan.commands"
EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 2, 3, 130, 141


def _error(text: str) -> None:
    print(f"hrcplan: error: {text}", file=sys.stderr, flush=True)


def _usage_line(exc: click_exc.UsageError) -> str:
    """A click usage error as ``OPTION: PROBLEM`` (click names the option inside its message)."""
    message = printable(exc.format_message())
    param = getattr(exc, "param", None)
    if param is not None and getattr(param, "opts", None):
        return f"{max(param.opts, key=len)}: {message}"
    return message


class ErrorsAsOneLine(TyperGroup):
    """The root group: whatever a command raises ends as one line on stderr and an exit code."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True, **extra: Any) -> Any:
        args = list(sys.argv[1:] if args is None else args)
        debug = "--debug" in args or os.environ.get("HRCPLAN_DEBUG", "") not in ("", "0")
        caught: list[warnings.WarningMessage] = []
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("default")
                rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
            code = rv if isinstance(rv, int) else 0
        except InputError as exc:
            _error(exc.one_line())
            code = EXIT_BAD_INPUT
        except click_exc.NoArgsIsHelpError as exc:  # a bare group: its help, on stderr
            print(exc.format_message(), file=sys.stderr)
            code = EXIT_BAD_INPUT
        except click_exc.UsageError as exc:
            _error(_usage_line(exc))
            code = EXIT_BAD_INPUT
        except click_exc.ClickException as exc:  # e.g. a file option click could not open
            _error(printable(exc.format_message()))
            code = EXIT_BAD_INPUT
        except (typer.Abort, KeyboardInterrupt):
            _error("interrupted")
            code = EXIT_INTERRUPTED
        except BrokenPipeError:  # stdout closed by the reader (`| head`): nothing left to say
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
            code = EXIT_BROKEN_PIPE
        except MemoryError:
            _error("out of memory (the input asks for more work than this machine holds)")
            code = EXIT_INTERNAL
        except Exception as exc:  # a bug: one line, the traceback with --debug
            if debug:
                traceback.print_exc()
            _error(f"internal error (a bug; --debug shows the traceback): {type(exc).__name__}: "
                   f"{printable(str(exc).splitlines()[0] if str(exc) else '')}")
            code = EXIT_INTERNAL
        if code in (0, 1):  # a run that finished may have a word to add; a refused one says only why
            for message in dict.fromkeys(printable(w.message).split("\n")[0] for w in caught or []):
                print(f"hrcplan: warning: {message}", file=sys.stderr)
        if standalone_mode:
            sys.exit(code)
        return code


app = typer.Typer(
    name="hrcplan",
    cls=ErrorsAsOneLine,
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
                                       help="Print the version and exit."),
          debug: bool = typer.Option(False, "--debug", help="On an internal error (exit 3), print the traceback.")
          ) -> None:
    """Human-aware motion planning for a robot arm sharing a workstation with a person."""


for module in (core, planning, prediction, compare, simulate, view):
    module.register(app, groups)
for entry in entry_points(group=COMMANDS_GROUP):  # plugins' own commands, e.g. `train planner`
    entry.load()(app, groups)


def main() -> None:
    """Console-script entry point."""
    app()
