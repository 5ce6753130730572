"""The Python API behind :mod:`hrcplan`: load a workspace, plan in it, predict the person's arm.

These functions run the same sequence as the CLI (``workspace.load`` -> ``scene.load_scene`` ->
``planning.PlanningProblem`` -> ``planning.solve``, the core re-validating every path), and return
plain objects a notebook can inspect. Import them from :mod:`hrcplan`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from hrcplan.human.predictor import ArmPrediction
    from hrcplan.planning import Outcome, Planner
    from hrcplan.scene import Scene
    from hrcplan.timing import TimedPath
    from hrcplan.workspace import Workspace


def load_workspace(path: str | Path) -> "Workspace":
    """Read and validate a workspace YAML file (``"-"``: standard input).

    Raises :class:`hrcplan.errors.InputError` naming the file, key and line of any problem.
    """
    from hrcplan import workspace

    return workspace.load(path)


@dataclass
class Plan:
    """The outcome of :func:`plan`.

    Attributes
    ----------
    planner : str
        The planner's name (the registered name it was asked for by).
    path : numpy.ndarray
        Waypoints (L, dof), rad, from start to goal; (0, dof) if the planner found none.
    success : bool
        The planner found a path *and* the core's checker validated it (at half the workspace's
        resolution, against the obstacles and every arm pose in play).
    validated : bool
        The core's verdict on the path alone; ``validation_error`` says why not.
    metrics : dict
        ``planning_time_s``, ``ee_path_length_m`` (end-effector travel, NaN without a valid path),
        ``joint_path_length_rad``, ``waypoints``; with prediction also
        ``min_clearance_to_predicted_samples_m`` (>= 0: the safety margin kept to every sample).
    stats : dict
        The planner's own statistics.
    seed : int
        The seed the planner ran with.
    scene : hrcplan.scene.Scene
        Robot, checker, start and goal the plan was made in (for :meth:`trajectory`).
    outcome : hrcplan.planning.Outcome
        The planner's result with the core's validation and measures.
    with_prediction : bool
        Whether the predicted arm was avoided too.
    prediction : dict or None
        With prediction: ``samples_k``, ``steps`` (predicted steps kept), ``horizon_s``, ``cut``
        (the scene's :attr:`~hrcplan.scene.Scene.prediction_cut`: why the horizon was shortened, or None),
        ``interval_variant`` (the calibration whose radius is used: "combined" pooled,
        "combined_by_state" or "combined_state_and_pooled") and ``capsule_radius_m`` (steps, 2): how far the checker widens the
        upper-arm and forearm capsules about the mean pose at each kept step, the
        ``capsule_radius_m`` that ``hrcplan predict`` reports.
    planner_weights : str or path or None
        The trained weights the planner was made with, if any.
    trajectory_file : dict or None
        With ``trajectory=`` and a validated path: the ``file`` written, its ``duration_s`` and ``points``.
    """

    planner: str
    path: np.ndarray
    success: bool
    validated: bool
    validation_error: str | None
    metrics: dict[str, Any]
    stats: dict[str, Any]
    seed: int
    scene: "Scene" = field(repr=False)
    outcome: "Outcome" = field(repr=False)
    with_prediction: bool = False
    prediction: dict[str, Any] | None = None
    planner_weights: str | Path | None = None
    trajectory_file: dict[str, Any] | None = None

    def trajectory(self, rate_hz: float | None = None, acceleration_rad_s2: float | None = None,
                   velocity_scale: float = 1.0) -> "TimedPath":
        """The path timed within the robot's URDF velocity limits (times ``velocity_scale``) and
        ``acceleration_rad_s2`` (default :data:`hrcplan.timing.DEFAULT_ACCELERATION_RAD_S2`), sampled
        at ``rate_hz`` (default 100 Hz) plus each waypoint's arrival: see :mod:`hrcplan.timing`."""
        from hrcplan import timing
        from hrcplan.errors import InputError

        if not self.success:
            raise InputError("no validated path to time", key="path")
        limits = timing.robot_limits(self.scene.robot, acceleration_rad_s2 or timing.DEFAULT_ACCELERATION_RAD_S2,
                                     velocity_scale)
        return timing.sample(self.scene.robot, self.path, limits, rate_hz or timing.DEFAULT_RATE_HZ)

    def document(self) -> dict[str, Any]:
        """The ``hrcplan.plan/1`` JSON document ``hrcplan plan`` prints."""
        from hrcplan.queries import plan_document

        doc = plan_document(self.planner, self.seed, self.outcome)
        if self.planner_weights is not None:
            doc["planner_weights"] = self.planner_weights
        doc["with_prediction"] = self.with_prediction
        if self.prediction is not None:
            doc["prediction"] = self.prediction
        if "min_clearance_to_predicted_samples_m" in self.metrics:
            doc["min_clearance_to_predicted_samples_m"] = self.metrics["min_clearance_to_predicted_samples_m"]
        if self.trajectory_file is not None:
            doc["trajectory"] = self.trajectory_file
        return doc


def plan(ws: "Workspace | str | Path", planner: "str | Planner | None" = None, seed: int | None = None,
         with_prediction: bool = False, time_limit_s: float | None = None, samples: int = 5,
         human: bool = True, cost_threshold_m: float | None = None,
         planner_weights: str | Path | None = None, trajectory: str | Path | None = None,
         rate_hz: float | None = None, acceleration_rad_s2: float | None = None,
         velocity_scale: float = 1.0) -> Plan:
    """Plan from the workspace's start to its goal: what ``hrcplan plan`` runs.

    Parameters
    ----------
    ws : Workspace or path
        A workspace from :func:`load_workspace`, or its file (``"-"``: standard input).
    planner : str or Planner, optional
        A registered planner's name (see :func:`planners`; default ``hrcplan.settings.DEFAULT_PLANNER``,
        the graph planner unless ``HRCPLAN_PLANNER`` names another) or any object following the
        :class:`hrcplan.Planner` protocol.
    seed : int, optional
        Planner (and predictor) seed; default the workspace's ``planning.seed``.
    with_prediction : bool
        Avoid the person's arm now *and* the shipped predictor's ``samples`` Monte Carlo samples of
        the next 2 s (loads torch); else the arm at its current pose only.
    time_limit_s : float, optional
        Planning time limit, s; default the workspace's ``planning.time_limit_s``.
    samples : int
        Monte Carlo samples K with ``with_prediction``.
    human : bool
        False leaves the person out (cannot be combined with ``with_prediction``).
    cost_threshold_m : float, optional
        Anytime planners (RRT*, BFMT*) stop once their end-effector path is this short, m.
    planner_weights : str or path, optional
        Trained weights for a registered planner that takes them (the graph planner: a folder from
        ``hrcplan train planner``).
    trajectory : str or path, optional
        Also write the validated path's timed joint trajectory here (atomically): the
        ``hrcplan.trajectory/1`` JSON document, or CSV for a ``.csv`` name (see :mod:`hrcplan.timing`).
    rate_hz : float, optional
        The trajectory's sampling rate, Hz (default :data:`hrcplan.timing.DEFAULT_RATE_HZ`).
    acceleration_rad_s2 : float, optional
        The trajectory's joint acceleration limit, rad/s^2 (default
        :data:`hrcplan.timing.DEFAULT_ACCELERATION_RAD_S2`).
    velocity_scale : float
        Fraction (0, 1] of the URDF's joint velocity limits the trajectory keeps to.

    Bad input (workspace, planner, weights, limits) raises :class:`hrcplan.errors.InputError` before
    any planning.
    """
    from hrcplan import planning, timing
    from hrcplan.errors import InputError
    from hrcplan.io import atomic_write_text
    from hrcplan.scene import load_scene, predicted_arm

    if with_prediction and not human:
        raise InputError("give either human=False or with_prediction=True", key="with_prediction")
    rate_hz = timing.check_rate(timing.DEFAULT_RATE_HZ if rate_hz is None else rate_hz)
    planner = planning.DEFAULT_PLANNER if planner is None else planner
    if isinstance(planner, str):
        planning.check_weights(planner_weights, [planner])
        chosen = planning.get_planner(planner, planner_weights)
    else:
        chosen = planner
    if not isinstance(chosen, planning.Planner):
        raise InputError("not a planner: it needs name, description and plan(problem)", key="planner")
    ws = ws if not isinstance(ws, (str, Path)) else load_workspace(ws)
    seed = ws.planning.seed if seed is None else int(seed)
    predictor, arm = None, ("current" if human else "none")
    if with_prediction:
        from hrcplan.human.predictor import load_shipped

        predictor = load_shipped()
        arm = predicted_arm(ws, samples, seed, predictor)
    scene = load_scene(ws, human=arm)
    limits = None if trajectory is None else timing.robot_limits(
        scene.robot, timing.DEFAULT_ACCELERATION_RAD_S2 if acceleration_rad_s2 is None else acceleration_rad_s2,
        velocity_scale)
    problem = planning.PlanningProblem(scene.checker, scene.start, scene.goal,
                                       ws.planning.time_limit_s if time_limit_s is None else time_limit_s,
                                       seed, cost_threshold_m, ws.planning.resolution_rad)
    outcome = planning.solve(chosen, problem)
    metrics = {"planning_time_s": outcome.result.planning_time_s, "ee_path_length_m": outcome.ee_path_length_m,
               "joint_path_length_rad": outcome.joint_path_length_rad, "waypoints": outcome.waypoints}
    prediction = None
    if with_prediction:
        envelope = scene.checker.human.envelope()  # what the checker widens each predicted step's capsules by
        prediction = {"samples_k": samples, "steps": scene.checker.human.steps - 1,
                      "horizon_s": float(scene.checker.human.times_s[-1]), "cut": scene.prediction_cut,
                      "interval_variant": (predictor.calibration or {}).get("variant"),
                      "capsule_radius_m": envelope.extra_radius[1:].tolist()}
        if outcome.success:
            metrics["min_clearance_to_predicted_samples_m"] = planning.sample_clearance(scene.checker, problem,
                                                                                        outcome.result.path)
    written = None
    if trajectory is not None and outcome.success:
        timed = timing.sample(scene.robot, outcome.result.path, limits, rate_hz)
        atomic_write_text(trajectory, timing.render(timed, Path(trajectory)))
        written = {"file": trajectory, "duration_s": timed.duration_s, "points": len(timed.times_s)}
    name = planner if isinstance(planner, str) else getattr(chosen, "name", str(planner))
    return Plan(name, np.asarray(outcome.result.path, float), outcome.success, outcome.validation.valid,
                outcome.validation.reason, metrics, dict(outcome.result.stats), seed, scene, outcome,
                with_prediction, prediction, planner_weights, written)


def predict(ws: "Workspace | str | Path | np.ndarray", samples: int = 5, seed: int = 0,
            model: str | Path | None = None) -> "ArmPrediction":
    """Predict the person's arm over the next 2 s with Monte Carlo dropout (loads torch).

    Parameters
    ----------
    ws : Workspace, path or numpy.ndarray
        A workspace with a person (its observed 2 s ending at ``human.motion.at_s``, reconstructed
        with its arm lengths), or an observation: joints (50, 3, 3) m, shoulder, elbow, wrist, 25 Hz.
    samples : int
        Monte Carlo samples K.
    seed : int
        Dropout seed: the same seed gives the same samples.
    model : str or path, optional
        A predictor folder from ``hrcplan train predictor``; default the shipped one.

    Returns
    -------
    hrcplan.human.predictor.ArmPrediction
        ``joints`` (K, M, 3, 3) m, ``mean`` and ``variance`` (M, 6) of the bone vectors, ``dt_s``.
    """
    from hrcplan.human.predictor import load_model

    predictor = load_model(model)
    if isinstance(ws, np.ndarray):
        return predictor.predict(ws, samples, seed)
    from hrcplan.human.motions import observation
    from hrcplan.workspace import key_error

    ws = ws if not isinstance(ws, (str, Path)) else load_workspace(ws)
    if ws.human is None:
        raise key_error(ws, ("human",), "prediction needs a person in the workspace")
    h = ws.human
    return predictor.predict(observation(h), samples, seed, lengths=(h.upper_arm_length, h.forearm_length))


def planners() -> list[dict[str, Any]]:
    """Every installed planner: name, distribution, version, one-line description."""
    from hrcplan import planning

    return planning.describe()
