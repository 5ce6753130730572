"""``hrcplan view``: the workspace (and a plan) as an interactive 3D scene in the browser."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from hrcplan import workspace as wsmod
from hrcplan.errors import InputError
from hrcplan.io import atomic_write_text, console, emit_json
from hrcplan.timing import DEFAULT_ACCELERATION_RAD_S2

SCHEMA = "hrcplan.view/1"


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("view")(view)


def view(path: Path = typer.Argument(..., help="workspace YAML file ('-': standard input)"),
         plan: Optional[Path] = typer.Option(None, "--path", help="a plan (hrcplan.plan/1, from `plan --out`) or a "
                                             "trajectory (hrcplan.trajectory/1) to animate"),
         simulation: Optional[Path] = typer.Option(None, "--simulation", help="a simulation (hrcplan.simulate/2, "
                                                   "`simulate`'s stdout) to replay: its trial 0"),
         case: Optional[str] = typer.Option(None, "--case", help="the case of --simulation to replay (default: "
                                            "predicted if simulated, else the last)"),
         out: Optional[Path] = typer.Option(None, "--out", help="write the scene as one self-contained HTML file"),
         serve: bool = typer.Option(False, "--serve", help="serve the scene on http://127.0.0.1:PORT/ until Ctrl-C"),
         port: int = typer.Option(7000, "--port", min=0, max=65535, help="port for --serve (0: any free port)"),
         no_human: bool = typer.Option(False, "--no-human", help="leave the person's arm out"),
         no_prediction: bool = typer.Option(False, "--no-prediction",
                                            help="show the arm now only, not the predicted envelope"),
         samples: int = typer.Option(5, "--samples", min=2, help="Monte Carlo samples K of the predicted arm"),
         seed: Optional[int] = typer.Option(None, "--seed", help="predictor seed (default: the workspace's planning.seed)"),
         max_acceleration: float = typer.Option(DEFAULT_ACCELERATION_RAD_S2, "--max-acceleration",
                                                help="joint acceleration limit of the animation, rad/s^2")) -> None:
    """Draw the robot (its URDF meshes), the obstacles, the person's arm now and the envelope of its
    predicted samples, and with --path the robot moving along the path in real time (URDF velocity
    limits) with its end-effector trace. Drag to orbit, scroll to zoom; the animation's controls are
    under 'Open Controls'."""
    from hrcplan import view as viewmod
    from hrcplan.scene import load_scene, predicted_arm

    if out is None and not serve:
        raise InputError("give --out FILE.html, --serve or both", key="--out")
    ws = wsmod.load(path)
    seed = ws.planning.seed if seed is None else seed
    if plan is not None and simulation is not None:
        raise InputError("give --path or --simulation, not both", key="--simulation")
    if case is not None and simulation is None:
        raise InputError("--case needs --simulation", key="--case")
    waypoints = viewmod.read_path(plan) if plan is not None else None
    if simulation is not None and ws.human is None:
        raise InputError("a simulation needs the workspace's person", path, "human")
    if no_human or ws.human is None or simulation is not None:
        human = "none"
    elif no_prediction:
        human = "current"
    else:
        human = predicted_arm(ws, samples, seed)
    scene = load_scene(ws, human=human, check_task=False)
    if waypoints is not None and waypoints.shape[1] != scene.robot.dof:
        raise InputError(f"expected {scene.robot.dof} joint values per waypoint, got {waypoints.shape[1]}", plan)
    replay = viewmod.read_simulation(simulation, case, scene.robot.dof) if simulation is not None else None
    built = viewmod.build(scene, waypoints, acceleration_rad_s2=max_acceleration, simulation=replay)
    page = viewmod.to_html(built)
    if out is not None:
        atomic_write_text(out, page)
        console.print(f"wrote {out} ({len(page.encode()) / 1e6:.1f} MB)")
    doc = {"schema": SCHEMA, "workspace": str(path), "path_file": plan, "simulation_file": simulation, "out": out, "bytes": len(page.encode()),
           "seed": seed, **built.summary}
    if not serve:
        emit_json(doc)
        return

    def ready(url: str) -> None:
        emit_json({**doc, "url": url})
        console.print(f"serving the scene at {url} (Ctrl-C stops)")

    try:
        viewmod.serve(page, port=port, on_ready=ready)
    except OSError as exc:
        raise InputError(f"cannot listen on 127.0.0.1:{port}: {exc.strerror or exc}", key="--port") from None
