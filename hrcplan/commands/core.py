"""Core commands: schema, validate, check."""

from __future__ import annotations

from pathlib import Path

import typer

from hrcplan import workspace as wsmod
from hrcplan.io import console, emit_json


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("schema")(schema)
    app.command("validate")(validate)


def schema() -> None:
    """Print the JSON Schema of workspace files."""
    emit_json(wsmod.json_schema())


def validate(path: Path = typer.Argument(..., help="workspace YAML file")) -> None:
    """Check a workspace file; exit 2 with one line naming the key and problem if it is bad."""
    ws = wsmod.load(path)
    emit_json({"schema": "hrcplan.validate/1", "file": str(path), "valid": True, "name": ws.name})
    console.print(f"[green]ok[/green] {path}")
