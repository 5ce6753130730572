from dataclasses import replace

import numpy as np
import pytest
import torch

from conftest import swinging_arms
from hrcplan.errors import InputError
from hrcplan.human import arm, bounds, calibration, evaluation, motions, training
from hrcplan.human.generator import varied_motion
from hrcplan.human.predictor import CUES, ArmLSTM, Predictor, PredictorConfig, load_shipped, mc_statistics, motion_cues

torch.set_num_threads(1)  # a shared 2-core machine: one thread is faster than two fighting


@pytest.fixture(scope="module")
def shipped():
    return load_shipped()


@pytest.fixture(scope="module")
def held_out_windows():
    """Trials the shipped model never saw (another generator seed), cut into 2 s + 2 s windows."""
    trajs = list(motions.motion_dataset(4, seed=12345, varied=24)["trajectories"])
    return training.cut_windows(trajs, 20)


def _tiny_predictor(hidden=16):
    torch.manual_seed(0)
    model = ArmLSTM(PredictorConfig(hidden=hidden))
    for p in model.head.parameters():  # the head starts at zero (zero velocity); make it say something
        torch.nn.init.normal_(p, std=0.1)
    return Predictor(model)


def _moving_observation(seed=3):
    """2 s of a reach: the arm moves, so the gate is open and the network decides the prediction."""
    x = varied_motion(seed)
    speed = np.linalg.norm(np.diff(x[:, 2], axis=0), axis=1)
    end = int(np.clip(np.argmax(speed) + 5, 50, len(x) - 1))
    return x[end - 49:end + 1]


def test_one_batched_pass_equals_per_sample_passes_with_the_same_masks():
    model = _tiny_predictor().model
    x = torch.randn(1, 50, 15)
    k = 7
    masks = model.sample_masks(k, torch.Generator().manual_seed(3))
    batched = model(x.repeat(k, 1, 1), masks)
    single = [model(x, [m[i:i + 1] for m in masks]) for i in range(k)]
    for part in range(2):
        torch.testing.assert_close(batched[part], torch.cat([s[part] for s in single]), rtol=1e-5, atol=1e-6)


def test_dropout_follows_every_layer_including_the_last():
    model = _tiny_predictor().model
    masks = model.sample_masks(2)
    assert len(masks) == 3 and masks[-1].shape == (2, 16)
    x = torch.randn(1, 50, 15)
    ones = [torch.ones_like(m[:1]) for m in masks]
    last_only = [*ones[:2], masks[-1][:1] * 0]  # dropping every unit of the last layer leaves the bias
    increments, _ = model(x, last_only)
    torch.testing.assert_close(increments[0].flatten(), (model.head.bias.view(50, 9) * model.out_std).flatten())


def test_sampling_is_stochastic_in_eval_mode_and_seeded():
    pred = _tiny_predictor()
    obs = _moving_observation()[None]
    a, _ = pred.sample(obs, 5, seed=1)
    assert not pred.model.training
    np.testing.assert_array_equal(a, pred.sample(obs, 5, seed=1)[0])
    assert np.abs(a - pred.sample(obs, 5, seed=2)[0]).max() > 0
    assert np.abs(a[0, 0] - a[0, 1]).max() > 0


def test_mc_statistics_is_eq_4():
    samples = np.random.default_rng(0).normal(size=(9, 50, 6))
    mean, var = mc_statistics(samples)
    np.testing.assert_allclose(mean, samples.mean(0))
    np.testing.assert_allclose(var, samples.var(0, ddof=1), atol=1e-12)


def test_prediction_keeps_anthropometric_lengths(shipped):
    obs = motions.synthetic_motion("B", seed=7)[50:100]
    p = shipped.predict(obs, samples=5, lengths=(0.31, 0.26))
    assert p.samples.shape == (5, 50, 6) and p.joints.shape == (5, 50, 3, 3)
    assert p.mean.shape == p.variance.shape == (50, 6) and p.std_m.shape == (50, 3)
    assert p.radius_m.shape == (50, 3) and p.capsule_radius_m.shape == (50, 2) and p.level == 0.95
    np.testing.assert_allclose(arm.bone_lengths(p.joints), np.broadcast_to([0.31, 0.26], (5, 50, 2)), atol=1e-6)


@pytest.mark.parametrize("shift, angle", [((1.3, -0.7, 0.2), 0.0), ((0.0, 0.0, 0.0), 2.1), ((-2.0, 0.5, -0.1), -1.2)])
def test_moving_or_turning_the_person_moves_the_prediction_the_same_way(shipped, shift, angle):
    obs = _moving_observation()
    rot = arm.rot_z(np.asarray(angle))
    pivot = np.array([0.4, -0.3, 0.0])  # any vertical axis
    moved = (obs - pivot) @ rot.T + pivot + np.array(shift)
    a = shipped.predict(obs, 5, seed=4)
    b = shipped.predict(moved, 5, seed=4)
    expected = (a.joints - pivot) @ rot.T + pivot + np.array(shift)
    assert np.abs(b.joints - expected).max() < 1e-3
    assert np.abs(a.mean_joints[-1] - obs[-1]).max() > 0.01  # the prediction does move: the test means something
    np.testing.assert_allclose(b.radius_m, a.radius_m, atol=1e-3)


def test_a_still_arm_stays_still_at_bench_places_and_headings(shipped):
    rows = evaluation.still_arm(shipped)
    assert len({tuple(r["shoulder_m"]) for r in rows}) >= 3 and len({r["heading_rad"] for r in rows}) >= 3
    assert max(r["wrist_drift_2s_m"] for r in rows) <= 0.02


def test_shipped_beats_the_better_baseline_and_its_radius_covers_held_out_trials(shipped, held_out_windows):
    doc = evaluation.evaluate_windows(shipped, held_out_windows, samples=5)
    acc = doc["accuracy"]
    assert acc["ade_ratio_to_best_baseline"] < 1.0
    model, best = acc["methods"]["model_mc_mean"], acc["methods"][acc["best_baseline"]]
    assert model["wrist"]["ade_m"] < best["wrist"]["ade_m"]
    combined = doc["uncertainty"]["variants"]["combined"]
    assert 0.85 <= combined["coverage"]["wrist"] <= 1.0
    assert combined["pearson_r"]["wrist"] > 0.2


def test_predicted_arm_gives_the_checker_exactly_the_reported_radius(shipped):
    from hrcplan import workspace
    from hrcplan.scene import predicted_arm
    from conftest import DISASSEMBLY

    ws = workspace.load(DISASSEMBLY)
    h = ws.human
    pred = shipped.predict(motions.observation(h), 5, 0, lengths=(h.upper_arm_length, h.forearm_length))
    checked = predicted_arm(ws, 5, 0, shipped).envelope()  # what CollisionChecker builds for K > 1
    np.testing.assert_allclose(checked.extra_radius[1:], pred.capsule_radius_m, atol=1e-12)
    np.testing.assert_allclose(checked.extra_radius[0], [0.0, 0.0], atol=1e-12)  # now: no widening
    ends = np.stack([pred.radius_m[:, :2].max(1), pred.radius_m[:, 1:].max(1)], axis=1)
    assert (pred.capsule_radius_m >= ends - 1e-12).all() and (pred.capsule_radius_m > 0).all()


def test_save_and_load_round_trip(tmp_path):
    pred = _tiny_predictor()
    pred.meta = {"seed": 3}
    pred.calibration = {"level": 0.9, "quantile": np.full((50, 3), 2.0).tolist(), "samples_k": 5, "n": 10,
                        "variant": "combined", "variants": {}}
    pred.save(tmp_path)
    back = Predictor.load(tmp_path)
    obs = _moving_observation()[None]
    np.testing.assert_array_equal(pred.sample(obs, 3)[0], back.sample(obs, 3)[0])
    assert back.meta == {"seed": 3} and back.calibration["level"] == 0.9


def test_corrupt_checkpoints_give_a_clear_error(tmp_path):
    pred = _tiny_predictor()
    path = pred.save(tmp_path / "ok")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint at all")
    with pytest.raises(InputError, match="not a readable checkpoint"):
        Predictor.load(tmp_path / "junk.pt")
    blob = torch.load(path, weights_only=True)
    blob["state_dict"]["head.bias"][0] = float("nan")
    torch.save(blob, tmp_path / "nan.pt")
    with pytest.raises(InputError, match="head.bias holds NaN"):
        Predictor.load(tmp_path / "nan.pt")
    blob = torch.load(path, weights_only=True)
    del blob["state_dict"]["sigma_head.weight"]
    torch.save(blob, tmp_path / "missing.pt")
    with pytest.raises(InputError, match="missing sigma_head.weight"):
        Predictor.load(tmp_path / "missing.pt")
    blob = torch.load(path, weights_only=True)
    blob["config"]["hidden"] = "many"
    torch.save(blob, tmp_path / "badtype.pt")
    with pytest.raises(InputError, match="config"):
        Predictor.load(tmp_path / "badtype.pt")
    with pytest.raises(InputError, match="not found"):
        Predictor.load(tmp_path / "nowhere.pt")



def test_training_on_tiny_data_learns_to_beat_zero_velocity():
    trajs = swinging_arms(12, seed=5)
    settings = training.TrainSettings(epochs=10, hidden=16, windows_per_epoch=256, batch=32, patience=10, seed=1,
                                      lr=5e-3, augment=False, cue_head=False)
    result = training.train(trajs, settings, progress=False)
    held_out = training.cut_windows(swinging_arms(3, seed=99), 10)
    acc = evaluation.evaluate_windows(result.predictor, held_out, samples=3)["accuracy"]
    zero = acc["methods"]["zero_velocity"]["wrist"]["ade_m"]
    assert acc["methods"]["model_mc_mean"]["wrist"]["ade_m"] < 0.8 * zero
    assert result.fit.best_epoch >= 1


def _swinging_and_still(n: int, seed: int) -> list[np.ndarray]:
    """``n`` circling arms and ``n`` still ones (each resting at a circling arm's first pose)."""
    swings = swinging_arms(2 * n, seed)
    return swings[:n] + [np.repeat(x[:1], len(x), axis=0) for x in swings[n:]]


def test_the_cue_head_alone_learns_where_zero_velocity_errs_and_keeps_the_mean():
    init = Predictor(ArmLSTM(PredictorConfig(hidden=8)))  # a zero mean head: the zero-velocity prediction
    settings = training.TrainSettings(head_only=True, cue_head=True, head_windows=1024, head_epochs=15, seed=2, augment=False)
    result = training.train(_swinging_and_still(8, seed=5), settings, init=init, progress=False)
    pred = result.predictor
    assert pred.config.cues == CUES and result.head["best_epoch"] >= 1
    windows = training.cut_windows(_swinging_and_still(3, seed=99), 10)
    before, after = init.sample(windows[:, :50], 3, seed=4), pred.sample(windows[:, :50], 3, seed=4)
    np.testing.assert_array_equal(before[0], after[0])  # the LSTMs and the mean head are untouched
    r = {name: evaluation.evaluate_windows(p, windows, samples=3)["uncertainty"]["variants"]["heteroscedastic"]
         ["pearson_r_all_windows"]["wrist"] for name, p in (("init", init), ("trained", pred))}
    assert r["trained"] > 0.6 and r["trained"] > r["init"] + 0.3, r


def test_motion_cues_time_the_dwell_and_see_the_lift():
    still = np.repeat(np.array([[0.0, 0, 0], [0.3, 0, -0.1], [0.5, 0, -0.2]])[None], 50, axis=0)
    cues = motion_cues(still[None])[0]
    assert cues.shape == (CUES,) and np.allclose(cues[:14], 0.0) and np.allclose(cues[14:16], 50 * motions.DT_S)
    moved = still.copy()
    moved[:25, 2, 2] -= np.linspace(0.3, 0.0, 25)  # the wrist rises 0.3 m over the first second, then rests
    lifting = still.copy()
    lifting[-3:, 2, 2] += [0.004, 0.01, 0.02]  # the lift that leads into a reach
    late, lift = motion_cues(moved[None])[0], motion_cues(lifting[None])[0]
    assert late[14] == pytest.approx(25 * motions.DT_S) and late[15] == pytest.approx(25 * motions.DT_S)
    assert lift[12] > 0.2 and lift[14] == 0.0


def test_split_is_70_15_15_with_the_validation_halved_seeded_and_disjoint():
    parts = training.split(240, seed=0)
    assert [len(parts[k]) for k in ("train", "val", "calib", "test")] == [168, 18, 18, 36]
    assert len(set(np.concatenate(list(parts.values())))) == 240
    np.testing.assert_array_equal(parts["test"], training.split(240, seed=0)["test"])


def test_conformal_quantile_covers_a_known_distribution():
    rng = np.random.default_rng(0)
    cal = rng.exponential(size=(2000, 19, 2))  # 2000 repeats of n = 19 calibration scores, 2 columns
    fresh = rng.exponential(size=(2000, 500, 2))
    q = np.stack([calibration.conformal_quantile(c, 0.9) for c in cal])  # (2000, 2)
    covered = (fresh <= q[:, None]).mean()
    naive = (fresh <= np.quantile(cal, 0.9, axis=1)[:, None]).mean()
    # rank ceil((n + 1) 0.9) = 18 of 19: coverage 18 / 20 = 0.90 exactly in expectation; the plain
    # empirical quantile under-covers (about 17.2 / 20)
    assert abs(covered - 0.90) < 0.005 and naive < 0.88
    assert np.isinf(calibration.conformal_quantile(np.arange(18.0), 0.95))  # rank ceil(19 * 0.95) = 19 > 18
    assert calibration.conformal_quantile(np.arange(19.0)[::-1], 0.95) == 18.0


def test_cleaning_removes_spikes_and_keeps_the_current_pose():
    from hrcplan.human.filtering import clean_observation

    obs = motions.synthetic_motion("A", seed=2)[100:150]
    noisy = obs.copy()
    noisy[20, 2] += [0.2, 0.0, 0.0]
    noisy[30:32, 1] = 0.0  # a dropped marker
    clean = clean_observation(noisy)
    assert np.abs(clean - obs).max() < 0.01


def test_window_types_and_the_reach_oracle_on_a_known_reach():
    # a still arm, a straight reach of the wrist from frame 40 to 70, then still again
    t = np.arange(100)
    s = np.clip((t - 40) / 30, 0, 1)
    wrist = np.stack([0.3 + 0.3 * s, 0.0 * s, -0.3 + 0.0 * s], axis=1)
    arm_ = motions.arm_ik(np.zeros((100, 3)), wrist, 0.3, 0.27)
    windows = np.stack([arm_, np.roll(arm_, 25, axis=0), np.repeat(arm_[:1], 100, axis=0)])
    moving = np.stack([(t >= 40) & (t < 70), (t >= 65) & (t < 95), np.zeros(100, bool)])
    assert list(evaluation.window_types(moving, 50)) == ["in_motion", "onset", "idle"]
    oracle = evaluation.reach_oracle(windows[:, :50], windows[:, 50:], moving)
    np.testing.assert_allclose(oracle[0], windows[0, 50:], atol=1e-12)  # the reach under way, then held
    zero = evaluation.baselines(windows[:, :50], 50)["zero_velocity"]
    np.testing.assert_allclose(oracle[1:], zero[1:])  # nothing under way: zero velocity
    study = evaluation.by_window_type(zero, windows[:, :50], windows[:, 50:], moving)
    assert study["all"]["model_ratio_to_zero_velocity"] == pytest.approx(1.0)
    assert study["in_motion"]["reach_oracle_ratio_to_zero_velocity"] == pytest.approx(0.0, abs=1e-9)
    assert study["onset"]["reach_oracle_ratio_to_zero_velocity"] == pytest.approx(1.0)
    assert sum(study[k]["share_of_zero_velocity_error"] for k in ("in_motion", "onset")) == pytest.approx(1.0)
    assert study["onset_0.4_1s"]["windows"] == 1 and "onset_0_0.4s" not in study  # its reach starts 0.64 s ahead


def test_state_mean_error_correlation_knows_what_the_onset_label_adds():
    rng = np.random.default_rng(0)
    trials = [varied_motion(s, with_moves=True) for s in range(8)]
    windows = training.cut_windows([x for x, _ in trials], 5)
    labels = training.cut_windows([m for _, m in trials], 5)
    obs, truth = windows[:, :50], windows[:, 50:]
    types = evaluation.window_types(labels, 50)
    error = rng.uniform(0.0, 0.01, (len(windows), 50, 3))
    error[types == "onset"] += 0.5  # an error only the unobservable onset label explains
    r = evaluation.error_by_state_correlation(error, obs, labels)
    assert r["plus_unannounced_onset"]["wrist"] > 0.95
    assert r["reach_under_way_and_speed"]["wrist"] < r["plus_unannounced_onset"]["wrist"] - 0.2


def test_a_linear_head_is_not_asked_of_a_cue_head_init_in_vain():
    """--linear-head with an --init whose sigma head is cue-fed: one clear error (it used to train the
    cue head anyway)."""
    init = Predictor(ArmLSTM(PredictorConfig(hidden=8, cues=CUES)))
    settings = training.TrainSettings(epochs=1, windows_per_epoch=32, batch=32, cue_head=False, augment=False)
    with pytest.raises(InputError, match="not made linear"):
        training.train(swinging_arms(6, seed=1), settings, init=init, progress=False)


def test_the_bootstrap_interval_of_r_holds_the_truth_and_widens_for_correlated_windows():
    rng = np.random.default_rng(1)
    u = rng.uniform(0.1, 1.0, 400)
    e = u * rng.chisquare(3, 400)  # an error whose spread the uncertainty sets
    lo, hi = evaluation.pearson_ci(e, u, seed=0)
    assert lo < evaluation._pearson(e, u) < hi and 0.0 < lo and hi - lo < 0.3
    # 40 trajectories of 10 identical windows: as much information as 40 windows, not 400
    u10, e10 = np.repeat(u[:40], 10), np.repeat(e[:40], 10)
    by_window = np.diff(evaluation.pearson_ci(e10, u10, seed=0))[0]
    by_trajectory = np.diff(evaluation.pearson_ci(e10, u10, np.repeat(np.arange(40), 10), seed=0))[0]
    assert by_trajectory > 2.5 * by_window
    assert list(training.window_sources([np.zeros((120, 3, 3)), np.zeros((99, 3, 3)), np.zeros((100, 3, 3))], 10)) \
        == [0, 0, 0, 2]
    # two files' labels, each from 0: kept apart, in order (a file with no windows adds none)
    assert list(training.distinct_sources([np.array([0, 0, 2]), np.zeros(0, int), np.array([0, 1])])) == [0, 0, 2, 3, 4]


def test_the_plan_oracle_knows_the_reach_but_not_its_onset():
    # still, a reach of the wrist over frames 70-100, still again; one window: observed 0-49, truth 50-99
    t = np.arange(160)
    s = np.clip((t - 70) / 30, 0, 1)
    wrist = np.stack([0.3 + 0.3 * s, 0.0 * s, -0.3 + 0.0 * s], axis=1)
    traj = motions.arm_ik(np.zeros((160, 3)), wrist, 0.3, 0.27)
    moving = (t >= 70) & (t < 100)
    under_way, delay, dwell = bounds.window_clock(moving, 50, 10, 100)
    assert not under_way[0] and delay[0] == 21 and dwell[0] == 50 and under_way[3] and dwell[6] == 10
    truth = traj[50:100]
    known = np.eye(51)[20]  # the prior knows the delay: the truth
    np.testing.assert_allclose(bounds.plan_oracle(traj, moving, 49, 50, known), truth, atol=1e-6)
    unsure = 0.4 * known + 0.6 * np.eye(51)[-1]  # more likely not within the horizon: the median rests
    np.testing.assert_allclose(bounds.plan_oracle(traj, moving, 49, 50, unsure), np.repeat(traj[49:50], 50, 0),
                               atol=1e-6)
    likely = 0.7 * known + 0.3 * np.eye(51)[-1]
    assert bounds.ade(bounds.plan_oracle(traj, moving, 49, 50, likely)[None], truth[None])[0] < 1e-6
    rests = np.eye(51)[-1]
    windows = bounds.plan_oracle_windows([traj], [moving], 50, 50, 10, np.repeat(rests[None], 6, 0), exact_within=25)
    np.testing.assert_allclose(windows[0], truth, atol=1e-6)  # an onset 21 steps ahead is within 25: known
    np.testing.assert_allclose(windows[3], traj[np.minimum(np.arange(80, 130), 100)])  # under way: to its end, held
    prior = bounds.onset_prior(np.array([3, 3, 200]), np.array([0, 0, 60]), 50)
    assert prior[0, 2] == 1.0 and prior[-1, -1] == 1.0 and np.allclose(prior[2], [0, 0, 2 / 3] + [0] * 47 + [1 / 3])


def test_the_reach_forecast_knows_the_reach_under_way_and_only_onsets_it_is_told():
    t = np.arange(160)
    s = np.clip((t - 70) / 30, 0, 1)
    traj = motions.arm_ik(np.zeros((160, 3)), np.stack([0.3 + 0.3 * s, 0.0 * s, -0.3 + 0.0 * s], axis=1), 0.3, 0.27)
    moving = (t >= 70) & (t < 100)
    # under way at frame 80: the truth to the reach's end (frame 100), then held there
    np.testing.assert_allclose(bounds.reach_forecast(traj, moving, 80, 50), traj[np.minimum(np.arange(81, 131), 100)])
    # 5 steps before the onset: held (zero velocity) unless told onsets within 10 steps, then the truth
    np.testing.assert_allclose(bounds.reach_forecast(traj, moving, 65, 50), np.repeat(traj[65:66], 50, 0), atol=1e-9)
    np.testing.assert_allclose(bounds.reach_forecast(traj, moving, 65, 50, bounds.LEAD_IN_STEPS), traj[66:116],
                               atol=1e-6)
    # 15 steps before: beyond the lead-in, held even when told
    np.testing.assert_allclose(bounds.reach_forecast(traj, moving, 55, 50, bounds.LEAD_IN_STEPS),
                               np.repeat(traj[55:56], 50, 0), atol=1e-9)
    # a horizon shorter than the lead-in (the motion's end) knows no onset past it
    np.testing.assert_allclose(bounds.reach_forecast(traj, moving, 65, 3, bounds.LEAD_IN_STEPS),
                               np.repeat(traj[65:66], 3, 0), atol=1e-9)


def test_the_card_says_r_over_the_poses_is_every_window_when_nothing_was_drawn():
    from hrcplan.human import model_card

    row = {"pearson_r": {"elbow": 0.3, "wrist": 0.2}, "pearson_r_per_step": {"elbow": 0.3, "wrist": 0.2},
           "pearson_r_all_windows": {"elbow": 0.3, "wrist": 0.2},
           "pearson_r_all_windows_ci95": {"elbow": [-0.02, 0.5], "wrist": [0.1, 0.4]}}
    unc = {"poses": 97, "bootstrap": "1000 draws of trajectories", "variants": {"combined": row}}
    every = model_card._uncertainty_table("x", unc, windows=97)
    assert "r (poses): the same, every window" in every["note"] and "[-0.020, 0.500]" in every["rows"][0]
    assert "drawn with the seed" in model_card._uncertainty_table("x", unc, windows=3150)["note"]


def test_motion_cues_see_the_reach_under_way_its_age_and_way_so_far():
    arm_ = np.repeat(np.array([[0.0, 0, 0], [0.3, 0, -0.1], [0.5, 0, -0.2]])[None], 50, axis=0)
    arm_[30:, 1:, 0] += 0.5 * motions.DT_S * np.arange(1, 21)[:, None]  # elbow and wrist at 0.5 m/s along x, 20 steps
    cues = motion_cues(arm_[None])[0]
    np.testing.assert_allclose(cues[24:27], [0.5, 0.0, 0.0], atol=1e-9)  # the wrist's velocity
    np.testing.assert_allclose(cues[27:30], 0.0, atol=1e-9)  # no acceleration
    np.testing.assert_allclose(cues[30:33], [0.5, 0.0, 0.0], atol=1e-9)  # the elbow's velocity
    np.testing.assert_allclose(cues[33:35], 20 * motions.DT_S)  # the motion's age at both speeds
    np.testing.assert_allclose(cues[35:38], [0.4, 0.0, 0.0], atol=1e-9)  # the way so far, m (20 steps of 2 cm)
    still = motion_cues(np.repeat(arm_[:1], 50, axis=0)[None])[0]
    assert np.allclose(still[24:], 0.0)


def test_an_mlp_mean_head_starts_at_the_inits_prediction_then_learns_to_beat_zero_velocity():
    init = _tiny_predictor()
    upgraded = training._upgraded(init, cues=True, mean_hidden=16)
    assert upgraded.config.mean_hidden == 16 and upgraded.config.cues == CUES
    obs = np.stack([_moving_observation(3), _moving_observation(5)])
    np.testing.assert_allclose(init.sample(obs, 2, seed=1)[0], upgraded.sample(obs, 2, seed=1)[0], atol=1e-9)
    settings = training.TrainSettings(epochs=10, hidden=16, windows_per_epoch=256, batch=32, patience=10, seed=1,
                                      lr=5e-3, augment=False, cue_head=True, mean_hidden=32, head_windows=256,
                                      head_epochs=2)
    result = training.train(swinging_arms(12, seed=5), settings, progress=False)
    held_out = training.cut_windows(swinging_arms(3, seed=99), 10)
    acc = evaluation.evaluate_windows(result.predictor, held_out, samples=3)["accuracy"]
    assert acc["methods"]["model_mc_mean"]["wrist"]["ade_m"] < 0.8 * acc["methods"]["zero_velocity"]["wrist"]["ade_m"]
    assert result.predictor.config.mean_hidden == 32
    assert any(p.abs().sum() > 0 for p in result.predictor.model.mean_mlp[-1].parameters())


def test_an_mlp_mean_head_needs_the_cues():
    with pytest.raises(ValueError, match="mean_hidden"):
        PredictorConfig.from_dict({"mean_hidden": 8})
    settings = training.TrainSettings(epochs=1, windows_per_epoch=32, batch=32, cue_head=False, mean_hidden=8,
                                      augment=False)
    with pytest.raises(InputError, match="add --cue-head"):
        training.train(swinging_arms(6, seed=1), settings, progress=False)


def test_validation_weights_per_split_group_choose_what_early_stopping_watches():
    """--val-weights 1,0: the epoch is picked by the first group's validation windows alone; 1,1:
    each group's mean weighs the same; the history keeps each group's loss; a weight per group."""
    trajs = swinging_arms(16, seed=4)
    groups = np.repeat([0, 1], 8)
    settings = training.TrainSettings(epochs=3, hidden=8, windows_per_epoch=64, batch=32, patience=10, seed=1,
                                      augment=False, cue_head=False, val_weights=(1.0, 0.0), schedule="cosine")
    result = training.train(trajs, settings, progress=False, groups=groups)
    rows = result.fit.history
    assert all(set(r["val_by"]) == {"group 0", "group 1"} for r in rows)
    assert all(r["val_loss"] == pytest.approx(r["val_by"]["group 0"]) for r in rows)
    assert rows[-1]["lr"] == pytest.approx(0.0, abs=1e-12)  # cosine over the 3 epochs
    even = training.train(trajs, replace(settings, val_weights=(1.0, 1.0), epochs=1), progress=False, groups=groups)
    row = even.fit.history[0]  # each group's mean weighs the same, however many windows it has
    assert row["val_loss"] == pytest.approx((row["val_by"]["group 0"] + row["val_by"]["group 1"]) / 2)
    with pytest.raises(InputError, match="one weight per split group"):
        training.train(trajs, replace(settings, val_weights=(1.0,)), progress=False, groups=groups)
    with pytest.raises(InputError, match="at least one group"):
        training.train(trajs, replace(settings, val_weights=(0.0, 0.0)), progress=False, groups=groups)


def test_a_path_encoder_starts_at_the_inits_prediction_and_its_dropout_spreads_it():
    init = _tiny_predictor()
    upgraded = training._upgraded(init, cues=False, path_frames=10)
    obs = np.stack([_moving_observation(3), _moving_observation(5)])
    for part in range(2):  # joints and sigma, the same MC masks of the LSTMs
        np.testing.assert_allclose(init.sample(obs, 3, seed=1)[part], upgraded.sample(obs, 3, seed=1)[part], atol=1e-9)
    model = upgraded.model
    torch.nn.init.normal_(model.path_head.weight, std=0.1)  # a trained encoder says something
    moved = upgraded.sample(obs, 3, seed=1)[0]
    assert np.abs(moved - init.sample(obs, 3, seed=1)[0]).max() > 1e-3
    enc = upgraded.encode(obs[:1])
    masks = model.sample_masks(2, torch.Generator().manual_seed(0))
    assert len(masks) == 5 and masks[-1].shape == (2, 128)
    lstm_kept = [torch.ones_like(m) for m in masks[:3]] + masks[3:]  # only the encoder's units dropped
    increments, _ = model(enc.x.repeat(2, 1, 1), lstm_kept, enc.cues.repeat(2, 1))
    assert (increments[0] - increments[1]).abs().max() > 0


def test_the_path_encoder_learns_what_the_lstm_state_does_not_give():
    """Fine-tuned on the swinging arms, the prediction gets worse when the encoder's part is removed."""
    settings = training.TrainSettings(epochs=8, hidden=16, windows_per_epoch=256, batch=32, patience=8, seed=1,
                                      lr=5e-3, augment=False, path_frames=12)
    result = training.train(swinging_arms(12, seed=5), settings, init=_tiny_predictor(), progress=False)
    pred = result.predictor
    held_out = training.cut_windows(swinging_arms(3, seed=99), 10)
    ade = lambda: evaluation.evaluate_windows(pred, held_out, samples=3)["accuracy"]["methods"]  # noqa: E731
    with_path = ade()
    assert with_path["model_mc_mean"]["wrist"]["ade_m"] < 0.8 * with_path["zero_velocity"]["wrist"]["ade_m"]
    with torch.no_grad():
        pred.model.path_head.weight.zero_()
        pred.model.path_head.bias.zero_()
    assert ade()["model_mc_mean"]["wrist"]["ade_m"] > 1.2 * with_path["model_mc_mean"]["wrist"]["ade_m"]


def test_an_init_whose_path_encoder_reads_other_frames_is_refused():
    init = training._upgraded(_tiny_predictor(), cues=False, path_frames=10)
    kept = training._upgraded(init, cues=True)
    assert kept.config.path_frames == 10 and kept.config.cues == CUES
    with pytest.raises(InputError, match="reads 10 frames, not 12"):
        training._upgraded(init, cues=False, path_frames=12)
    with pytest.raises(ValueError, match="path_frames"):
        PredictorConfig.from_dict({"path_frames": 50})
