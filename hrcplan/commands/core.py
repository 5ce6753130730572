"""Core commands: schema, validate, check."""

from __future__ import annotations

from pathlib import Path

import typer

from hrcplan import workspace as wsmod
from hrcplan.commands import options
from hrcplan.io import console, emit_json
from hrcplan.scene import check_report, validation_report


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("schema")(schema)
    app.command("validate")(validate)
    app.command("check")(check)


def schema() -> None:
    """Print the JSON Schema of workspace files (its "schema" key names this document, as in every command)."""
    emit_json({"schema": "hrcplan.schema/1", **wsmod.json_schema()})


def validate(path: Path = typer.Argument(..., help="workspace YAML file ('-': standard input)")) -> None:
    """Check a workspace file: its keys, values, robot, joint vectors and that start and goal are free."""
    emit_json(validation_report(path))
    console.print(f"[green]ok[/green] {path}")


def check(path: Path = typer.Argument(..., help="workspace YAML file ('-': standard input)"),
          q: str = typer.Option(None, "--q", callback=options.joint_values,
                                help="joint configuration 'q1,...,q6' in rad (default: the task's start)"),
          no_human: bool = typer.Option(False, "--no-human", help="leave the person's arm out")) -> None:
    """Collision-check one configuration against the workspace, the person's arm at its current pose.

    Reports the colliding pairs (real meshes), the clearance to the world (obstacles and the
    person, margin included) with its closest pair, and apart the robot's self-clearance."""
    emit_json(check_report(path, q, human=not no_human))
