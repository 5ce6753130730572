"""`hrcplan simulate`: jerk-limited re-planning from a moving state, space-time checks, the reaction
metric on a scripted arm, metrics on hand-made data, the closed loop through the CLI."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import DISASSEMBLY

from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.experiments import simulate as sim
from hrcplan.experiments.spacetime import ArmForecast, LinkCapsuleCheck, SpaceTimeChecker
from hrcplan.experiments.trajectory import (UR5_BRAKING_ACCELERATION_RAD_S2, UR5_BRAKING_JERK_RAD_S3, Limits, NoProfile,
                                            Trajectory)
from hrcplan.human.motions import DT_S

LIMITS = Limits(np.array([0.4, 0.3, 0.5, 0.6, 0.6, 0.6]), np.array([1.0, 0.8, 1.2, 1.5, 1.5, 1.5]))
DT = 1e-3
UR5_BRAKING = dict(safety_acceleration_rad_s2=UR5_BRAKING_ACCELERATION_RAD_S2, safety_jerk_rad_s3=UR5_BRAKING_JERK_RAD_S3)
# A, seed 0, 7 s after the start: the reach to the tool box crosses the end of the carry.
RUN = ("simulate", DISASSEMBLY, "--motion", "A", "--seed", "0", "--horizon", "7", "--planner", "rrtconnect")


def _path(seed: int = 0, n: int = 5) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.5, 1.5, (n, 6))


def _states(traj: Trajectory, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = [traj.state(t) for t in np.arange(t0, t1, DT)]
    return tuple(np.array([x[i] for x in s]) for i in range(3))


def _within_limits(q, v, a, limits, tol=1e-6):
    jerk = np.diff(a, axis=0) / DT
    assert np.all(np.abs(v) <= limits.velocity * (1 + tol))
    assert np.all(np.abs(a) <= limits.acceleration * (1 + tol))
    assert np.all(np.abs(jerk) <= limits.jerk * (1 + 1e-3))
    assert np.allclose(np.diff(q, axis=0) / DT, (v[1:] + v[:-1]) / 2, atol=1e-3)  # positions agree with velocities


def test_a_path_is_followed_within_the_limits_without_stopping_at_its_waypoints():
    step = np.array([0.5, 0.4, -0.3, 0.25, 0.2, -0.15])
    bend = np.array([0.0, 0.15, 0.1, -0.1, 0.0, 0.05])
    path = np.cumsum([np.zeros(6), step, step + bend, step - bend, step], axis=0)  # gentle bends
    traj = Trajectory.from_path(path, LIMITS, t_start=1.0)
    q, v, a = _states(traj, 1.0, traj.t_end + 0.1)
    _within_limits(q, v, a, LIMITS)
    assert np.allclose(traj.position(1.0), path[0]) and np.allclose(traj.final, path[-1])
    assert np.allclose(traj.state(traj.t_end + 1.0)[1], 0.0)
    for w in path[1:-1]:  # every waypoint is passed, at speed
        i = int(np.argmin(np.abs(q - w).max(axis=1)))
        assert np.abs(q[i] - w).max() < 1e-3 and np.abs(v[i]).max() > 0.2
    at_rest = Trajectory.from_path(path, LIMITS, t_start=1.0, blend=False)
    assert at_rest.t_end > traj.t_end  # passing the waypoints is faster than stopping at each


def test_without_blending_each_segment_is_followed_on_its_straight_line():
    path = _path(1, 3)
    traj = Trajectory.from_path(path, LIMITS, blend=False)
    q, _, _ = _states(traj, 0.0, traj.segments[0].t1)
    d = path[1] - path[0]
    s = (q - path[0]) @ d / (d @ d)
    assert np.allclose(q, path[0] + s[:, None] * d, atol=1e-6)


def test_a_replan_from_the_moving_state_keeps_velocity_and_acceleration_continuous():
    old = Trajectory.from_path(_path(2), LIMITS)
    t = 0.5 * old.t_end
    q, v, a = old.state(t)
    assert np.abs(v).max() > 0.05  # it is moving
    new = old.then(Trajectory.from_path(np.vstack([q, _path(3, 3)]), LIMITS, t, (q, v, a)))
    before, after = new.state(t - 1e-9), new.state(t + 1e-9)
    for x, y in zip(before, after):
        assert np.allclose(x, y, atol=1e-6)
    qs, vs, acc = _states(new, t - 0.5, new.t_end)
    _within_limits(qs, vs, acc, LIMITS)
    braked = old.brake(t)
    assert braked.t_end < old.t_end and np.allclose(braked.state(braked.t_end + 0.1)[1], 0.0)
    qs, vs, acc = _states(braked, t - 0.5, braked.t_end)
    _within_limits(qs, vs, acc, LIMITS)


def test_the_path_ahead_is_known_and_can_be_slowed_down_from_the_moving_state():
    path = _path(4, 4)
    traj = Trajectory.from_path(path, LIMITS)
    t = 0.5 * traj.t_end
    ahead = traj.waypoints_after(t)
    assert len(ahead) >= 1 and np.allclose(ahead[-1], path[-1])
    assert all(any(np.allclose(w, p) for p in path[1:]) for w in ahead)
    slow = Limits(LIMITS.velocity * 0.5, LIMITS.acceleration, LIMITS.jerk)
    q = traj.position(t)
    slower = traj.then(Trajectory.from_path(np.vstack([q, ahead]), slow, t, traj.state(t)))
    assert np.allclose(slower.final, path[-1]) and slower.t_end > traj.t_end
    _, v, _ = _states(slower, t + 2.0, slower.t_end)
    assert np.all(np.abs(v) <= slow.velocity * (1 + 1e-6))  # once it has slowed down


def test_smoothness_against_a_numpy_reference():
    t = np.arange(40) * DT_S
    q = np.stack([t**3, 2 * t**2, np.sin(t), np.zeros_like(t), -t**3, t], axis=1)
    acc, jerk = sim.smoothness(q, DT_S)
    ref_acc = np.gradient(np.gradient(q, DT_S, axis=0), DT_S, axis=0)[2:-2]  # central differences, interior
    assert acc == pytest.approx(np.abs(np.diff(q, 2, axis=0) / DT_S**2).mean())
    assert acc == pytest.approx(np.abs(ref_acc).mean(), rel=0.05)
    third = np.diff(q, 3, axis=0) / DT_S**3  # exact for the cubics: 6 and -6, 0 for the lower polynomials
    assert np.allclose(third[:, 0], 6.0) and np.allclose(third[:, 4], -6.0)
    assert np.allclose(third[:, [1, 3, 5]], 0.0, atol=1e-6)
    assert jerk == pytest.approx(np.abs(third).mean())


@pytest.fixture(scope="module")
def scene():
    from hrcplan import workspace as wsmod
    from hrcplan.scene import load_scene

    return load_scene(wsmod.load(DISASSEMBLY), human="none")


@pytest.fixture(scope="module")
def links(scene):
    return LinkCapsuleCheck(scene.robot)


def _arm_on_tool(scene, q) -> np.ndarray:
    """An arm pose (3, 3) m whose forearm ends on the robot's tool at ``q``."""
    tool = scene.robot.ee_position(q)
    return np.array([tool + [0.5, 0.0, 0.2], tool + [0.25, 0.0, 0.1], tool])


def test_link_capsule_checks_agree_with_the_core_checker_on_the_hulls(scene, links):
    from hrcplan.human.motions import synthetic_motion

    motion = synthetic_motion("A", scene.workspace.human, 3, 12.0)
    rng = np.random.default_rng(0)
    hits = []
    for _ in range(60):
        q, j = scene.start + rng.normal(0.0, 0.6, 6), motion[rng.integers(50, 300)]
        arm = HumanArm(j, (0.05, 0.04), 0.05)
        ref = CollisionChecker(scene.robot, [], arm, self_collision=False, exact=False)  # the links' hulls
        ends, radii = np.stack([j[0:2], j[1:3]]), np.array([0.1, 0.09])
        hit = links.collides(q[None], ends, radii, np.ones((1, 2), bool))[0]
        assert hit == ref.in_collision(q)
        assert hit or not CollisionChecker(scene.robot, [], arm, self_collision=False).in_collision(q)  # conservative
        assert links.clearance(q, ends, radii) == pytest.approx(ref.clearance(q)[0], abs=1e-9)
        hits.append(hit)
    assert 0 < sum(hits) < len(hits)


def test_space_time_checks_meet_the_arm_only_when_it_is_there(scene, links):
    q = scene.start
    far = _arm_on_tool(scene, q) + [0.0, 2.0, 0.0]
    joints = np.stack([far] * 10 + [_arm_on_tool(scene, q)] + [far] * 10)  # at q at step 10 (0.4 s) only
    fc = ArmForecast(1.0, np.arange(21) * DT_S, joints, (0.05, 0.04), 0.05, np.zeros((21, 2)))
    st = SpaceTimeChecker(links, fc, DT_S)
    times = 1.0 + np.array([0.0, 0.2, 0.36, 0.4, 0.44, 0.6, 0.8, 2.0])
    hit = st.collides(times, np.tile(q, (len(times), 1)))
    assert hit.tolist() == [False, False, True, True, True, False, False, False]  # the window: one step each side
    union = CollisionChecker(scene.robot, [], fc.arm(), self_collision=False)
    assert union.in_collision(q)  # the union over the horizon would block it throughout
    assert not st.rest_collides(q, 1.6) and st.rest_collides(q, 1.0)
    held = ArmForecast(1.0, np.arange(3) * DT_S, np.stack([far, far, _arm_on_tool(scene, q)]), (0.05, 0.04), 0.05,
                       np.zeros((3, 2)))
    assert SpaceTimeChecker(links, held, DT_S).collides(np.array([1.0, 5.0]), np.tile(q, (2, 1))).tolist() == \
        [False, True]  # the last step holds after the horizon
    wide = ArmForecast(1.0, np.arange(21) * DT_S, joints + [0.0, 0.0, 0.3], (0.05, 0.04), 0.05,
                       np.full((21, 2), 0.35))
    assert SpaceTimeChecker(links, wide, DT_S).collides(np.array([1.4]), q[None])[0]  # the calibrated widening counts


def test_a_forecast_cut_to_its_hard_part(scene):
    q = scene.start
    joints = np.stack([_arm_on_tool(scene, q) + [0.0, 0.01 * i, 0.0] for i in range(51)])
    fc = ArmForecast(1.0, np.arange(51) * DT_S, joints, (0.05, 0.04), 0.05, np.linspace(0, 0.4, 51)[:, None] * [1, 1],
                     holds=False)
    hard = fc.until(0.5)
    assert len(hard.times_s) == 13 and hard.t_last == pytest.approx(1.48) and not hard.holds
    assert np.allclose(hard.joints, joints[:13]) and np.allclose(hard.widen, fc.widen[:13])
    assert fc.until(5.0) is fc and len(fc.until(0.0).times_s) == 1
    assert np.all(fc.unwidened().widen == 0) and np.allclose(fc.unwidened().joints, joints)


def test_a_held_pose_is_planned_in_once_not_as_its_own_hard_part_and_mean_arm(scene):
    replanner = sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect"), None)
    far = _arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]
    held = ArmForecast(1.0, np.zeros(1), far[None], (0.05, 0.04), 0.05, np.zeros((1, 2)), True)
    views = replanner.planning_views(held, 1.0, scene.start)
    assert len(views) == 2 and views[-1] is scene.checker  # the arm held, then the obstacles alone
    moving = ArmForecast(1.0, np.arange(51) * DT_S, np.stack([far + [0.0, 0.01 * i, 0.0] for i in range(51)]),
                         (0.05, 0.04), 0.05, np.linspace(0.0, 0.3, 51)[:, None] * [1, 1], False)
    assert len(replanner.planning_views(moving, 1.0, scene.start)) == 4  # all, hard part, mean arm, obstacles


def test_a_late_plan_is_checked_against_the_whole_forecast_again(scene):
    # no speed clearance: the forecast arm below jumps into place, which would count as a fast arm
    replanner = sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect", steer_reaction_s=0.0, steer_spread=0.0), None)
    path, rest = np.array([scene.start, scene.goal]), Trajectory.hold(scene.start, LIMITS, 0.0)
    on_time = replanner.timed(path, rest, 0.0, None)
    far = _arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]
    # the arm forecast, 3 s ahead only, where the robot timed from 0 s passed 1 s before: there when 1 s late
    joints = np.stack([far] * 75 + [_arm_on_tool(scene, on_time.position(2.0))] + [far] * 25)
    fc = ArmForecast(0.0, np.arange(101) * DT_S, joints, (0.05, 0.04), 0.05, np.zeros((101, 2)), holds=False)
    st = replanner.spacetime(replanner.steering(fc), replanner.settings.planning_padding_m / 2)  # what steers
    assert replanner.first_conflict_s(on_time, 0.0, st) == np.inf
    late, meets = replanner.retimed(path, rest, 1.0, fc, 1.0)
    assert late is not None and np.allclose(late.position(3.0), on_time.position(2.0))
    assert meets == pytest.approx(3.0, abs=2 * DT_S) and meets == replanner.first_conflict_s(late, 1.0, st)
    assert replanner.retimed(path, rest, 1.0, None, 1.0)[1] == np.inf  # no arm: never met


class _ForecastOnTheGoal:
    """An arm that is never near the robot, forecast each cycle to stand on the goal from 0.6 s ahead on."""

    def __init__(self, scene, frames: int):
        self.far = _arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]
        self.goal = _arm_on_tool(scene, scene.goal)
        self.motion = np.stack([self.far] * frames)

    def truth(self, links, q, frame):
        return 1.0, False

    def forecast(self, case, frame):
        times = np.arange(51) * DT_S
        joints = np.stack([self.far if t < 0.6 else self.goal for t in times])
        return ArmForecast((frame - sim.START_FRAME) * DT_S, times, joints, (0.05, 0.04), 0.05, np.zeros((51, 2)),
                           holds=False)


@pytest.mark.parametrize("commit_s, completes", [(0.5, True), (2.0, False)])
def test_only_the_hard_part_of_the_forecast_stops_the_robot(scene, commit_s, completes):
    from hrcplan import planning

    settings = sim.Settings(LIMITS, "rrtconnect", horizon_s=8.0, commit_s=commit_s, time_limit_s=1.0)
    arms = _ForecastOnTheGoal(scene, sim.START_FRAME + settings.cycles)
    run = sim.run_case("predicted", scene, arms, settings, planning.get_planner("rrtconnect"), 0)
    assert (run.completion_s is not None) == completes
    if completes:  # the arm forecast on the goal beyond the hard part: looked at, gone on ("keep")
        assert any(e.outcome == "keep" for e in run.events)
    else:  # the robot may not reach a goal the arm is forecast on: it stops short of it
        assert np.abs(run.q[-1] - scene.goal).max() > 0.05


def test_reaction_lead_on_a_scripted_arm(scene, links):
    human = scene.workspace.human
    traj = Trajectory.hold(scene.start, LIMITS, 0.0)
    far = _arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]
    motion = np.stack([far] * (sim.START_FRAME + 40) + [_arm_on_tool(scene, scene.start)] * 30)
    arrival = sim.arrival_s(traj, links, motion, human, 70)
    assert arrival == pytest.approx(40 * DT_S)  # the frame the arm comes within the margin
    run = sim.CaseRun("predicted", np.zeros(1), scene.start[None], np.zeros(1), np.zeros(1, bool),
                      [sim.Event(0.0, "initial", "plan", 0.1, 0.0), sim.Event(0.6, "retry", "wait", 0.1, 0.2),
                       sim.Event(0.8, "arm", "plan", 0.1, 0.2), sim.Event(1.2, "arm", "plan", 0.1, 0.2)])
    assert sim.reaction_lead_s(run, arrival) == pytest.approx(1.6 - 0.8)  # the first re-plan the arm caused
    late = sim.CaseRun("current", np.zeros(1), scene.start[None], np.zeros(1), np.zeros(1, bool),
                       [sim.Event(0.0, "initial", "plan", 0.1, 0.0), sim.Event(1.76, "arm", "plan", 0.1, 0.2)])
    assert sim.reaction_lead_s(late, arrival) == pytest.approx(-0.16)  # after the arm arrived
    assert sim.reaction_lead_s(late, None) is None
    assert sim.arrival_s(traj, links, np.stack([far] * 120), human, 70) is None


def test_each_case_forecasts_what_it_knows(scene):
    from hrcplan.human.motions import synthetic_motion

    human = scene.workspace.human
    motion = synthetic_motion("A", human, 0, 8.0)
    arms = sim._Arms(motion, human, sim.Settings(LIMITS, "rrtconnect"), None, 0)
    frame = sim.START_FRAME + 10
    assert arms.forecast("no-human", frame) is None
    now = arms.forecast("current", frame)
    assert now.holds and np.allclose(now.joints, motion[frame][None]) and now.t0 == pytest.approx(10 * DT_S)
    oracle = arms.forecast(sim.ORACLE, frame)
    assert not oracle.holds and np.allclose(oracle.joints, motion[frame:frame + 51])
    assert np.allclose(oracle.times_s, np.arange(51) * DT_S) and sim.parse_cases("oracle,current") == ["oracle", "current"]


def test_the_reach_ablations_know_the_reach_under_way_not_its_onset(scene):
    from hrcplan.human.motions import synthetic_motion

    human = scene.workspace.human
    motion, moving = synthetic_motion("A", human, 3, 16.0, with_moves=True)
    arms = sim._Arms(motion, human, sim.Settings(LIMITS, "rrtconnect"), None, 0, moving)
    onset = int(np.flatnonzero(moving)[0])
    end = onset + int(np.argmin(moving[onset:]))  # the first frame after the reach
    for frame, knows in ((onset - 5, {sim.LEAD_IN}), (onset - 15, set()), (onset + 3, {sim.IN_MOTION, sim.LEAD_IN})):
        oracle = arms.forecast(sim.ORACLE, frame).joints
        for case in (sim.IN_MOTION, sim.LEAD_IN):
            fc = arms.forecast(case, frame)
            assert not fc.holds and fc.joints.shape == oracle.shape and not fc.widen.any()
            # the truth to the reach's end; or the pose now until the onset, the truth from then to the reach's
            # end; then held there (nothing past the one reach known: not the next reach's onset)
            told = slice(0, end - frame) if frame >= onset else slice(onset - frame, end - frame)
            if case in knows:
                assert np.allclose(fc.joints[told], oracle[told]) and not np.allclose(fc.joints, fc.joints[0])
                assert frame >= onset or np.allclose(fc.joints[:onset - frame], motion[frame])
                assert np.allclose(fc.joints[end - frame:], motion[end])
            else:  # no reach foreseen: the pose now, held
                assert np.allclose(fc.joints, motion[frame]) and not np.allclose(oracle, motion[frame])
    told = sim._Arms(motion, human, sim.Settings(LIMITS, "rrtconnect", lead_in_s=0.8), None, 0, moving)
    early = told.forecast(sim.LEAD_IN, onset - 15).joints  # told 0.8 s ahead: 15 steps before is known
    assert np.allclose(early[15:end - onset + 15], arms.forecast(sim.ORACLE, onset - 15).joints[15:end - onset + 15])
    assert sim.parse_cases("oracle-lead-in,current,oracle-in-motion") == [sim.LEAD_IN, "current", sim.IN_MOTION]
    assert set(sim.ABLATIONS) == {sim.ORACLE, sim.IN_MOTION, sim.LEAD_IN}
    _, _, moves = sim.trial_motions("A", human, 2, 0, 600)
    assert [m.dtype for m in moves] == [bool, bool] and all(len(m) == 600 and m.any() for m in moves)


def test_a_told_onset_reveals_that_reach_only_not_the_next_one():
    """oracle-lead-in told a reach's onset knows that reach to its end, then holds: a second reach starting
    within the horizon stays unforeseen until it starts (as for oracle-in-motion)."""
    from hrcplan.human import bounds

    traj = np.arange(120, dtype=float)[:, None, None] * np.ones((1, 3, 3))  # frame f at f m: frames readable
    moving = np.zeros(120, bool)
    moving[55:70] = moving[80:95] = True  # two reaches within 2 s of frame 50
    told = bounds.reach_forecast(traj, moving, 50, 50, exact_within=10)[:, 0, 0]
    assert list(told[:4]) == [50] * 4 and list(told[4:19]) == list(range(55, 70)) and (told[19:] == 70).all()
    assert (bounds.reach_forecast(traj, moving, 50, 50)[:, 0, 0] == 50).all()  # in motion: no onset foreseen
    under_way = bounds.reach_forecast(traj, moving, 60, 50, exact_within=10)[:, 0, 0]
    assert list(under_way[:9]) == list(range(61, 70)) and (under_way[9:] == 70).all()


def test_a_reach_ablation_without_reach_labels_is_one_line(cli, tmp_path):
    from hrcplan.human.motions import synthetic_motion

    captured = tmp_path / "arm.csv"
    np.savetxt(captured, synthetic_motion("A", seed=0, duration_s=4.0).reshape(-1, 9), delimiter=",")
    out = tmp_path / "t.jsonl"
    r = cli("simulate", DISASSEMBLY, "--motion", str(captured), "--cases", "current,oracle-in-motion",
            "--planner", "rrtconnect", "--jsonl", str(out))
    assert r.code == 2 and "oracle-in-motion needs reach labels" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()
    r = cli(*RUN, "--lead-in", "2.5")
    assert r.code == 2 and "--lead-in" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_the_ablations_are_labelled_in_json_and_table(cli):
    r = cli("simulate", DISASSEMBLY, "--motion", "A", "--horizon", "1", "--planner", "rrtconnect",
            "--cases", "current,oracle-in-motion,oracle-lead-in", "--lead-in", "0.6")
    assert r.code == 0, r.stderr
    doc = r.json()
    assert set(doc["ablations"]) == {sim.IN_MOTION, sim.LEAD_IN} and doc["lead_in_s"] == 0.6
    assert all(d.startswith("ablation: ") for d in doc["ablations"].values())
    header = [line for line in r.stderr.splitlines() if "(ablation)" in line]  # each ablation's column is marked
    assert len(header) == 1 and header[0].count("(ablation)") == 2


def test_metrics_of_a_hand_made_run(scene):
    n = 30
    q = np.tile(scene.start, (n, 1))
    contact = np.zeros(n, bool)
    contact[10:14] = True
    clearance = np.linspace(0.2, -0.05, n)
    run = sim.CaseRun("current", np.arange(n) * DT_S, q, clearance, contact,
                      [sim.Event(0.0, "initial", "plan", 0.1, 0.0), sim.Event(0.6, "retry", "retreat", 0.1, 0.2),
                       sim.Event(0.8, "arm", "plan", 0.1, 0.2)], completion_s=1.16)
    m = sim.case_metrics(run, scene, reach_s=1.0, arrival=1.1, resolution_rad=0.02)
    assert m["contact_cycles"] == 4 and m["contact_time_s"] == pytest.approx(4 * DT_S)
    assert m["min_clearance_m"] == pytest.approx(-0.05)
    assert m["first_replan_after_reach_s"] == pytest.approx(-0.2)  # the first arm-triggered plan
    assert m["reaction_lead_s"] == pytest.approx(0.3)
    assert m["replans"] == 2 and m["retreats"] == 1 and m["completed"] and m["completion_time_s"] == 1.16
    assert m["ee_path_length_m"] == 0.0 and m["mean_abs_jerk_rad_s3"] == 0.0
    s = sim.summarise([1.0, None, 3.0, float("nan"), 2.0])
    assert s == {"mean": 2.0, "std": 1.0, "min": 1.0, "median": 2.0, "max": 3.0, "n": 3}


def test_reach_start_is_where_the_wrist_leaves_its_spot():
    motion = np.zeros((200, 3, 3))
    motion[120:, 2, 1] = np.linspace(0.0, 0.3, 80)
    start = sim.reach_start_s(motion)
    first_away = np.flatnonzero(np.abs(motion[:, 2, 1]) > sim.REACH_THRESHOLD_M)[0]
    assert start == pytest.approx((first_away - sim.START_FRAME) * DT_S)
    assert sim.reach_start_s(np.zeros((200, 3, 3))) is None


def test_trials_place_the_person_rigidly_and_differently(scene):
    human = scene.workspace.human
    motions, made, _ = sim.trial_motions("B", human, 3, 5, 120, placement_m=0.05, heading_rad=0.15)
    same, _, _ = sim.trial_motions("B", human, 3, 5, 120)
    for m, base, info in zip(motions, same, made):
        assert np.allclose(np.linalg.norm(np.diff(m, axis=1), axis=-1), np.linalg.norm(np.diff(base, axis=1), axis=-1))
        assert np.abs(np.array(info["shift_xy_m"])).max() <= 0.05 and abs(info["heading_rad"]) <= 0.15
    assert len({round(i["heading_rad"], 6) for i in made}) == 3 and len({i["motion"] for i in made}) == 3


def _without_wall_times(doc: dict) -> dict:
    for trial in doc["per_trial"]:
        for m in trial["cases"].values():
            m.pop("planning_wall_time_s")
    return doc


def test_the_three_cases_collide_replan_and_repeat_with_a_seed(cli):
    first = cli(*RUN)
    assert first.code == 0, first.stderr
    doc = first.json()
    assert doc["schema"] == sim.SCHEMA == "hrcplan.simulate/2" and doc["cases"] == list(sim.CASES) and doc["latency"] == "fixed"
    defaults = sim.Settings(LIMITS, "rrtconnect")  # the steering and yield settings are recorded, every one
    steering = [f for f in vars(defaults) if f.startswith(("steer_", "yield_", "commit_", "envelope_"))]
    assert len(steering) == 8 and {f: doc.get(f) for f in steering} == {f: getattr(defaults, f) for f in steering}
    assert doc["safety_acceleration_limit_rad_s2"] == doc["acceleration_limit_rad_s2"]  # by default, the monitor's
    assert doc["safety_jerk_limit_rad_s3"] == doc["jerk_limit_rad_s3"]  # braking is planned motion's
    cases = doc["per_trial"][0]["cases"]
    margin = 0.05  # the workspace's safety margin
    assert cases["no-human"]["min_clearance_m"] < margin and cases["no-human"]["replans"] == 0  # the arm is ignored
    for case in ("current", "predicted"):  # both keep their distance from the arm
        assert cases[case]["contact_cycles"] == 0 and cases[case]["min_clearance_m"] > margin
    current = cases["current"]  # the current pose: a re-plan the arm causes, before it arrives
    assert any(e["reason"] == "arm" for e in current["events"]) and current["reaction_lead_s"] > 0
    assert set(doc["summary"]["predicted"]["reaction_lead_s"]) == {"mean", "std", "min", "median", "max", "n"}
    assert "reaction lead" in first.stderr and "predicted" in first.stderr  # the table
    again = cli(*RUN)
    assert _without_wall_times(again.json()) == _without_wall_times(doc)


@pytest.mark.parametrize("args, words", [
    (("--cases", "no-human,sideways"), ("--cases", "sideways")),
    (("--motion", "C"), ("--motion", "unknown motion")),
    (("--trials", "0"), ("--trials", ">= 1")),
    (("--latency", "sometimes"), ("--latency", "fixed or measured")),
    (("--placement", "-1"), ("--placement", ">= 0")),
    (("--envelope", "0"), ("--envelope", "> 0")),
    (("--safety-acceleration", "-5"), ("--safety-acceleration", "> 0")),
    (("--steering", "soon"), ("--steering", "monitor", "'soon'")),
    (("--yield-wait", "0"), ("--yield-wait", "(0, 60]")),
    (("--predictor", "no-such-predictor"), ("no-such-predictor", "checkpoint not found")),
])
def test_bad_input_exits_2_with_one_line(cli, args, words):
    base = {"--motion": "A", "--cases": "no-human", "--trials": "1"}
    base.update(dict(zip(args[::2], args[1::2])))
    run = cli("simulate", DISASSEMBLY, *[x for kv in base.items() for x in kv])
    assert run.code == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and all(w in lines[0] for w in words), run.stderr


def _walking_in(scene, q, frames: int = 75, speed_m_s: float = 0.6, off_m: float = 0.45) -> np.ndarray:
    """(frames, 3, 3) m: an arm ``off_m`` off the tool at ``q`` in +x, walking straight at it (rigidly, at
    ``speed_m_s``) until its forearm ends on the tool, then staying there."""
    on = _arm_on_tool(scene, q)
    off = np.clip(off_m - speed_m_s * DT_S * np.arange(frames), 0.0, None)
    return on[None] + off[:, None, None] * np.array([1.0, 0.0, 0.0])


def test_an_arm_walking_into_a_stopped_robot_makes_it_retreat_without_contact(scene, links):
    from hrcplan.experiments.separation import SeparationMonitor

    human = scene.workspace.human
    radii = (human.upper_arm_radius, human.forearm_radius)
    monitor = SeparationMonitor(links, scene.checker, LIMITS, radii, human.safety_margin, DT_S, 0.01)
    motion = _walking_in(scene, scene.start)
    held = Trajectory.hold(scene.start, LIMITS, 0.0)
    traj, protective, actions, clear, still = held, False, [], [], []
    for k in range(1, len(motion)):
        t = k * DT_S
        traj, action, protective = monitor.respond(traj, t, motion[k], motion[k - 1], protective)
        actions.append(action)
        ends = np.stack([motion[k, 0:2], motion[k, 1:3]])
        clear.append(links.clearance(traj.position(t), ends, np.array(radii)))
        still.append(links.clearance(held.position(t), ends, np.array(radii)))
    assert min(still) < 0.0  # a robot that stays where it is is walked into
    assert "retreat" in actions and min(clear) > 0.0  # the monitored robot backs away in time
    assert scene.checker.valid_batch(traj.sample(0.0, 0.01, traj.t_end)[1]).all()  # its retreat is free of obstacles


def test_a_retreat_is_re_aimed_while_an_arm_faster_than_the_robot_keeps_coming(scene, links):
    from hrcplan.experiments.separation import SeparationMonitor

    human = scene.workspace.human
    radii = (human.upper_arm_radius, human.forearm_radius)
    monitor = SeparationMonitor(links, scene.checker, LIMITS, radii, human.safety_margin, DT_S, 0.01)
    on = _arm_on_tool(scene, scene.start)  # a hand at 0.6 m/s that goes on 0.3 m past where the tool was
    off = np.clip(0.45 - 0.6 * DT_S * np.arange(100), -0.3, None)
    motion = on[None] + off[:, None, None] * np.array([1.0, 0.0, 0.0])
    traj, protective, actions, clear = Trajectory.hold(scene.start, LIMITS, 0.0), False, [], []
    for k in range(1, len(motion)):
        t = k * DT_S
        traj, action, protective = monitor.respond(traj, t, motion[k], motion[k - 1], protective)
        actions.append(action)
        clear.append(links.clearance(traj.position(t), np.stack([motion[k, 0:2], motion[k, 1:3]]), np.array(radii)))
    assert min(clear) > 0.0  # a single retreat target is outrun by this hand (contact)
    assert actions.count("retreat") == 1 and "reaim" in actions  # one retreat, re-aimed as the hand comes on
    assert scene.checker.valid_batch(traj.sample(0.0, 0.01, traj.t_end)[1]).all()  # free of obstacles


def test_a_robot_stopping_for_the_monitor_retreats_when_the_arm_comes_at_it(scene, links):
    from hrcplan.experiments.separation import SeparationMonitor

    human = scene.workspace.human
    radii = (human.upper_arm_radius, human.forearm_radius)
    monitor = SeparationMonitor(links, scene.checker, LIMITS, radii, human.safety_margin, DT_S, 0.01)
    drive = Trajectory.from_path(np.array([scene.start, scene.goal]), LIMITS)
    t0 = 0.5 * drive.t_end
    stopping = drive.brake(t0)  # a protective stop under way, with the arm about to come at where it ends
    motion = _walking_in(scene, stopping.final, frames=60, speed_m_s=0.25, off_m=0.3)
    traj, protective, first, clear = stopping, True, None, []
    for k in range(1, len(motion)):
        t = t0 + k * DT_S
        traj, action, protective = monitor.respond(traj, t, motion[k], motion[k - 1], protective)
        first = first or (action, t)
        clear.append(links.clearance(traj.position(t), np.stack([motion[k, 0:2], motion[k, 1:3]]), np.array(radii)))
    assert first[0] == "retreat" and first[1] < stopping.t_end  # at once, not once at rest
    assert min(clear) > 0.0


def test_the_monitor_stops_a_robot_driving_at_a_still_arm_and_lets_it_go_when_clear(scene, links):
    from hrcplan.experiments.separation import SeparationMonitor

    human = scene.workspace.human
    radii = (human.upper_arm_radius, human.forearm_radius)
    monitor = SeparationMonitor(links, scene.checker, LIMITS, radii, human.safety_margin, DT_S, 0.01)
    drive = Trajectory.from_path(np.array([scene.start, scene.goal]), LIMITS)
    arm = _arm_on_tool(scene, drive.position(0.6 * drive.t_end))  # standing still on the way
    far = arm + [0.0, 2.0, 0.0]
    traj, protective = drive, False
    for k in range(1, int(drive.t_end / DT_S)):
        traj, action, protective = monitor.respond(traj, k * DT_S, arm, arm, protective)
        if action is not None:
            break
    assert action == "stop" and traj.t_end < drive.t_end  # a jerk-limited stop short of the arm
    ends = np.stack([arm[0:2], arm[1:3]])
    assert links.clearance(traj.final, ends, np.array(radii)) >= human.safety_margin
    assert monitor.respond(traj, traj.t_end + DT_S, far, far, True)[1:] == ("resume", False)  # the arm has gone


class _SameForecast(sim._Arms):
    """A trial whose predicted case is told only the current pose: the predicted case becomes the current one."""

    def forecast(self, case, frame):
        return super().forecast("current" if case == "predicted" else case, frame)


def test_the_current_and_predicted_cases_differ_only_in_the_forecast(scene):
    from hrcplan import planning
    from hrcplan.human.motions import synthetic_motion

    human = scene.workspace.human
    settings = sim.Settings(LIMITS, "rrtconnect", horizon_s=5.0, time_limit_s=1.0)
    motion = synthetic_motion("B", human, 3, (sim.START_FRAME + settings.cycles) * DT_S)
    arms = _SameForecast(motion, human, settings, None, 0)
    runs = [sim.run_case(c, scene, arms, settings, planning.get_planner("rrtconnect"), 0) for c in ("current", "predicted")]
    assert np.array_equal(runs[0].q, runs[1].q)
    assert [(e.t_s, e.reason, e.outcome) for e in runs[0].events] == [(e.t_s, e.reason, e.outcome) for e in runs[1].events]
    assert any(e.reason == "separation" for e in runs[0].events)  # the monitor acts in both, the same way


def test_the_speed_clearance_grows_with_the_predicted_speed_and_horizon(scene):
    times = np.arange(26) * DT_S
    still = np.stack([_arm_on_tool(scene, scene.start)] * 26)
    moving = still + (0.5 * times)[:, None, None] * np.array([1.0, 0.0, 0.0])  # rigidly at 0.5 m/s
    calibrated = np.full((26, 2), 0.08)
    calibrated[0] = 0.0  # the arm now is measured
    fc = ArmForecast(1.0, times, moving, (0.05, 0.04), 0.05, calibrated, holds=False)
    steer = fc.speed_clearance(0.5, 0.3, widened_s=0.2)
    ref = 0.5 * (0.5 + 0.3 * times)  # v (reaction + spread tau), both bones
    assert np.allclose(steer.bone_speeds(), 0.5) and np.allclose(steer.joints, moving)
    assert np.allclose(steer.widen, np.maximum(ref, np.where((times > 0) & (times <= 0.2 + 1e-9), 0.08, 0.0))[:, None])
    calm = ArmForecast(1.0, times, still, (0.05, 0.04), 0.05, calibrated, holds=False).speed_clearance(0.5, 0.3)
    assert np.allclose(calm.widen, 0.0, atol=1e-12)  # a still arm: the mean arm and the margin
    held = ArmForecast(1.0, np.zeros(1), still[:1], (0.05, 0.04), 0.05, np.zeros((1, 2)))
    assert np.all(held.speed_clearance(0.5, 0.3).widen == 0.0)  # the current pose, held: no speed known


def test_an_early_re_plan_is_timed_gently(scene):
    replanner = sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect"), None)
    drive = Trajectory.from_path(np.array([scene.start, scene.goal]), LIMITS)
    t = 0.4 * drive.t_end
    back = np.array([drive.position(t), scene.start])  # turn back, from the moving state
    sharp, gentle = (replanner.timed(back, drive, t, None, gentle=g) for g in (False, True))
    for traj in (sharp, gentle):
        assert np.allclose(traj.final, scene.start)
        before, after = traj.state(t - 1e-9), traj.state(t + 1e-9)
        assert all(np.allclose(x, y, atol=1e-6) for x, y in zip(before, after))  # continuous where it turns
    _, _, a_sharp = _states(sharp, t, sharp.t_end)
    _, _, a_gentle = _states(gentle, t, gentle.t_end)
    scale = replanner.settings.yield_scale
    assert np.abs(a_gentle).max() <= scale * LIMITS.acceleration.max() * (1 + 1e-6) < np.abs(a_sharp).max()
    jerk = np.diff(a_gentle, axis=0) / DT
    assert np.all(np.abs(jerk) <= scale * LIMITS.jerk * (1 + 1e-3))


def test_timing_skips_a_try_without_a_profile_but_never_hides_a_bug(scene, monkeypatch):
    replanner = sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect"), None)
    path, rest = np.array([scene.start, scene.goal]), Trajectory.hold(scene.start, LIMITS, 0.0)
    for error, raised in ((NoProfile("no profile"), False), (ValueError("a bug"), True)):
        def fails(cls, *args, error=error, **kwargs):
            raise error

        monkeypatch.setattr(Trajectory, "from_path", classmethod(fails))
        if raised:
            with pytest.raises(ValueError, match="a bug"):
                replanner.timed(path, rest, 0.0, None, gentle=True)
        else:
            assert replanner.timed(path, rest, 0.0, None, gentle=True) is None  # every try skipped: none


class _ArmOnTheGoalAWhile:
    """An arm that is never near the robot, forecast (truly: it is the future) to stand on the goal from
    ``arrive_s`` to ``leave_s`` (s after the start) and far away otherwise."""

    def __init__(self, scene, frames: int, arrive_s: float, leave_s: float):
        self.far = _arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]
        self.goal = _arm_on_tool(scene, scene.goal)
        self.motion = np.stack([self.far] * frames)
        self.arrive_s, self.leave_s = arrive_s, leave_s

    def truth(self, links, q, frame):
        return 1.0, False

    def forecast(self, case, frame):
        t0, times = (frame - sim.START_FRAME) * DT_S, np.arange(51) * DT_S
        joints = np.stack([self.goal if self.arrive_s <= t0 + t <= self.leave_s else self.far for t in times])
        return ArmForecast(t0, times, joints, (0.05, 0.04), 0.05, np.zeros((51, 2)), holds=False)


def test_a_robot_yields_early_and_smoothly_to_an_arm_forecast_in_its_way(scene, links):
    from hrcplan import planning

    # no speed clearance: the scripted arm jumps into place, which would count as a fast arm
    settings = sim.Settings(LIMITS, "rrtconnect", horizon_s=9.0, time_limit_s=1.0, steer_reaction_s=0.0,
                            steer_spread=0.0, yield_wait_s=10.0)
    arrive, leave = 3.0, 5.5
    arms = _ArmOnTheGoalAWhile(scene, sim.START_FRAME + settings.cycles, arrive, leave)
    run = sim.run_case("predicted", scene, arms, settings, planning.get_planner("rrtconnect"), 0)
    yields = [e for e in run.events if e.outcome == "yield"]
    assert yields and yields[0].t_s < arrive - 0.5  # it gave way long before the arm got there
    assert len(yields) == 1 and any(e.outcome == "wait" for e in run.events)  # and waited: no stop-and-go
    goal_arm = np.stack([arms.goal[0:2], arms.goal[1:3]])
    while_there = (run.times_s >= arrive) & (run.times_s <= leave)
    assert min(links.clearance(q, goal_arm, np.array([0.05, 0.04])) for q in run.q[while_there]) > 0.05
    assert run.completion_s is not None and run.completion_s > leave  # and went on once the arm had left
    acc = np.diff(run.q, 2, axis=0) / DT_S**2
    during = (run.times_s[1:-1] > yields[0].t_s) & (run.times_s[1:-1] < arrive)
    assert np.abs(acc[during]).max() <= settings.yield_scale * LIMITS.acceleration.max() * 1.05  # a gentle stop


def test_the_steering_clearance_can_be_the_monitors_own_reaction_and_stop(scene):
    ur5 = sim.Settings(LIMITS, "rrtconnect", steering="monitor", **UR5_BRAKING)
    # one 40 ms cycle, then the stop from the fastest joint's 0.6 rad/s at 5 rad/s^2 and 50 rad/s^3
    assert ur5.steer_response_s == pytest.approx(DT_S + 0.6 / 5.0 + 5.0 / 50.0)
    comfort = replace(ur5, safety_acceleration_rad_s2=None, safety_jerk_rad_s3=None)  # the carry's limits
    assert comfort.steer_response_s == pytest.approx(DT_S + max(LIMITS.velocity / LIMITS.acceleration
                                                                + LIMITS.acceleration / LIMITS.jerk))
    speed = replace(ur5, steering="speed")
    assert (speed.steer_response_s, speed.steer_spread_share) == (0.5, 0.3)  # the default: its own reaction and spread
    times = np.arange(26) * DT_S
    still = np.stack([_arm_on_tool(scene, scene.start)] * 26)
    moving = still + (0.5 * times)[:, None, None] * np.array([1.0, 0.0, 0.0])  # rigidly at 0.5 m/s
    fc = ArmForecast(1.0, times, moving, (0.05, 0.04), 0.05, np.zeros((26, 2)), holds=False)
    steer = sim._Replanner(scene, ur5, None).steering(fc)
    assert np.allclose(steer.widen, 0.5 * ur5.steer_response_s)  # no spread; no way to measure the approach along: its speed


def test_monitor_steering_widens_an_arm_by_how_fast_it_comes_at_the_robot_on_its_way(scene):
    replanner = sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect", steering="monitor", **UR5_BRAKING), None)
    replanner.reference = Trajectory.hold(scene.start, LIMITS, 0.0)  # the robot waits at its start
    times = np.arange(16) * DT_S  # 0.6 s: the arm coming at 0.5 m/s stops 0.1 m short of the tool
    off = _arm_on_tool(scene, scene.start) + [0.4, 0.0, 0.0]  # 0.4 m beyond the tool, along +x
    forecast = {sign: ArmForecast(0.0, times, off + sign * (0.5 * times)[:, None, None] * [1.0, 0.0, 0.0],
                                  (0.05, 0.04), 0.05, np.zeros((16, 2)), holds=False) for sign in (-1, 1)}
    response = replanner.settings.steer_response_s
    coming, leaving = (replanner.steering(forecast[sign]).widen for sign in (-1, 1))  # at 0.5 m/s, to and fro
    assert np.all(coming > 0.5 * 0.5 * response) and np.all(coming <= 0.5 * response * 1.01)  # at most its speed
    assert np.all(leaving == 0.0)  # moving away: the margin only ("speed" steering would ask 0.5 m/s worth)
    assert np.all(replace(replanner.settings, steering="speed").steer_spread_share > 0)


def test_monitor_steering_yields_by_moving_off_before_it_considers_stopping(scene):
    drive = Trajectory.from_path(np.array([scene.start, scene.goal]), LIMITS)
    t = 0.4 * drive.t_end
    far = np.stack([_arm_on_tool(scene, scene.start) + [0.0, 3.0, 0.0]] * 51)  # out of reach: every way is free
    fc = ArmForecast(t, np.arange(51) * DT_S, far, (0.05, 0.04), 0.05, np.zeros((51, 2)), holds=False)
    settings = sim.Settings(LIMITS, "rrtconnect")
    stop = sim._Replanner(scene, settings, None).yielding(fc, drive, t, 0)
    gentle = sim._Replanner(scene, settings, None).gentle_limits(drive, t)
    assert np.allclose(stop.final, drive.brake(t, gentle).final)  # "speed": the gentle stop comes first
    away = sim._Replanner(scene, replace(settings, steering="monitor"), None).yielding(fc, drive, t, 0)
    assert np.abs(away.final - stop.final).max() > 0.05 and away.segments[-1].target is not None  # a move, not a stop


def test_a_robot_on_a_way_round_goes_straight_on_once_that_is_free_and_sooner(scene):
    replanner = sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect", steering="monitor"), None)
    mid, back = (scene.start + f * (scene.goal - scene.start) for f in (0.6, 0.1))
    way_round = Trajectory.from_path(np.array([scene.start, mid, back, scene.goal]), LIMITS)  # there and back again
    times = np.arange(51) * DT_S
    samples, qs = way_round.sample(0.0, DT_S)
    t = float(samples[np.argmin(np.abs(qs - mid).max(axis=1))])  # passing the turn, heading back
    far = np.stack([_arm_on_tool(scene, scene.start) + [0.0, 3.0, 0.0]] * 51)
    direct = replanner.rejoined(ArmForecast(t, times, far, (0.05, 0.04), 0.05, np.zeros((51, 2)), holds=False),
                                way_round, t)
    assert direct is not None and direct.t_end < way_round.t_end - sim.REJOIN_GAIN_S
    assert np.allclose(direct.final, scene.goal) and np.allclose(direct.state(t)[1], way_round.state(t)[1])
    q = direct.position(0.5 * (t + direct.t_end))
    blocked = np.stack([_arm_on_tool(scene, q)] * 51)  # the arm where the straight way would pass
    fc = ArmForecast(t, times, blocked, (0.05, 0.04), 0.05, np.zeros((51, 2)), holds=False)
    assert replanner.rejoined(fc, way_round, t) is None


def test_simulate_steering_monitor_and_yield_wait_reach_the_run_and_its_record(cli):
    run = cli(*RUN, "--cases", "predicted", "--steering", "monitor", "--yield-wait", "0.5",
              "--safety-acceleration", str(UR5_BRAKING_ACCELERATION_RAD_S2), "--safety-jerk", str(UR5_BRAKING_JERK_RAD_S3))
    assert run.code == 0, run.stderr
    doc = run.json()
    used = sim.Settings(Limits.uniform(6), "rrtconnect", steering="monitor", yield_wait_s=0.5, **UR5_BRAKING)
    assert (doc["steering"], doc["yield_wait_s"], doc["steer_spread"]) == ("monitor", 0.5, 0.0)
    assert doc["steer_reaction_s"] == pytest.approx(used.steer_response_s) != used.steer_reaction_s  # the monitor's own
    assert doc["per_trial"][0]["cases"]["predicted"]["contact_cycles"] == 0


def test_the_calibrated_widening_steers_and_the_mean_arm_is_the_hard_part(scene):
    replanner = sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect"), None)
    times = np.arange(51) * DT_S
    still = np.stack([_arm_on_tool(scene, scene.start) + [0.0, 0.3, 0.0]] * 51)
    widen = np.linspace(0.0, 0.4, 51)[:, None] * [1, 1]
    fc = ArmForecast(1.0, times, still, (0.05, 0.04), 0.05, widen, holds=False)
    hard, steer = replanner.hard_part(fc), replanner.steering(fc)
    assert hard.t_last <= 1.0 + replanner.settings.commit_s < hard.t_last + DT_S and np.all(hard.widen == 0.0)
    near = times <= replanner.settings.steer_widened_s + 1e-9
    assert np.allclose(steer.widen[near], widen[near]) and np.allclose(steer.widen[~near], 0.0, atol=1e-12)


def test_a_robot_gives_way_by_moving_off_when_the_arm_is_forecast_where_it_would_stop(scene, links):
    settings = sim.Settings(LIMITS, "rrtconnect", steer_reaction_s=0.0, steer_spread=0.0)  # the arm jumps in
    replanner = sim._Replanner(scene, settings, None)
    drive = Trajectory.from_path(np.array([scene.start, scene.goal]), LIMITS)
    t = 0.4 * drive.t_end
    gentle = replanner.gentle_limits(drive, t)
    ends = [drive.brake(t, lim).final for lim in (gentle, None)]
    there = _arm_on_tool(scene, 0.5 * (ends[0] + ends[1]))  # where either stop would leave the robot
    far = there + [0.0, 2.0, 0.0]
    times = np.arange(51) * DT_S
    fc = ArmForecast(t, times, np.stack([far if s < 1.5 else there for s in times]), (0.05, 0.04), 0.05,
                     np.zeros((51, 2)), holds=False)
    steer = replanner.spacetime(replanner.steering(fc), settings.planning_padding_m / 2)
    assert all(replanner.first_conflict_s(drive.brake(t, lim), t, steer) < np.inf for lim in (gentle, None))
    away = replanner.yielding(fc, drive, t, 0)
    assert away is not None and replanner.first_conflict_s(away, t, steer) == np.inf  # off the arm's way in time
    assert all(np.abs(away.final - e).max() > 0.05 for e in ends)  # not one of the stops
    _, _, acc = _states(away, t, away.t_end)
    assert np.abs(acc).max() <= settings.yield_scale * LIMITS.acceleration.max() * (1 + 1e-6)  # gently


def test_a_robot_the_monitor_lets_go_plans_its_next_move_gently_in_every_case(scene):
    from hrcplan import planning

    human = scene.workspace.human
    settings = sim.Settings(LIMITS, "rrtconnect", horizon_s=9.0, time_limit_s=1.0)
    frames, k_in, k_out = sim.START_FRAME + settings.cycles, 40, 65
    far = _arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]
    planner = planning.get_planner("rrtconnect")
    alone = sim.run_case("current", scene, sim._Arms(np.stack([far] * frames), human, settings, None, 0), settings,
                         planner, 0)
    near = _arm_on_tool(scene, alone.q[k_in + 3]) + [0.0, 0.0, 0.12]  # it comes down just ahead of the tool, then leaves
    motion = np.stack([far] * (sim.START_FRAME + k_in) + [near] * (k_out - k_in) + [far] * (frames - sim.START_FRAME - k_out))
    run = sim.run_case("current", scene, sim._Arms(motion, human, settings, None, 0), settings, planner, 0)
    released = next(i for i, e in enumerate(run.events) if i and run.events[i - 1].reason == "separation"
                    and e.outcome == "plan")
    assert run.events[released].t_s >= k_out * DT_S and run.completion_s is not None  # let go once the arm left
    after = run.times_s >= run.events[released].t_s
    acc = np.diff(run.q[after], 2, axis=0) / DT_S**2
    assert np.abs(acc).max() <= settings.yield_scale * LIMITS.acceleration.max() * 1.05  # within the gentle limits


class _ArmAcrossTheCarryAWhile(_ArmOnTheGoalAWhile):
    """:class:`_ArmOnTheGoalAWhile`, the arm forecast on the robot's tool at ``q`` instead of the goal."""

    def __init__(self, scene, frames: int, arrive_s: float, leave_s: float, q: np.ndarray):
        super().__init__(scene, frames, arrive_s, leave_s)
        self.goal = _arm_on_tool(scene, q)


def test_a_robot_slowed_for_an_arm_forecast_to_pass_resumes_full_speed_gently(scene):
    from hrcplan import planning

    settings = sim.Settings(LIMITS, "rrtconnect", horizon_s=9.0, time_limit_s=1.0, steer_reaction_s=0.0,
                            steer_spread=0.0)  # the scripted arm jumps into place: no speed clearance
    planner = planning.get_planner("rrtconnect")
    carry = sim.task_plan(scene, settings, planner, 0)
    arms = _ArmAcrossTheCarryAWhile(scene, sim.START_FRAME + settings.cycles, 2.7, 3.3, carry.position(0.7 * carry.t_end))
    run = sim.run_case("predicted", scene, arms, settings, planner, 0)
    resumed = [e.t_s for e in run.events if e.reason == "resume"]
    assert resumed and any(e.reason == "arm" and e.t_s < resumed[0] for e in run.events)  # slowed, then resumed
    acc = np.diff(run.q, 2, axis=0) / DT_S**2
    after = run.times_s[1:-1] > resumed[0]
    assert run.completion_s is not None
    assert np.abs(acc[after]).max() <= settings.yield_scale * LIMITS.acceleration.max() * 1.05  # gently


def test_the_task_plan_every_lead_is_measured_against_is_the_no_human_case_s_first_plan(scene):
    from hrcplan import planning

    settings = sim.Settings(LIMITS, "rrtconnect", horizon_s=9.0, time_limit_s=1.0)
    planner = planning.get_planner("rrtconnect")
    far = _arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]
    arms = sim._Arms(np.stack([far] * (sim.START_FRAME + settings.cycles)), scene.workspace.human, settings, None, 3)
    alone = sim.run_case("no-human", scene, arms, settings, planner, 3).initial
    reference = sim.task_plan(scene, settings, planner, 3)
    t = np.linspace(0.0, max(alone.t_end, reference.t_end), 50)
    assert reference.t_end == pytest.approx(alone.t_end)
    np.testing.assert_allclose([reference.position(s) for s in t], [alone.position(s) for s in t], atol=1e-9)


class _StillArmBesideTheCarry:
    """A still arm (truly never near the robot) forecast beside the robot's tool at ``q``, ``lift_m`` above
    it, its calibrated widening growing at ``widen_m_s`` with the horizon: it may reach the carry, but
    not soon."""

    def __init__(self, scene, frames: int, q: np.ndarray, lift_m: float, widen_m_s: float):
        self.pose = _arm_on_tool(scene, q) + [0.0, 0.0, lift_m]
        self.motion = np.stack([_arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]] * frames)
        self.widen_m_s = widen_m_s

    def truth(self, links, q, frame):
        return 1.0, False

    def forecast(self, case, frame):
        t0, times = (frame - sim.START_FRAME) * DT_S, np.arange(51) * DT_S
        if case == "current":
            return ArmForecast(t0, np.zeros(1), self.pose[None], (0.05, 0.04), 0.05, np.zeros((1, 2)), True)
        widen = self.widen_m_s * times[:, None] * np.ones((51, 2))
        return ArmForecast(t0, times, np.stack([self.pose] * 51), (0.05, 0.04), 0.05, widen, holds=False)


def test_a_robot_whose_way_crosses_the_arm_s_envelope_changes_its_motion_early_only_with_the_forecast(scene):
    from hrcplan import planning

    planner = planning.get_planner("rrtconnect")
    settings = sim.Settings(LIMITS, "rrtconnect", horizon_s=14.0, time_limit_s=1.0)
    carry = sim.task_plan(scene, settings, planner, 0)
    passing = 0.6 * carry.t_end
    arms = _StillArmBesideTheCarry(scene, sim.START_FRAME + settings.cycles, carry.position(passing), 0.25, 0.15)

    def first_arm_event(case, envelope_s):
        run = sim.run_case(case, scene, arms, replace(settings, envelope_s=envelope_s), planner, 0)
        assert run.completion_s is not None
        return next((e.t_s for e in run.events if e.reason == "arm" and e.outcome != "keep"), None)

    early = first_arm_event("predicted", 1.0)
    assert early is not None and early < passing - 0.5  # it slowed or went round before it got there
    assert first_arm_event("predicted", settings.steer_widened_s) is None  # the envelope did it: not the mean arm
    assert first_arm_event("current", 1.0) is None  # the pose now has no envelope: nothing to react to


def test_the_monitor_brakes_within_the_safety_limits_not_the_comfort_ones(scene, links):
    """A hand reaching (1 m/s) at where a robot driving at full speed is headed: the comfort limits' stop
    (0.65 s from 0.4 rad/s) and retreat cannot turn it in time, the safety limits' can; S_p uses that stop."""
    from hrcplan.experiments.separation import SeparationMonitor

    human = scene.workspace.human
    radii = (human.upper_arm_radius, human.forearm_radius)
    comfort = Limits.uniform(scene.robot.dof)
    safety = sim.Settings(comfort, "graph", safety_acceleration_rad_s2=UR5_BRAKING_ACCELERATION_RAD_S2,
                          safety_jerk_rad_s3=UR5_BRAKING_JERK_RAD_S3).safety_limits
    assert np.array_equal(safety.velocity, comfort.velocity) and np.all(safety.acceleration > comfort.acceleration)
    drive = Trajectory.from_path(np.array([scene.start, scene.goal]), comfort)
    on, t0 = _arm_on_tool(scene, drive.position(0.4 * drive.t_end)), 0.4 * drive.t_end - 0.2
    arm_at = lambda t: on + max(0.0, 0.3 - 1.0 * max(0.0, t - t0)) * np.array([1.0, 0.0, 0.0])  # noqa: E731

    def closest(limits):
        monitor = SeparationMonitor(links, scene.checker, limits, radii, human.safety_margin, DT_S, 0.01)
        traj, protective, clear = drive, False, []
        for k in range(1, int(drive.t_end / DT_S)):
            t, arm = k * DT_S, arm_at(k * DT_S)
            traj, _, protective = monitor.respond(traj, t, arm, arm_at(t - DT_S), protective)
            clear.append(links.clearance(traj.position(t), np.stack([arm[0:2], arm[1:3]]), np.array(radii)))
        t = t0 + 0.1  # the hand on its way, the robot at full speed
        return min(clear), monitor.assess(drive, t, arm_at(t), arm_at(t - DT_S))

    (touch, gentle), (clear, braking) = closest(comfort), closest(safety)
    assert touch < 0.0 < clear  # the comfort braking touches the hand, the robot's own does not
    assert gentle.stop_time_s == pytest.approx(0.65, abs=0.01) and braking.stop_time_s < 0.2  # T_s at full speed
    assert braking.protective_m < gentle.protective_m  # S_p from the stop the monitor makes


def test_an_envelope_no_wider_than_the_steering_forecast_is_the_steering_forecast(scene):
    """``envelope_s`` at most ``steer_widened_s`` is off: the envelope is never narrower than what steers."""
    far = _arm_on_tool(scene, scene.start) + [0.0, 2.0, 0.0]
    moving = ArmForecast(1.0, np.arange(51) * DT_S, np.stack([far + [0.0, 0.01 * i, 0.0] for i in range(51)]),
                         (0.05, 0.04), 0.05, np.linspace(0.0, 1.0, 51)[:, None] * [1, 1], False)
    widen = {e: sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect", envelope_s=e), None).steering(moving, wide=True).widen
             for e in (0.2, 0.5, 1.0)}
    steer = sim._Replanner(scene, sim.Settings(LIMITS, "rrtconnect"), None).steering(moving).widen
    np.testing.assert_array_equal(widen[0.2], steer)
    np.testing.assert_array_equal(widen[0.5], steer)
    assert (widen[1.0] >= steer).all() and (widen[1.0] > steer).any()


def test_a_faster_retreat_outruns_a_hand_the_carry_speed_cannot(scene, links):
    """A hand reaching at 1.5 m/s from 0.4 m at where the robot (0.4 rad/s) is headed: braking at the UR5's
    limits, a retreat at the carry's speed still touches it, one at ``safety_velocity_rad_s`` 1 does not."""
    from hrcplan.experiments.separation import SeparationMonitor

    human = scene.workspace.human
    radii = (human.upper_arm_radius, human.forearm_radius)
    comfort = Limits.uniform(scene.robot.dof)
    drive = Trajectory.from_path(np.array([scene.start, scene.goal]), comfort)
    on, t0 = _arm_on_tool(scene, drive.position(0.4 * drive.t_end)), 0.4 * drive.t_end - 0.4 / 1.5
    arm_at = lambda t: on + max(0.0, 0.4 - 1.5 * max(0.0, t - t0)) * np.array([1.0, 0.0, 0.0])  # noqa: E731

    def closest(velocity):
        limits = sim.Settings(comfort, "graph", safety_velocity_rad_s=velocity, **UR5_BRAKING).safety_limits
        monitor = SeparationMonitor(links, scene.checker, limits, radii, human.safety_margin, DT_S, 0.01, comfort)
        traj, protective, clear, fastest = drive, False, [], 0.0
        for k in range(1, int(drive.t_end / DT_S)):
            t, arm = k * DT_S, arm_at(k * DT_S)
            traj, _, protective = monitor.respond(traj, t, arm, arm_at(t - DT_S), protective)
            clear.append(links.clearance(traj.position(t), np.stack([arm[0:2], arm[1:3]]), np.array(radii)))
            fastest = max(fastest, float(np.max(np.abs(traj.state(t)[1]))))
        return min(clear), fastest, monitor

    (touch, slow, slow_monitor), (clear, fast, fast_monitor) = closest(None), closest(1.0)
    assert touch < 0.0 < clear
    assert slow <= 0.4 + 1e-6 < fast <= 1.0 + 1e-6  # the retreat, not the carry, went faster
    assert fast_monitor.full_stop_s == pytest.approx(slow_monitor.full_stop_s)  # S_p's stop: from the carry's speed
    assert fast_monitor.at_rest_only  # a robot faster than the planner may go is handed back at rest


def test_a_retreat_step_ruckig_fails_on_is_skipped_not_raised(scene, links, monkeypatch):
    """Ruckig fails on rare exact inputs (seeded A trial 43 with the UR5's braking and retreats at 1 rad/s):
    the monitor's retreat then takes another of its steps instead of ending the simulation."""
    import ruckig

    from hrcplan.experiments import separation

    human = scene.workspace.human
    monitor = separation.SeparationMonitor(links, scene.checker, Limits.uniform(scene.robot.dof),
                                           (human.upper_arm_radius, human.forearm_radius), human.safety_margin, DT_S, 0.01)
    hold = Trajectory.hold(scene.start, Limits.uniform(scene.robot.dof), 0.0)
    arm = _arm_on_tool(scene, scene.start) + [0.15, 0.0, 0.0]
    assert monitor.retreat(hold, 0.0, arm, arm + [0.02, 0.0, 0.0]) is not None
    real, calls = Trajectory.from_path, []

    def failing_first(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            raise ruckig.RuckigError("error in step 1")
        return real(*args, **kwargs)

    monkeypatch.setattr(separation.Trajectory, "from_path", failing_first)
    assert monitor.retreat(hold, 0.0, arm, arm + [0.02, 0.0, 0.0]) is not None and len(calls) > 1


def test_a_forecast_of_a_hand_about_to_reach_makes_the_monitor_answer_before_the_measured_speed_would(scene, links):
    from hrcplan.experiments.separation import SeparationMonitor

    human = scene.workspace.human
    radii = (human.upper_arm_radius, human.forearm_radius)
    monitor = SeparationMonitor(links, scene.checker, LIMITS, radii, human.safety_margin, DT_S, 0.01, forecast_s=0.5)
    held = Trajectory.hold(scene.start, LIMITS, 0.0)
    on = _arm_on_tool(scene, scene.start)
    still = on + 0.35 * np.array([1.0, 0.0, 0.0])  # a hand 0.35 m off the tool, still (creeping: not yet moving)
    times = np.arange(13) * DT_S  # forecast to reach for the tool at 0.9 m/s
    ahead = still[None] - np.clip(0.9 * times, 0.0, 0.35)[:, None, None] * np.array([1.0, 0.0, 0.0])
    narrow = np.zeros((len(times), 2))
    measured = monitor.assess(held, 1.0, still, still)
    foreseen = monitor.assess(held, 1.0, still, still, (times, ahead, narrow))
    assert not measured.violated and measured.arm_speed_m_s == 0.0  # the measured speed alone: no reason to move
    assert foreseen.violated and foreseen.arm_speed_m_s > 0.5  # the forecast's approach: inside S_p already
    assert monitor.respond(held, 1.0, still, still, False)[1] is None
    assert monitor.respond(held, 1.0, still, still, False, (times, ahead, narrow))[1] == "retreat"
    # a forecast of the hand staying put approaches only by its widening, if given
    staying = np.repeat(still[None], len(times), axis=0)
    assert monitor.assess(held, 1.0, still, still, (times, staying, narrow)).arm_speed_m_s == 0.0
    widening = np.repeat((0.4 * times)[:, None], 2, axis=1)  # 0.4 m/s of growing uncertainty
    assert monitor.assess(held, 1.0, still, still, (times, staying, widening)).arm_speed_m_s == pytest.approx(0.4, abs=0.02)


def test_a_resume_or_rejoin_is_charged_its_wall_time_with_measured_latency():
    calls = []

    def make(t):
        calls.append(t)
        return f"timed from {t}"

    traj, wall, lag = sim.charged(make, 1.0, measured=False)  # fixed latency: instant, as before
    assert calls == [1.0] and lag == 0.0 and wall > 0.0 and traj == "timed from 1.0"
    calls.clear()
    traj, wall, lag = sim.charged(make, 1.0, measured=True)  # timed again from where the robot is once it was ready
    assert calls == [1.0, 1.0 + wall] and lag == wall > 0.0 and traj == f"timed from {1.0 + wall}"
    assert sim.charged(lambda t: None, 1.0, measured=True)[::2] == (None, 0.0)


def test_the_onset_to_arrival_bounds_what_a_forecast_foreseeing_no_onset_can_lead():
    moving = np.zeros(sim.START_FRAME + 200, bool)
    moving[sim.START_FRAME - 5:sim.START_FRAME + 10] = True  # under way at the start: not an onset after it
    moving[sim.START_FRAME + 40:sim.START_FRAME + 70] = True  # 1.6 s
    moving[sim.START_FRAME + 100:sim.START_FRAME + 130] = True  # 4.0 s
    onsets, blind = sim.onset_to_arrival_s(moving, 4.5)
    assert onsets == pytest.approx([1.6, 4.0]) and blind == pytest.approx(0.5)  # the reach that brings the arm
    assert sim.onset_to_arrival_s(moving, 3.0)[1] == pytest.approx(1.4)
    assert sim.onset_to_arrival_s(moving, 1.0)[1] is None and sim.onset_to_arrival_s(moving, None)[1] is None
    assert sim.onset_to_arrival_s(None, 4.5) == (None, None)
