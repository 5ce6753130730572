"""The paper's prediction studies on held-out windows (2 s observed + 2 s ground truth).

* accuracy: ADE/FDE (m) of elbow and wrist of the MC mean vs constant- and zero-velocity baselines;
* Table II: mean std (m) of elbow and wrist and inference time (s) for K = 5, 10, 20;
* Fig. 6: predictive error vs quantified uncertainty over 200 test poses, Pearson r across poses
  (both averaged over the horizon) and across all (pose, predicted step) pairs;
* calibration: per joint, the scale c on ``std_m`` such that a ball of radius c * std_m holds
  ``level`` of the validation errors, and the share of test errors it holds.

Errors and spreads are per window averages over the 50 predicted steps unless named "fde".
"""

from __future__ import annotations

import time

import numpy as np

from hrcplan.human.arm import ELBOW, WRIST, bone_lengths, reconstruct
from hrcplan.human.filtering import clean_observation
from hrcplan.human.motions import DT_S
from hrcplan.human.predictor import Predictor

JOINTS = {"elbow": ELBOW, "wrist": WRIST}


def sample_joints(predictor: Predictor, observed: np.ndarray, samples: int, seed: int = 0,
                  chunk: int = 64) -> np.ndarray:
    """MC-dropout joint samples (B, K, M, 3, 3), m, for observations (B, N, 3, 3).

    Each window is reconstructed from its cleaned last shoulder and its own median bone lengths.
    """
    out = []
    for i in range(0, len(observed), chunk):
        obs = observed[i:i + chunk]
        bones = predictor.sample_bones(obs, samples, seed + i)
        lengths = np.median(bone_lengths(obs), axis=1)  # (b, 2)
        shoulder = clean_observation(obs)[:, -1, 0][:, None, None, :]
        out.append(reconstruct(shoulder, bones, lengths[:, 0, None, None, None], lengths[:, 1, None, None, None]))
    return np.concatenate(out)


def baselines(observed: np.ndarray, steps: int) -> dict[str, np.ndarray]:
    """Constant- and zero-velocity extrapolations (B, M, 3, 3) of the cleaned observations (B, N, 3, 3)."""
    clean = clean_observation(observed)
    last, velocity = clean[:, -1], (clean[:, -1] - clean[:, -2]) / DT_S
    horizon = (np.arange(1, steps + 1) * DT_S)[None, :, None, None]
    return {"constant_velocity": last[:, None] + velocity[:, None] * horizon,
            "zero_velocity": np.repeat(last[:, None], steps, axis=1)}


def displacement_errors(pred: np.ndarray, truth: np.ndarray) -> dict[str, dict[str, float]]:
    """ADE and FDE (m) of elbow and wrist between joints (B, M, 3, 3)."""
    dist = np.linalg.norm(pred - truth, axis=-1)  # (B, M, 3)
    return {name: {"ade_m": float(dist[..., j].mean()), "fde_m": float(dist[:, -1, j].mean())}
            for name, j in JOINTS.items()}


def accuracy(predictor: Predictor, windows: np.ndarray, samples: int = 5, seed: int = 0) -> dict:
    """ADE/FDE of the MC mean and of the baselines on ``windows`` (B, 100, 3, 3)."""
    n = predictor.config.observed
    obs, truth = windows[:, :n], windows[:, n:]
    mean = sample_joints(predictor, obs, samples, seed).mean(axis=1)
    methods = {"lstm_mc_mean": mean, **baselines(obs, truth.shape[1])}
    out = {name: displacement_errors(pred, truth) for name, pred in methods.items()}
    best = min(("constant_velocity", "zero_velocity"),
               key=lambda m: out[m]["elbow"]["ade_m"] + out[m]["wrist"]["ade_m"])
    score = {m: out[m]["elbow"]["ade_m"] + out[m]["wrist"]["ade_m"] for m in methods}
    return {"windows": len(windows), "samples_k": samples, "methods": out, "best_baseline": best,
            "ade_ratio_to_best_baseline": score["lstm_mc_mean"] / score[best]}


def _spread_and_error(joints: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per window, step and joint (B, M, 3): the sample std (m, ddof 1) and the mean's error (m)."""
    std = np.sqrt(joints.var(axis=1, ddof=1).sum(axis=-1))
    err = np.linalg.norm(joints.mean(axis=1) - truth, axis=-1)
    return std, err


def sampling_table(predictor: Predictor, windows: np.ndarray, ks=(5, 10, 20), seed: int = 0,
                   timing_repeats: int = 20) -> list[dict]:
    """Table II: for each K, mean std (m) of elbow and wrist and the inference time (s) of one prediction."""
    n = predictor.config.observed
    rows = []
    for k in ks:
        std, _ = _spread_and_error(sample_joints(predictor, windows[:, :n], k, seed), windows[:, n:])
        obs = windows[0, :n]
        predictor.predict(obs, k, seed)  # warm-up
        times = [predictor.predict(obs, k, seed + r).inference_time_s for r in range(timing_repeats)]
        rows.append({"samples_k": k, "elbow_std_m": float(std[..., ELBOW].mean()),
                     "wrist_std_m": float(std[..., WRIST].mean()),
                     "inference_time_s": float(np.median(times))})
    base = rows[0]
    for row in rows:
        row["increase_vs_first"] = {key: row[key] / base[key] - 1.0
                                    for key in ("elbow_std_m", "wrist_std_m", "inference_time_s")}
    return rows


def uncertainty_study(predictor: Predictor, windows: np.ndarray, poses: int = 200, samples: int = 5,
                      seed: int = 0) -> dict:
    """Fig. 6: error vs uncertainty (both averaged over the horizon) for ``poses`` random windows."""
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(windows), size=min(poses, len(windows)), replace=False))
    n = predictor.config.observed
    std_steps, err_steps = _spread_and_error(sample_joints(predictor, windows[pick, :n], samples, seed),
                                             windows[pick, n:])  # (P, M, 3)
    std, err = std_steps.mean(axis=1), err_steps.mean(axis=1)  # (P, 3)
    return {"poses": len(pick), "samples_k": samples,
            "pearson_r": {name: float(np.corrcoef(err[:, j], std[:, j])[0, 1]) for name, j in JOINTS.items()},
            "pearson_r_per_step": {name: float(np.corrcoef(err_steps[..., j].ravel(), std_steps[..., j].ravel())[0, 1])
                                   for name, j in JOINTS.items()},
            "error_m": {name: err[:, j] for name, j in JOINTS.items()},
            "std_m": {name: std[:, j] for name, j in JOINTS.items()}}


def calibrate(predictor: Predictor, val_windows: np.ndarray, test_windows: np.ndarray,
              level: float = 0.95, samples: int = 5, seed: int = 0) -> dict:
    """Fit, per joint, the radius scale c (radius = c * std_m) on validation; report test coverage."""
    n = predictor.config.observed

    def ratios(windows):
        std, err = _spread_and_error(sample_joints(predictor, windows[:, :n], samples, seed), windows[:, n:])
        return err / np.maximum(std, 1e-9)

    val = ratios(val_windows)
    test = ratios(test_windows) if len(test_windows) else None
    out = {"level": level, "samples_k": samples, "scale": {}, "coverage_val": {}, "coverage_test": {},
           "coverage_test_uncalibrated": {}}
    gaussian = 1.6142  # isotropic 3D Gaussian: P(|e| < 1.6142 * std_m) = 0.95 (chi2_3 quantile, sqrt(7.815 / 3))
    for name, j in JOINTS.items():
        scale = float(np.quantile(val[..., j], level))
        out["scale"][name] = scale
        out["coverage_val"][name] = float((val[..., j] <= scale).mean())
        if test is not None:
            out["coverage_test"][name] = float((test[..., j] <= scale).mean())
            out["coverage_test_uncalibrated"][name] = float((test[..., j] <= gaussian).mean())
    return out


def inference_timing(predictor: Predictor, observed: np.ndarray, samples: int = 20, repeats: int = 10,
                     seed: int = 0) -> dict:
    """Seconds for K samples as one batched pass vs K sequential single-sample passes (median of repeats)."""
    def batched():
        predictor.sample_bones(observed[None], samples, seed)

    def sequential():
        for k in range(samples):
            predictor.sample_bones(observed[None], 1, seed + k)

    batched(), sequential()  # warm-up
    result = {}
    for name, fn in (("batched_s", batched), ("sequential_s", sequential)):
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
        result[name] = float(np.median(times))
    result["speedup"] = result["sequential_s"] / result["batched_s"]
    return result


def held_out(trajs: list[np.ndarray], split_seed: int, stride: int = 10) -> dict[str, np.ndarray]:
    """Validation and test windows (W, 100, 3, 3) of the seeded 70/15/15 split of ``trajs``."""
    from hrcplan.human.training import cut_windows, split

    parts = split(len(trajs), split_seed)
    return {name: cut_windows([trajs[i] for i in parts[name]], stride) for name in ("val", "test")}


def report(predictor: Predictor, trajs: list[np.ndarray], split_seed: int, seed: int = 0,
           studies: bool = True) -> dict:
    """Accuracy and calibration on the split of ``trajs``; with ``studies`` also Table II and Fig. 6."""
    sets = held_out(trajs, split_seed)
    test = sets["test"] if len(sets["test"]) else sets["val"]
    doc = {"split_seed": split_seed, "windows": {k: len(v) for k, v in sets.items()},
           "accuracy": accuracy(predictor, test, 5, seed),
           "calibration": calibrate(predictor, sets["val"], sets["test"], seed=seed)}
    if studies:
        doc["table_ii"] = sampling_table(predictor, test, seed=seed)
        doc["uncertainty_study"] = uncertainty_study(predictor, test, seed=seed)
    return doc
