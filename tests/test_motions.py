import numpy as np
import pytest

from hrcplan.errors import InputError
from hrcplan.human import arm, motions
from hrcplan.workspace import HumanSpec, MotionSource


def _human(**motion):
    return HumanSpec(shoulder=(1.0, 0.2, 0.5), upper_arm_length=0.32, forearm_length=0.25,
                     motion=MotionSource(**(motion or {"synthetic": "A"})))


@pytest.mark.parametrize("kind", ["A", "B"])
def test_synthetic_motion_shape_lengths_and_shoulder(kind):
    human = _human()
    x = motions.synthetic_motion(kind, human, seed=4)
    assert x.shape == (300, 3, 3)
    np.testing.assert_allclose(arm.bone_lengths(x), np.broadcast_to([0.32, 0.25], (300, 2)), atol=1e-9)
    assert np.abs(x[:, 0] - human.shoulder).max() < 0.04  # sway and lean only
    elbow_below = x[:, 1, 2] < x[:, 0, 2]
    assert elbow_below.all()


@pytest.mark.parametrize("kind, spot", [("A", "toolbox"), ("B", "desktop")])
def test_reach_goes_to_its_target_after_a_few_seconds_of_work(kind, spot):
    human = _human()
    x = motions.synthetic_motion(kind, human, seed=1)
    offset = x[:, 2] - np.array(human.shoulder)
    near = np.linalg.norm(offset - motions.SPOTS[spot], axis=1) < 0.06
    assert near.any()
    first = np.argmax(near) * motions.DT_S
    assert 3.0 < first < 8.0
    assert np.linalg.norm(offset[:50] - motions.SPOTS["table"], axis=1).max() < 0.08  # working at a


def test_trials_vary_and_are_seeded():
    a0, a0b, a1 = (motions.synthetic_motion("A", seed=s) for s in (0, 0, 1))
    np.testing.assert_array_equal(a0, a0b)
    assert np.abs(a0 - a1).max() > 0.05


def test_dataset_round_trip(tmp_path):
    data = motions.motion_dataset(3, seed=2)
    assert data["trajectories"].shape == (6, 300, 3, 3)
    assert list(data["kinds"]) == ["A"] * 3 + ["B"] * 3
    path = tmp_path / "m.npz"
    motions.save_dataset(path, data)
    trajs, kinds = motions.load_dataset(path)
    assert len(trajs) == 6 and kinds[3] == "B"
    np.testing.assert_array_equal(trajs[0], data["trajectories"][0])


def test_resample_known_signal():
    rate = 100.0
    t = np.arange(401) / rate
    signal = np.stack([np.sin(2 * np.pi * 0.5 * t), t], axis=-1)
    out = motions.resample(signal, rate)
    t_out = np.arange(len(out)) / motions.RATE_HZ
    assert len(out) == 101
    np.testing.assert_allclose(out[:, 0], np.sin(2 * np.pi * 0.5 * t_out), atol=1e-9)
    np.testing.assert_allclose(out[:, 1], t_out, atol=1e-12)


def _write_capture(path, joints, rate=25.0, extra_columns=0, fmt="csv"):
    table = joints.reshape(len(joints), 9)
    if extra_columns:
        table = np.concatenate([np.zeros((len(table), extra_columns)), table], axis=1)
    if fmt == "npy":
        np.save(path, table)
    else:
        sep = "," if fmt == "csv" else " "
        header = sep.join(f"c{i}" for i in range(table.shape[1]))
        np.savetxt(path, table, delimiter=sep, header=header, comments="")


@pytest.mark.parametrize("fmt", ["csv", "txt", "npy"])
def test_load_motion_formats_columns_and_rate(tmp_path, fmt):
    x = motions.synthetic_motion("B", seed=0)
    path = tmp_path / f"cap.{fmt}"
    _write_capture(path, x, extra_columns=2, fmt=fmt)
    got = motions.load_motion(path, columns=list(range(2, 11)))
    np.testing.assert_allclose(got, x, atol=1e-9)
    fast = motions.resample(x, motions.RATE_HZ, 50.0)  # the same motion captured at 50 Hz
    path50 = tmp_path / f"cap50.{fmt}"
    _write_capture(path50, fast, fmt=fmt)
    np.testing.assert_allclose(motions.load_motion(path50, rate_hz=50.0), x[:len(x)], atol=1e-9)


@pytest.mark.parametrize("content, message", [
    ("1 2 3 4 5 6 7 8\n" * 60, "expected 9 columns"),
    ("0.1 0 0 0 0 -0.3 0 0 nan\n" * 60, "NaN"),
    ("0.1 0 0 0 0 -0.3 0 0 -0.55\n" * 10, "at least 2.00 s"),
    ("0.1 0 0 0 0 -0.3 0 0 -0.55\n1 2 x 4 5 6 7 8 9\n", "non-numeric"),
    ("100 0 0 100 0 -300 100 0 -550\n" * 60, "metres"),
])
def test_bad_capture_files(tmp_path, content, message):
    path = tmp_path / "bad.txt"
    path.write_text(content)
    with pytest.raises(InputError, match=message):
        motions.load_motion(path)


def test_current_pose_and_observation():
    human = _human(synthetic="B", seed=3, at_s=4.0)
    full = motions.motion_from_spec(human)
    # the current pose is the cleaned observation's last frame: the true pose to within millimetres
    np.testing.assert_allclose(motions.current_pose(human), full[100], atol=5e-3)
    obs = motions.observation(human)
    assert obs.shape == (50, 3, 3)
    np.testing.assert_array_equal(obs[-1], full[100])
    with pytest.raises(InputError, match="past the end"):
        motions.current_pose(_human(synthetic="A", at_s=30.0))


def test_motion_from_file_spec(tmp_path):
    x = motions.synthetic_motion("A", seed=5)
    path = tmp_path / "cap.npy"
    np.save(path, x.reshape(-1, 9)[::2].copy())  # 12.5 Hz
    human = _human(file=path, rate_hz=12.5, at_s=3.0)
    obs = motions.observation(human)
    assert obs.shape == (50, 3, 3)
    np.testing.assert_allclose(obs[-1], (x[74] + x[76]) / 2, atol=1e-9)  # 3.0 s lies between two 12.5 Hz samples


def test_varied_motion_draws_whole_scenes():
    from hrcplan.human.generator import varied_motion

    trials = [varied_motion(s) for s in range(12)]
    lengths = np.array([arm.bone_lengths(x)[0] for x in trials])
    for x, (upper, fore) in zip(trials, lengths):
        assert x.shape == (300, 3, 3)
        np.testing.assert_allclose(arm.bone_lengths(x), np.broadcast_to([upper, fore], (300, 2)), atol=1e-9)
    assert lengths[:, 0].std() > 0.01 and lengths[:, 1].std() > 0.01  # body sizes vary
    places = np.array([x[0, 0, :2] for x in trials])
    assert np.ptp(places, axis=0).min() > 1.0  # people stand in different places
    origin, heading = arm.body_frame(np.stack([x[:50] for x in trials]))
    assert np.ptp(np.cos(heading)) > 1.0  # and face different ways
    # net wrist speed over 0.48 s (tremor averages out): still pauses and brisk reaches
    speeds = np.concatenate([np.linalg.norm(x[12:, 2] - x[:-12, 2], axis=1) / 0.48 for x in trials])
    assert (speeds < 0.02).mean() > 0.05 and speeds.max() > 0.5
    np.testing.assert_array_equal(varied_motion(4), trials[4])


def test_dataset_mixes_named_tasks_and_varied_scenes():
    data = motions.motion_dataset(2, seed=1, varied=3)
    assert list(data["kinds"]) == ["A", "A", "B", "B", "varied", "varied", "varied"]
    assert int(data["varied"]) == 3 and data["trajectories"].shape == (7, 300, 3, 3)


def test_reach_labels_mark_where_the_wrist_travels_and_round_trip(tmp_path):
    from hrcplan.human.generator import varied_motion

    inside, outside = [], []
    for s in range(6):
        x, moving = varied_motion(s, with_moves=True)
        np.testing.assert_array_equal(x, varied_motion(s))  # the labels do not change the motion
        rel = x[:, 2] - x[:, 0]  # the wrist about the shoulder: a reach, not a step of the body
        speed = np.linalg.norm(rel[6:] - rel[:-6], axis=1) / 0.24
        inside.append(speed[moving[3:-3]])
        outside.append(speed[~moving[3:-3]])
    assert np.median(np.concatenate(inside)) > 4 * np.median(np.concatenate(outside))
    a, moving_a = motions.synthetic_motion("A", seed=2, with_moves=True)
    assert moving_a.any() and not moving_a[:50].any()  # A works 2.5-5 s before its first reach
    data = motions.motion_dataset(1, seed=3, varied=2)
    assert data["moving"].shape == data["trajectories"].shape[:2]
    motions.save_dataset(tmp_path / "m.npz", data)
    np.testing.assert_array_equal(np.stack(motions.load_moves(tmp_path / "m.npz")), data["moving"])
    np.savez(tmp_path / "no_rate.npz", trajectories=data["trajectories"], moving=data["moving"])  # 25 Hz implied
    np.testing.assert_array_equal(np.stack(motions.load_moves(tmp_path / "no_rate.npz")), data["moving"])
    del data["moving"]
    motions.save_dataset(tmp_path / "old.npz", data)
    assert motions.load_moves(tmp_path / "old.npz") is None


def _transport_starts(moving: np.ndarray) -> np.ndarray:
    return np.flatnonzero(moving[1:] & ~moving[:-1]) + 1


def test_reaches_are_announced_by_a_slow_lead_in():
    from hrcplan.human.generator import varied_motion

    before, peak = [], []
    trials = [varied_motion(s, with_moves=True) for s in range(10)]
    trials += [motions.synthetic_motion(k, seed=s, with_moves=True) for k in motions.KINDS for s in range(3)]
    for x, moving in trials:
        rel = x[:, 2] - x[:, 0]  # the wrist about the shoulder
        for k in _transport_starts(moving):
            if k >= 12 and not moving[k - 12:k].any():  # from a dwell, not straight on from another reach
                before.append(np.linalg.norm(rel[k] - rel[k - 4]))  # over the 0.16 s before the transport
                peak.append(np.linalg.norm(rel[k - 11:k + 1] - rel[k - 11], axis=1).max())
    assert len(before) > 20
    assert np.median(before) > 0.01  # without a lead-in the hand leaves its spot from rest (tremor only)
    assert np.percentile(peak, 90) < 0.05  # a small motion, not the reach itself


def test_lead_in_starts_at_most_0_4_s_early_and_ends_on_the_target():
    t = np.arange(100) * motions.DT_S
    wrist = np.zeros((100, 3))
    p0, p1 = np.zeros(3), np.array([0.3, 0.0, 0.0])
    rng = np.random.default_rng(0)
    out = motions.add_lead_ins(wrist, t, [(2.0, 1.0, p0, p1)], rng, np.array([0.0, 0.0, 1.0]))
    offset = np.linalg.norm(out, axis=1)
    np.testing.assert_array_equal(offset[t < 2.0 - motions.LEAD_S[1] - 1e-9], 0.0)
    np.testing.assert_allclose(offset[t >= 3.0], 0.0, atol=1e-12)
    at_start = offset[int(round(2.0 / motions.DT_S))]
    assert motions.LEAD_M[0] - 1e-9 <= at_start <= motions.LEAD_M[1] + 1e-9
    assert (out[t < 2.0, 2] >= 0).all() and out[int(round(2.0 / motions.DT_S)), 0] > 0  # up and toward p1
    short = motions.add_lead_ins(wrist, t, [(2.0, 0.5, p0, p1), (2.55, 0.5, p1, p0)], np.random.default_rng(0),
                                 np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(short[(t >= 2.5) & (t < 2.55)], 0.0, atol=1e-12)  # no room: no lead-in


def test_a_person_dwells_at_the_work_spot_for_a_regular_time():
    from hrcplan.human.generator import _phases

    spread = []
    for person in range(20):
        rng = np.random.default_rng(person)
        spots = {"work": np.zeros(3), "rest": np.array([0.0, 0.0, -0.5]), "t0": np.array([0.3, 0.3, 0.0])}
        dwells, current = [], None
        for phase in _phases(rng, spots, 600.0):
            if phase[0] == "move":
                if phase[1] == "work" and current is not None:
                    dwells.append(current)
                current = 0.0 if phase[2] == "work" else None
            elif current is not None:
                current += phase[-1]
        dwells = np.array(dwells)
        assert len(dwells) > 20
        spread.append(np.median(np.abs(dwells - np.median(dwells))) / np.median(dwells))
    # regular for a person (a memoryless mix of phases has a relative spread of about half)
    assert np.median(spread) < 0.2
