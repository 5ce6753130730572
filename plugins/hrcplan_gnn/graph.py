"""The workspace as a graph (paper Sec. IV-A): node features H (N, 6) and adjacency A (N, N).

Nodes, in this order:

* robot current state: one node per joint (``robot``), its goal state: one per joint (``goal``);
* each obstacle: its centre and the 8 corners of its oriented bounding box (``obstacle``);
* the person's arm: shoulder, elbow and wrist now (``arm``) and, with a prediction, the same three
  joints of every Monte Carlo sample at each predicted step used (``predicted``).

The six features of a node (units in brackets):

====  ==========================================================================================
f0-2  position x, y, z in the world frame [m]: a joint's origin at the current or goal state, an
      obstacle's centre or corner, an arm joint
f3    robot and goal nodes: the joint's angle [rad]; arm nodes: how far ahead the pose is [s]
      (0 now); obstacle nodes: 0
f4    node kind: robot +1, goal -1, obstacle 0, arm (now or predicted) 2
f5    robot and goal nodes: joint index (i + 1) / dof; obstacle centre: the radius of the sphere
      around the bounding box [m] (corners 0); arm nodes: the capsule radius plus the safety
      margin plus the predictive spread (std, m) of that joint at that step
====  ==========================================================================================

Edges (undirected): each state's kinematic chain and a rung from every current joint to the same
joint at the goal; each obstacle's centre to its corners and its box edges; each arm pose's chain
(shoulder-elbow-wrist) and each joint's track over consecutive predicted steps of one sample; and
the cross edges: every robot and goal node to every obstacle centre and every arm node, so two
graph convolutions carry the scene to the robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrcplan.collision import HumanArm
from hrcplan.robot import Robot, se3
from hrcplan.workspace import Obstacle

NUM_FEATURES = 6
GRAPH_TIMES_S = (0.4, 0.8, 1.2, 1.6, 2.0)  # the predicted poses a graph carries, seconds ahead
TIME_TOLERANCE_S = 0.02  # a step counts as one of those times if this close to it
KIND_CODE = {"robot": 1.0, "goal": -1.0, "obstacle": 0.0, "arm": 2.0, "predicted": 2.0}
_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
_BOX_EDGES = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(_CORNERS[i] != _CORNERS[j]) == 1]


@dataclass
class WorkspaceGraph:
    """Node features ``h`` (N, 6), symmetric 0/1 adjacency ``a`` (N, N) without self loops, node ``kinds``."""

    h: np.ndarray
    a: np.ndarray
    kinds: list[str]

    @property
    def num_nodes(self) -> int:
        return len(self.h)

    def edges(self) -> np.ndarray:
        """(E, 2) node index pairs i < j."""
        i, j = np.nonzero(np.triu(self.a, 1))
        return np.stack([i, j], axis=1)

    def to_json(self) -> dict:
        return {"schema": "hrcplan.graph/1", "num_nodes": self.num_nodes, "num_features": NUM_FEATURES,
                "nodes": [{"kind": k, "features": f} for k, f in zip(self.kinds, self.h.tolist())],
                "edges": self.edges().tolist()}


def half_extents(ob: Obstacle) -> np.ndarray:
    """Half sizes (m) of an obstacle's bounding box in its own frame, (3,)."""
    s = ob.size
    if ob.type == "box":
        return np.asarray(s, float) / 2
    if ob.type == "sphere":
        return np.full(3, s[0])
    radius, length = s
    return np.array([radius, radius, length / 2 + (radius if ob.type == "capsule" else 0.0)])


def obstacle_nodes(ob: Obstacle) -> np.ndarray:
    """World positions of an obstacle's centre and its 8 bounding-box corners, (9, 3)."""
    m = se3(ob.pose)
    corners = (_CORNERS * half_extents(ob)) @ m.rotation.T + m.translation
    return np.vstack([m.translation, corners])


class _Builder:
    def __init__(self):
        self.features: list[np.ndarray] = []
        self.kinds: list[str] = []
        self.edges: list[tuple[int, int]] = []

    def add(self, kind: str, pos: np.ndarray, f3: float, f5: float) -> int:
        self.features.append(np.array([*pos, f3, KIND_CODE[kind], f5], dtype=float))
        self.kinds.append(kind)
        return len(self.kinds) - 1

    def chain(self, ids: list[int]) -> None:
        self.edges.extend(zip(ids[:-1], ids[1:]))


def state_features(robot: Robot, q: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Features of the robot and goal nodes, (2 dof, 6): joint positions, angles, kind, index."""
    dof = robot.dof
    rows = []
    for kind, config in (("robot", q), ("goal", goal)):
        pos = robot.joint_positions(config)
        rows += [[*pos[i], config[i], KIND_CODE[kind], (i + 1) / dof] for i in range(dof)]
    return np.asarray(rows, dtype=np.float32)


@dataclass
class SceneGraph:
    """Everything of a graph but the robot's state: the scene nodes' features ``h_scene`` (S, 6) and
    the full adjacency ``a`` (2 dof + S, 2 dof + S); the robot and goal nodes come first."""

    dof: int
    h_scene: np.ndarray
    a: np.ndarray
    kinds: list[str]

    def with_state(self, robot: Robot, q: np.ndarray, goal: np.ndarray) -> WorkspaceGraph:
        h = np.vstack([state_features(robot, q, goal), self.h_scene]).astype(np.float32)
        return WorkspaceGraph(h, self.a, self.kinds)


def scene_graph(dof: int, obstacles: list[Obstacle], arm: HumanArm | None = None) -> SceneGraph:
    """The scene part of a graph for a robot of ``dof`` joints among ``obstacles``.

    ``arm``: the person's arm, (K, M, 3, 3) joints; steps ``times_s == 0`` are the current pose
    (``arm`` nodes, from the first sample), the others predicted (``predicted`` nodes for every
    sample, their f5 widened by the samples' spread about their mean at that step).
    """
    b = _Builder()
    for kind in ("robot", "goal"):  # their features depend on the state: state_features
        b.kinds += [kind] * dof
        b.chain(list(range(len(b.kinds) - dof, len(b.kinds))))
    b.edges.extend((i, i + dof) for i in range(dof))
    offset = 2 * dof
    centres = []
    for ob in obstacles:
        nodes = obstacle_nodes(ob)
        c = b.add("obstacle", nodes[0], 0.0, float(np.linalg.norm(half_extents(ob))))
        ids = [b.add("obstacle", p, 0.0, 0.0) for p in nodes[1:]]
        b.edges.extend((c, i) for i in ids)
        b.edges.extend((ids[i], ids[j]) for i, j in _BOX_EDGES)
        centres.append(c)
    arm_ids: list[int] = []
    if arm is not None:
        j = arm.joints
        radius = np.array([arm.radii[0], arm.radii[0], arm.radii[1]]) + arm.margin
        std = np.sqrt(j.var(axis=0, ddof=1).sum(-1)) if arm.samples > 1 else np.zeros(j.shape[1:3])
        for m in np.flatnonzero(arm.times_s == 0):
            ids = [b.add("arm", j[0, m, n], 0.0, float(radius[n])) for n in range(3)]
            b.chain(ids)
            arm_ids += ids
        ahead = np.flatnonzero(arm.times_s > 0)
        if len(ahead):
            grid = np.empty((arm.samples, len(ahead), 3), dtype=int)
            for k in range(arm.samples):
                for si, m in enumerate(ahead):
                    grid[k, si] = [b.add("predicted", j[k, m, n], float(arm.times_s[m]),
                                         float(radius[n] + std[m, n])) for n in range(3)]
                    b.chain(list(grid[k, si]))
                for n in range(3):
                    b.chain(list(grid[k, :, n]))
            arm_ids += grid.ravel().tolist()
    b.edges.extend((r, o) for r in range(offset) for o in centres + arm_ids)
    n = len(b.kinds)
    a = np.zeros((n, n), dtype=np.float32)
    for i, j in b.edges:
        a[i, j] = a[j, i] = 1.0
    h_scene = np.array(b.features, dtype=np.float32).reshape(n - offset, NUM_FEATURES)
    return SceneGraph(dof, h_scene, a, b.kinds)


def build_graph(robot: Robot, q: np.ndarray, goal: np.ndarray, obstacles: list[Obstacle],
                arm: HumanArm | None = None) -> WorkspaceGraph:
    """The graph of a planning state: the robot at ``q`` heading for ``goal`` (rad) among
    ``obstacles``, with the person's ``arm`` (see :func:`scene_graph`)."""
    return scene_graph(robot.dof, obstacles, arm).with_state(robot, q, goal)


def graph_arm(arm: HumanArm | None) -> HumanArm | None:
    """The arm poses a graph carries: the current ones and, of the predicted steps, the one nearest
    each of :data:`GRAPH_TIMES_S` (if within :data:`TIME_TOLERANCE_S`). Chosen by time, not by index,
    so the same motion predicted at 25 Hz (training, ``plan``) or subsampled (``simulate``) gives
    the same graph."""
    if arm is None:
        return None
    keep = list(np.flatnonzero(arm.times_s == 0))
    ahead = np.flatnonzero(arm.times_s > 0)
    if len(ahead):
        for t in GRAPH_TIMES_S:
            m = ahead[np.argmin(np.abs(arm.times_s[ahead] - t))]
            if abs(arm.times_s[m] - t) <= TIME_TOLERANCE_S and m not in keep:
                keep.append(int(m))
    return arm.at_steps(keep)


def batch_graphs(graphs: list[WorkspaceGraph], num_nodes: int | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pad graphs to one size: H (B, N, 6), A (B, N, N) and the node mask (B, N) of real nodes."""
    n = num_nodes or max(g.num_nodes for g in graphs)
    h = np.zeros((len(graphs), n, NUM_FEATURES), dtype=np.float32)
    a = np.zeros((len(graphs), n, n), dtype=np.float32)
    mask = np.zeros((len(graphs), n), dtype=bool)
    for i, g in enumerate(graphs):
        m = g.num_nodes
        h[i, :m], a[i, :m, :m], mask[i, :m] = g.h, g.a, True
    return h, a, mask
