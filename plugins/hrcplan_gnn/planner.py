"""The ``graph`` planner: bidirectional neural planning on the workspace graph (paper Sec. IV-D), made
complete by repair.

1. Neural bidirectional planning: two branches grow from the start and the goal. Each iteration
   one network call (both branches in one batch) proposes, for each branch tip heading to the
   other branch's tip, ``hypotheses`` steps ranked by the network's scores; ``perturbations``
   random steps around the first are added (their spread grows while a branch is stuck). All
   candidates of both branches are checked in one batched call, then each branch takes its
   best-ranked proposal whose motion is valid; a branch none of whose proposals is valid first asks
   the proposer again, toward the other branch's root and a random node of it, and only then
   takes a random candidate, or waits while the other branch moves. A branch whose tips have come no
   nearer for a few iterations keeps to its side of the obstacle: its proposer's steps that get
   nearer first, then those closest to its last direction. When the tips connect in a straight valid
   motion the branches are stitched; when the budget runs out first, they are joined where two of
   their nodes see each other (lazy contraction), and only if none do, both branches are kept and
   the gap between their tips goes to repair.
2. Lazy state contraction and seeded random shortcuts; a shortcut path that only the core's finer
   check rejects is shortcut again at that resolution, so no repair is needed for it (a repair
   makes the path not neural-only).
3. Neural re-planning: every infeasible segment (such a gap) is re-planned, again
   bidirectionally, between its ends (invalid waypoints are dropped first).
4. Classical fallback: what is still infeasible is planned by an OMPL plugin found through the
   registry (RRT-Connect), a gap inside the path in half the time left; if that fails (a gap's end
   can lie where the fallback cannot get out), the whole query in the rest, so the planner is
   complete as far as its fallback is.

Every phase respects ``problem.time_limit_s`` (:mod:`hrcplan_gnn.deadline`): all checks go through a
:class:`~hrcplan_gnn.deadline.TimedValidity` that answers "not proven valid" once the time is up, the
fallback gets only the time left, and a plan the time limit stopped fails honestly, its ``stats``
saying ``time_limit_reached`` and the phase it stopped in (``time_limit_phase``).

``stats`` say honestly who made the path: ``trivial`` (the straight line was free: no network
call); ``neural_only`` (the branches connected, nothing needed repair, and every step came from the
proposer: the network's hypotheses, or in the ablation the straight step); ``neural_only_with_random``
(the same but random steps allowed: the measure before issue 12's fix, which counted random sampling
as the network's); ``proposer_steps`` and ``random_steps`` (steps taken from either kind of
candidate); the counts of network calls, candidates and rejections, and the segments and time the
fallback took.

``proposer="straight"`` is the ablation: the same planner with the network replaced by the
straight step toward the other tip, with the same random candidates around it, plus (with
``match_candidates``, the default) as many more random candidates as the network has hypotheses
beyond the first, so both check the same number of candidates.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from hrcplan_gnn.deadline import Deadline, TimedValidity
from hrcplan_gnn.graph import SceneGraph, graph_arm, scene_graph, state_features
from hrcplan.errors import InputError
from hrcplan.paths import contract, shortcut
from hrcplan.planning import PlanningProblem, PlanResult, get_planner, validation_resolution
from hrcplan_gnn.numpy_net import NumpyPlannerNet, load as load_net

FALLBACK = "rrtconnect"
PROPOSERS = ("network", "straight")
CHECK_CHUNK = 3  # candidate states checked per branch and batched call, in rank order
MIN_FALLBACK_S = 0.01  # the fallback is not started with less time than this left
PROGRESS_RAD = 0.01  # the tips got nearer to each other when their distance (Euclidean) fell by this much


def shipped_dir() -> Path:
    """The shipped weights: the plugin's package data (hrcplan_gnn/weights), in a checkout or a wheel."""
    from importlib.resources import files

    return Path(str(files("hrcplan_gnn") / "weights"))


def limit_step(d: np.ndarray, max_step: float) -> np.ndarray:
    """Steps ``d`` (..., dof) rad scaled down so that no joint moves more than ``max_step``."""
    return d * np.minimum(1.0, max_step / np.maximum(np.abs(d).max(-1, keepdims=True), 1e-12))


class _Kinematics:
    """A robot's ``dof`` and ``joint_positions`` (what :func:`state_features` asks), remembered per
    configuration: the tips are asked about again and again (as each other's target, on retries)."""

    def __init__(self, robot):
        self.robot, self.dof, self._known = robot, robot.dof, {}

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        key = np.asarray(q, float).tobytes()
        if key not in self._known:
            self._known[key] = self.robot.joint_positions(q)
        return self._known[key]


class _Proposals:
    """Ranked candidate steps for branch tips on one scene: the network's hypotheses in the order of
    its scores, or (ablation) the straight step; then random steps around the first."""

    def __init__(self, net: NumpyPlannerNet, scene: SceneGraph, robot, proposer: str, perturbations: int,
                 rng: np.random.Generator, match_candidates: bool = True):
        self.net, self.robot, self.proposer, self.rng = net, _Kinematics(robot), proposer, rng
        self.max_step = net.config.max_step_rad
        self.hypotheses = net.config.hypotheses
        self.perturbations = perturbations
        self.match_candidates = match_candidates
        n = len(scene.a)
        self.mask = np.ones((4, n), dtype=bool)  # at most 4 rows a call: 2 branches x 2 retry targets
        self.a_norm = np.broadcast_to(net.normalised_adjacency(scene.a[None], self.mask[:1]), (4, n, n))
        self.h_scene = np.asarray(scene.h_scene, dtype=np.float32)
        self.calls = 0
        self.candidates = 0

    def _network(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Hypotheses (B, H, dof) rad, best-scored first, for tips ``q`` (B, dof) heading to ``target``."""
        self.calls += 1
        b = len(q)
        h = np.stack([np.concatenate([state_features(self.robot, qi, ti), self.h_scene]) for qi, ti in zip(q, target)])
        steps, logits = self.net.forward_normalised(h, self.a_norm[:b], self.mask[:b], q, target)
        order = np.argsort(-logits, axis=1, kind="stable")
        return np.take_along_axis(steps.astype(float), order[..., None], axis=1)

    def __call__(self, q: np.ndarray, target: np.ndarray, spread: np.ndarray) -> tuple[np.ndarray, int]:
        """Candidate next configurations (B, C, dof), ranked, for tips ``q`` (B, dof) heading to
        ``target`` (B, dof), and how many of them come first from the proposer (the network's
        hypotheses, or the straight step): the other ``C - k`` are random steps (sampling, not the
        proposer). ``spread`` (B,) scales the random candidates (1 = a step's size)."""
        if self.proposer == "network":
            first = self._network(q, target)
            extra = self.perturbations
        else:
            first = limit_step(target - q, self.max_step)[:, None]
            extra = self.perturbations + (self.hypotheses - 1 if self.match_candidates else 0)
        noise = self.rng.normal(0.0, 0.5 * self.max_step, (len(q), extra, q.shape[1])) * spread[:, None, None]
        steps = np.concatenate([first, first[:, :1] + noise], axis=1)
        cands = q[:, None] + limit_step(steps, self.max_step)
        # the proposals keep their rank; the random ones are ranked by how close they get to the target
        k = first.shape[1]
        dist = np.abs(cands[:, k:] - target[:, None]).max(-1)
        cands[:, k:] = np.take_along_axis(cands[:, k:], dist.argsort(1)[..., None], axis=1)
        self.candidates += cands.shape[0] * cands.shape[1]
        return cands, k

    def retry(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The proposer's own candidates (B, H', dof), ranked, for tips ``q`` (B, dof) heading to other
        targets (B, dof): the network's hypotheses, or (ablation) the straight step. No random steps."""
        first = self._network(q, target) if self.proposer == "network" else limit_step(target - q, self.max_step)[:, None]
        self.candidates += first.shape[0] * first.shape[1]
        return q[:, None] + limit_step(first, self.max_step)


def _connect(checker: TimedValidity, branches: list[list[np.ndarray]], resolution_rad: float) -> np.ndarray | None:
    """The stitched path (L, dof) if the tips connect in a straight valid motion, or a branch's tip
    connects to the other branch's node nearest to it; else None."""
    if checker.motion_valid(branches[0][-1], branches[1][-1], resolution_rad):
        return np.array(branches[0] + branches[1][::-1])
    for b in range(2):
        other = np.asarray(branches[1 - b][:-1])
        if not len(other):
            continue
        j = int(np.abs(other - branches[b][-1]).max(1).argmin())
        if checker.motion_valid(branches[b][-1], other[j], resolution_rad):
            joined = [branches[b], branches[1 - b][:j + 1]]
            first, second = joined if b == 0 else joined[::-1]
            return np.array(first + second[::-1])
    return None


def first_valid(checker: TimedValidity, tips: np.ndarray, cands: np.ndarray, resolution_rad: float, stats: dict,
                chunk: int = CHECK_CHUNK, allowed: np.ndarray | None = None) -> list[int | None]:
    """For each branch, the index of its best-ranked candidate whose state and motion from the tip
    are valid, or None. ``tips`` (2, dof), ``cands`` (2, C, dof) ranked; ``allowed`` (2, C) bool,
    if given, the candidates that may be chosen at all (the others are never checked).

    States are checked in rank order, ``chunk`` per branch at a time (both branches in one batched
    call), and motions only from valid states, so the candidates ranked below the chosen one are
    mostly never checked. Counts rejected states and motions in ``stats``."""
    queue = [[c for c in range(cands.shape[1]) if allowed is None or allowed[b, c]] for b in range(len(tips))]
    chosen: list[int | None] = [None] * len(tips)
    while True:
        todo = [(b, c) for b in range(len(tips)) if chosen[b] is None for c in queue[b][:chunk]]
        if not todo:
            return chosen
        queue = [q[chunk:] for q in queue]
        ok = checker.valid_batch(np.array([cands[b, c] for b, c in todo]))
        for (b, c), valid in zip(todo, ok):
            if chosen[b] is not None:
                continue
            if not valid:
                stats["rejected_states"] += 1
            elif checker.motion_valid(tips[b], cands[b, c], resolution_rad):
                chosen[b] = c
            else:
                stats["rejected_motions"] += 1


def _choose(proposals: _Proposals, checker: TimedValidity, branches: list[list[np.ndarray]], tips: np.ndarray,
            cands: np.ndarray, proposed: int, resolution_rad: float, stats: dict,
            retry: bool, wait: bool = False) -> list[tuple[int, np.ndarray] | None]:
    """Each branch's next node, as (stage, configuration), or None: stage 0 the best-ranked valid
    proposal toward the other tip; stage 1 (``retry``, for a branch none of whose proposals was valid)
    the best valid proposal toward the other branch's root or a random node of it (the proposer's
    own steps: the network's hypotheses, or the straight step); stage 2 the best valid random
    candidate, unless (``wait``) the other branch has a proposal: then it waits (None) and its random
    candidates are never checked. ``cands`` (2, C, dof): the first ``proposed`` the proposer's, then
    the random ones."""
    first = np.broadcast_to(np.arange(cands.shape[1]) < proposed, cands.shape[:2])
    picks = first_valid(checker, tips, cands, resolution_rad, stats, allowed=first)
    chosen = [None if c is None else (0, cands[b, c]) for b, c in enumerate(picks)]
    stuck = [b for b in range(2) if chosen[b] is None]
    if retry and stuck:
        other = [branches[1 - b] for b in stuck]
        alt = [(b, t) for b, o in zip(stuck, other) for t in (o[0], o[int(proposals.rng.integers(len(o)))])]
        more = proposals.retry(np.array([tips[b] for b, _ in alt]), np.array([t for _, t in alt]))
        per = more.reshape(len(stuck), -1, more.shape[-1])
        both = np.zeros((2,) + per.shape[1:])
        for i, b in enumerate(stuck):
            both[b] = per[i]
        ok = np.zeros(both.shape[:2], bool)
        ok[stuck] = True
        for b, c in enumerate(first_valid(checker, tips, both, resolution_rad, stats, allowed=ok)):
            if c is not None:
                chosen[b] = (1, both[b, c])
    if any(c is None for c in chosen) and not (wait and any(c is not None for c in chosen)):
        ok = ~first
        ok[[b for b in range(2) if chosen[b] is not None]] = False
        for b, c in enumerate(first_valid(checker, tips, cands, resolution_rad, stats, allowed=ok)):
            if c is not None:
                chosen[b] = (2, cands[b, c])
    return chosen


def follow_order(steps: np.ndarray, gains: np.ndarray, last: np.ndarray) -> np.ndarray:
    """The order in which a branch that made no progress for a while tries its proposer's steps
    (k, dof): first those that get the tips nearer than they ever were (``gains`` (k,) > 0), in the
    proposer's rank; then the rest by how well they keep the direction of the branch's last step
    ``last`` (dof,), so a tip blocked by an obstacle follows it on one side instead of sliding back
    and forth (each turn's best-ranked step toward the moving other tip points elsewhere)."""
    cos = steps @ last / np.maximum(np.linalg.norm(steps, axis=1) * np.linalg.norm(last), 1e-12)
    better = gains > 0
    return np.concatenate([np.flatnonzero(better), np.flatnonzero(~better)[np.argsort(-cos[~better], kind="stable")]])


def neural_bidirectional(proposals: _Proposals, checker: TimedValidity, start: np.ndarray, goal: np.ndarray,
                         resolution_rad: float, max_iters: int, deadline: Deadline, stats: dict, budget: float = 3.0,
                         observe: Callable[[np.ndarray, np.ndarray, list, list], None] | None = None,
                         retry: bool = False, follow: int = 0, join: bool = False,
                         wait: bool = False) -> tuple[np.ndarray, bool]:
    """Grow branches from both ends with the proposals until they connect (:func:`_connect`).

    Returns the stitched path (L, dof) and whether it is connected; if not, the path is both
    branches (with ``join``, contracted) with one infeasible gap between their tips, for repair to close. Each branch takes a
    step chosen by :func:`_choose` (with ``retry``, the proposer is asked again toward other
    targets before a random step is taken). A branch whose candidates are all rejected waits a
    turn, and its random candidates spread wider. With ``follow`` > 0, once the tips have come no
    nearer to each other for ``follow`` iterations, each branch tries its proposer's steps in
    :func:`follow_order` (progress first, then its own last direction) until they do. With ``wait``,
    a branch with no valid proposal while the other takes a proposer step waits instead of a random
    step (the other's move gives it a new target; its random candidates are not checked). With ``join``, branches still apart when the budget ends are
    joined where lazy contraction of both (:func:`hrcplan.paths.contract`) finds every motion
    valid: two nodes of theirs see each other, a connection like the tips' (the path is still the
    branches' nodes only: the proposer's, if no random step was taken). The budget
    is ``max_iters`` or, if fewer, ``budget`` times the steps a straight line would take plus 10.
    Counts the steps taken from the proposer's candidates (``stats["proposer_steps"]``) and from the
    random ones (``stats["random_steps"]``). ``observe(tips, targets, taken, branches)``, if given, sees
    every iteration: the tips and their targets (2, dof), per branch "proposer", "random" or None
    (stuck), and the branches after the step (each a list of (dof,) nodes, root first)."""
    branches = [[start], [goal]]  # from the start, from the goal
    stuck = np.zeros(2)
    closest, since = np.inf, 0  # the tips' smallest distance so far, iterations since it fell
    straight_steps = int(np.ceil(np.abs(goal - start).max() / proposals.max_step))
    for _ in range(min(max_iters, int(budget * straight_steps) + 10)):
        if deadline.passed():
            break
        path = _connect(checker, branches, resolution_rad)
        if path is not None:
            return path, True
        if deadline.passed():
            break
        tips = np.array([branches[0][-1], branches[1][-1]])
        gap = float(np.linalg.norm(tips[0] - tips[1]))
        closest, since = (gap, 0) if gap < closest - PROGRESS_RAD else (min(gap, closest), since + 1)
        cands, proposed = proposals(tips, tips[::-1], 1.0 + stuck)  # (2, C, dof); the first `proposed` the proposer's
        if follow and since >= follow:
            for b in range(2):
                if len(branches[b]) > 1:
                    gains = closest - PROGRESS_RAD - np.linalg.norm(cands[b, :proposed] - tips[1 - b], axis=1)
                    order = follow_order(cands[b, :proposed] - tips[b], gains, branches[b][-1] - branches[b][-2])
                    cands[b, :proposed] = cands[b, order]
        chosen = _choose(proposals, checker, branches, tips, cands, proposed, resolution_rad, stats, retry, wait)
        taken = [None if c is None else "proposer" if c[0] < 2 else "random" for c in chosen]
        for b, c in enumerate(chosen):
            if c is not None:
                branches[b].append(c[1])
                stats[f"{taken[b]}_steps"] += 1
            stuck[b] = 0 if c is not None else stuck[b] + 1
        if observe is not None:
            observe(tips, tips[::-1], taken, branches)
    path = np.array(branches[0] + branches[1][::-1])
    if join and not deadline.passed():
        path = contract(path, checker, resolution_rad)  # kept if it cannot join: repair would contract it again
        if all(checker.motion_valid(a, b, resolution_rad) for a, b in zip(path[:-1], path[1:])):
            return path, True
    return path, False


class GraphPlanner:
    """Bidirectional GCN planning on the workspace graph with contraction, neural re-planning and
    an OMPL fallback (paper Sec. IV, extended to completeness).

    ``proposer``: "network" (the GCN) or "straight" (the ablation, see the module docstring);
    ``perturbations``: random candidates per branch and step beside the proposals;
    ``match_candidates``: the ablation checks as many candidates as the network (see the module);
    ``budget``: neural iterations per straight-line step (see :func:`neural_bidirectional`);
    ``retry``: a stuck branch asks the proposer toward other targets before taking a random step;
    ``follow``: iterations without the tips getting nearer after which a branch keeps to its side
    (:func:`follow_order`; 0 off);
    ``join``: branches still apart at the budget's end connect where two of their nodes see each other;
    ``wait``: a branch waits rather than take a random step while the other takes a proposer step
    (all three: :func:`neural_bidirectional`);
    ``fine_shortcut``: shortcut again at the core's resolution when a shortcut fails its check;
    ``clock``: the clock (s) the time limit and ``planning_time_s`` are measured on (the fallback,
    given the time left, keeps its own).
    """

    name = "graph"
    description = "GCN on the workspace graph, bidirectional, with lazy contraction, neural re-planning and an OMPL fallback"

    def __init__(self, weights: str | Path | None = None, max_iters: int = 60, replan_depth: int = 1,
                 shortcut_attempts: int = 40, perturbations: int = 4, proposer: str = "network",
                 match_candidates: bool = True, budget: float = 3.0,
                 fine_shortcut: bool = True, retry: bool = True, follow: int = 3, join: bool = True, wait: bool = True,
                 clock: Callable[[], float] = time.perf_counter):
        if proposer not in PROPOSERS:
            raise ValueError(f"proposer must be one of {PROPOSERS}, got {proposer!r}")
        self.weights = weights
        self.max_iters = max_iters
        self.replan_depth = replan_depth
        self.shortcut_attempts = shortcut_attempts
        self.perturbations = perturbations
        self.proposer = proposer
        self.match_candidates = match_candidates
        self.budget = budget
        self.fine_shortcut = fine_shortcut
        self.retry = retry
        self.follow = follow
        self.join = join
        self.wait = wait
        self.clock = clock
        self._net = None

    @property
    def phase_options(self) -> dict:
        """The options of :func:`neural_bidirectional` this planner runs it with."""
        return {"retry": self.retry, "follow": self.follow, "join": self.join, "wait": self.wait}

    @property
    def net(self) -> NumpyPlannerNet:
        """The network (NumPy inference: planning imports no torch), loaded on first use (listing the
        planner needs no weights)."""
        if self._net is None:
            self._net, self.meta = load_net(self.weights or shipped_dir())
        return self._net

    def plan(self, problem: PlanningProblem) -> PlanResult:
        t0 = self.clock()
        deadline = Deadline(problem.time_limit_s, self.clock)
        if self.net.config.dof != problem.robot.dof:
            raise InputError(f"the graph planner's weights are for {self.net.config.dof}-joint robots, not "
                             f"{problem.robot.name} ({problem.robot.dof} joints): train weights for it with "
                             "`hrcplan dataset paths --workspaces WS.yaml --out paths.npz` and "
                             "`hrcplan train planner --data paths.npz --out DIR`, or plan with --planner rrtconnect",
                             key="--planner")
        checker, resolution_rad = TimedValidity(problem.validity, deadline), problem.resolution_rad
        stats = {"trivial": False, "neural_path": False, "neural_only": False, "neural_only_with_random": False,
                 "neural_waypoints": 0, "proposer_steps": 0, "random_steps": 0, "network_calls": 0, "candidates": 0, "rejected_states": 0, "rejected_motions": 0,
                 "replanned_segments": 0, "fallback_segments": 0, "fallback_time_s": 0.0, "proposer": self.proposer}
        fine = validation_resolution(problem)  # the core will check there
        deadline.enter("trivial check")
        if checker.motion_valid(problem.start, problem.goal, fine):
            stats["trivial"] = True
            return self._result(np.array([problem.start, problem.goal]), t0, deadline, stats)
        deadline.enter("neural planning")
        scene = scene_graph(problem.robot.dof, list(problem.scene.obstacles), graph_arm(problem.scene.arm))
        rng = np.random.default_rng(problem.seed)
        proposals = _Proposals(self.net, scene, problem.robot, self.proposer, self.perturbations, rng,
                               self.match_candidates)
        path, connected = neural_bidirectional(proposals, checker, problem.start, problem.goal, resolution_rad,
                                               self.max_iters, deadline, stats, self.budget,
                                               **self.phase_options)
        stats["neural_path"] = connected
        stats["neural_waypoints"] = len(path) - 2
        path = self._repair(path, proposals, checker, resolution_rad, deadline, stats, problem)
        if path is not None:
            path, bad = self.shorten(path, checker, resolution_rad, fine, rng, deadline.enter)
            if bad:  # close what only the core's check would see
                path = self._repair(path, proposals, checker, fine, deadline, stats, problem)
        stats["network_calls"] = proposals.calls
        stats["candidates"] = proposals.candidates
        unrepaired = bool(connected and path is not None and not stats["replanned_segments"]
                          and not stats["fallback_segments"])
        stats["neural_only_with_random"] = unrepaired  # the branches connected, random steps allowed
        stats["neural_only"] = unrepaired and stats["random_steps"] == 0  # every step from the proposer
        return self._result(path, t0, deadline, stats)

    def shorten(self, path: np.ndarray, checker, resolution_rad: float, fine: float, rng: np.random.Generator,
                enter: Callable[[str], None] = lambda phase: None) -> tuple[np.ndarray, bool]:
        """The planner's shortcutting of ``path`` (L, dof), whose motions are valid at ``resolution_rad``:
        ``shortcut_attempts`` seeded random shortcuts and contraction there, then the check at the core's
        ``fine`` resolution; if that rejects the result (and ``fine_shortcut``), the same again at
        ``fine`` from ``path``. Returns the shortened path and whether it still fails the fine check.
        ``checker`` checks motions and paths (``motion_valid``, ``first_invalid``); ``enter(phase)``
        names the phase running. The benchmark gives RRT-Connect's paths the same (after the contraction
        the planner's repair makes first)."""
        enter("shortcut")
        short = shortcut(path, checker, resolution_rad, rng, self.shortcut_attempts)
        enter("final check")
        bad = checker.first_invalid(short, fine) is not None
        if bad and self.fine_shortcut:
            # a shortcut only the core's finer check rejects: shortcut again at that resolution
            enter("shortcut")
            short = shortcut(path, checker, fine, rng, self.shortcut_attempts)
            enter("final check")
            bad = checker.first_invalid(short, fine) is not None
        return short, bad

    def _result(self, path: np.ndarray | None, t0: float, deadline: Deadline, stats: dict) -> PlanResult:
        """The answer: ``path`` (L, dof) is a success (every motion of it was proven valid in time),
        None a failure; the stats say whether and where the time limit stopped the planner."""
        stats["time_limit_reached"] = deadline.reached
        stats["time_limit_phase"] = deadline.reached_in
        ok = path is not None
        return PlanResult(path if ok else np.zeros((0, self.net.config.dof)), ok,
                          self.clock() - t0, stats)

    def _repair(self, path, proposals, checker, resolution_rad, deadline, stats, problem):
        """Contract, then re-plan infeasible segments: neurally first, then with the fallback. None if
        a segment stays infeasible or is not proven valid before the deadline."""
        deadline.enter("repair")
        valid = checker.valid_batch(path)
        valid[[0, -1]] = True
        path = contract(path[valid], checker, resolution_rad)
        for depth in range(self.replan_depth + 1):
            bad = [i for i in range(len(path) - 1)
                   if not checker.motion_valid(path[i], path[i + 1], resolution_rad)]
            if not bad:
                return path
            if deadline.passed():
                return None
            pieces, last = [], 0
            for i in bad:
                pieces.append(path[last:i + 1])
                if deadline.passed():
                    seg = None
                elif depth < self.replan_depth:
                    deadline.enter("neural re-planning")
                    seg, _ = neural_bidirectional(proposals, checker, path[i], path[i + 1], resolution_rad,
                                                  self.max_iters, deadline, stats, self.budget,
                                                  **self.phase_options)
                    stats["replanned_segments"] += 1
                else:
                    deadline.enter("fallback")
                    t = self.clock()
                    # half the time left for a gap inside the path: its ends may lie where the
                    # fallback cannot get out, and the whole query gets the rest (below)
                    share = 1.0 if len(path) == 2 else 0.5
                    seg = self._fallback(problem, path[i], path[i + 1], deadline, resolution_rad, share)
                    stats["fallback_segments"] += 1
                    stats["fallback_time_s"] += self.clock() - t
                pieces.append((seg if seg is not None else path[i:i + 2])[1:-1])  # may keep a gap to close
                last = i + 1
            pieces.append(path[last:])
            deadline.enter("repair")
            path = contract(np.vstack([p for p in pieces if len(p)]), checker, resolution_rad)
        bad = any(not checker.motion_valid(path[i], path[i + 1], resolution_rad) for i in range(len(path) - 1))
        if bad and len(path) > 2 and not deadline.passed():  # the fallback on the whole query, in the time left
            deadline.enter("fallback")
            t = self.clock()
            whole = self._fallback(problem, path[0], path[-1], deadline, resolution_rad)
            stats["fallback_segments"] += 1
            stats["fallback_time_s"] += self.clock() - t
            deadline.enter("repair")
            path = whole if whole is not None else path
            bad = whole is None or checker.first_invalid(path, resolution_rad) is not None
        return None if bad else path

    @staticmethod
    def _fallback(problem: PlanningProblem, q0: np.ndarray, q1: np.ndarray, deadline: Deadline,
                  resolution_rad: float, share: float = 1.0) -> np.ndarray | None:
        """The fallback's path q0 -> q1 (L, dof), planned in ``share`` of the time left, or None."""
        if deadline.passed(within=MIN_FALLBACK_S):
            return None
        sub = problem.replace(start=q0, goal=q1, time_limit_s=share * deadline.remaining(), cost_threshold_m=None,
                              resolution_rad=resolution_rad)
        result = get_planner(FALLBACK).plan(sub)
        return result.path if result.success and len(result.path) >= 2 else None


def graph(weights: str | Path | None = None) -> GraphPlanner:
    """Entry point of the ``graph`` planner: the shipped weights, or ``weights`` (a folder from
    ``hrcplan train planner``, or its model.pt)."""
    planner = GraphPlanner(weights=weights)
    if weights is not None:
        planner.net  # load given weights now: a bad file fails once, here, not in every run
    return planner
