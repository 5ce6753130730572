"""Core commands: schema, validate, check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from hrcplan import workspace as wsmod
from hrcplan.errors import InputError
from hrcplan.io import console, emit_json
from hrcplan.scene import load_scene


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("schema")(schema)
    app.command("validate")(validate)
    app.command("check")(check)


def parse_q(text: str, option: str = "--q") -> list[float]:
    """A comma-separated joint vector (rad) from the command line."""
    try:
        return [float(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise InputError(f"expected comma-separated numbers, got {text!r}", key=option) from None


def schema() -> None:
    """Print the JSON Schema of workspace files."""
    emit_json(wsmod.json_schema())


def validate(path: Path = typer.Argument(..., help="workspace YAML file")) -> None:
    """Check a workspace file: its keys, values, robot, joint vectors and that start and goal are free."""
    ws = wsmod.load(path)
    scene = load_scene(ws)
    emit_json({"schema": "hrcplan.validate/1", "file": str(path), "valid": True, "name": ws.name,
               "robot": scene.robot.name, "dof": scene.robot.dof, "joints": list(scene.robot.model.names[1:]),
               "obstacles": len(ws.obstacles),
               "human": ws.human is not None})
    console.print(f"[green]ok[/green] {path}")


def check(path: Path = typer.Argument(..., help="workspace YAML file"),
          q: str = typer.Option(None, "--q", help="joint configuration 'q1,...,q6' in rad (default: the task's start)"),
          no_human: bool = typer.Option(False, "--no-human", help="leave the person's arm out")) -> None:
    """Collision-check one configuration against the workspace, the person's arm at its current pose.

    Reports the colliding pairs (real meshes), the clearance to the world (obstacles and the
    person, margin included) with its closest pair, and apart the robot's self-clearance."""
    ws = wsmod.load(path)
    scene = load_scene(ws, human="none" if no_human else "current", check_task=False)
    config = np.asarray(parse_q(q) if q is not None else ws.task.start, float)
    lo, hi = scene.robot.lower, scene.robot.upper
    if len(config) != scene.robot.dof:
        raise InputError(f"expected {scene.robot.dof} joint values, got {len(config)}", key="--q")
    if not np.all(np.isfinite(config)) or np.any(config < lo) or np.any(config > hi):
        raise InputError("joint values must be finite and inside the joint limits", key="--q")
    report = scene.checker.check(config)
    room = scene.checker.clearances(config)
    emit_json({"schema": "hrcplan.check/1", "q": config, "in_collision": report.in_collision,
               "pairs": [list(p) for p in report.pairs],
               "clearance_m": room.world_m, "closest_pair": list(room.world_pair) if room.world_pair else None,
               "self_clearance_m": room.self_m,
               "closest_self_pair": list(room.self_pair) if room.self_pair else None})
