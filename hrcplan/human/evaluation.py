"""How good the predictor is, measured on windows it never trained on (2 s observed + 2 s truth).

* accuracy: ADE/FDE (m) of shoulder, elbow and wrist of the MC mean beside the zero- and
  constant-velocity extrapolations of the same cleaned observation;
* uncertainty: for each variant — ``mc_dropout`` (the sample spread, paper Eq. 4),
  ``heteroscedastic`` (the sigma head alone), ``combined`` (both, what the radius scales) and
  ``combined_by_state`` (the radius itself with each motion state's own quantile) and
  ``combined_state_and_pooled`` (the radius with the larger of the state's and the pooled quantile) — Pearson r
  between uncertainty and error across >= 200 poses (horizon means), across (pose, step) pairs
  and across all windows (horizon means, with a bootstrap 95 % interval over trajectories), and the
  coverage and mean radius of its split-conformal
  95 % interval; and for the pooled and the per-state radius, per motion state and window type,
  the coverage and the mean radius beside the empirical 95 % error a few steps ahead;
* still arm: the predicted wrist drift (m) at 2 s from a motionless observation at bench poses,
  places and headings;
* Table II: mean MC spread and inference time for K = 5, 10, 20.

Errors and uncertainties are per window, step and joint (B, M, 3) unless averaged.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from hrcplan.errors import InputError
from hrcplan.human import calibration as conformal
from hrcplan.human.arm import ELBOW, SHOULDER, WRIST, rot_z
from hrcplan.human.filtering import clean_observation
from hrcplan.human.motions import DT_S, arm_ik
from hrcplan.human.predictor import (BY_STATE, RADIUS_VARIANTS, STATE_AND_POOLED, STATE_EDGES_M_S, STATES, Predictor,
                                     combined_uncertainty)

JOINTS = {"shoulder": SHOULDER, "elbow": ELBOW, "wrist": WRIST}
VARIANTS = ("mc_dropout", "heteroscedastic", "combined", BY_STATE, STATE_AND_POOLED)
LEVEL = 0.95
SAMPLES_K = 5
BOOTSTRAP_DRAWS = 1000
TABLE_STEPS = (4, 12, 24, 49)  # 0.2, 0.52, 1.0 and 2.0 s ahead
ONSET_BINS_S = ((0.0, 0.4), (0.4, 1.0), (1.0, 2.0))  # onset windows by how far ahead the reach starts: within
# 0.4 s the lead-in (0.15-0.4 s before the transport) is under way at the last observed frame


def predict_windows(predictor: Predictor, observed: np.ndarray, samples: int = SAMPLES_K, seed: int = 0,
                    chunk: int = 128, advance: Callable[[int], None] | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """MC joints (B, K, M, 3, 3) m and sigma (B, K, M, 3) m for observations (B, N, 3, 3), in chunks;
    ``advance(n)`` is called after each chunk of n windows (a progress bar)."""
    joints, sigma = [], []
    for i in range(0, len(observed), chunk):
        j, s = predictor.sample(observed[i:i + chunk], samples, seed + i)
        joints.append(j)
        sigma.append(s)
        if advance is not None:
            advance(len(j))
    return np.concatenate(joints), np.concatenate(sigma)


def uncertainties(joints: np.ndarray, sigma: np.ndarray) -> dict[str, np.ndarray]:
    """Each variant's uncertainty (B, M, 3), m, from MC joints (B, K, M, 3, 3) and sigma (B, K, M, 3)."""
    epistemic = np.sqrt(joints.var(axis=1, ddof=1).sum(-1)) if joints.shape[1] > 1 else np.zeros(sigma.shape[:1] + sigma.shape[2:])
    return {"mc_dropout": epistemic, "heteroscedastic": np.sqrt(3.0 * np.square(sigma).mean(axis=1)),
            "combined": combined_uncertainty(joints, sigma)}


def baselines(observed: np.ndarray, steps: int) -> dict[str, np.ndarray]:
    """Constant- and zero-velocity extrapolations (B, M, 3, 3) of the cleaned observations (B, N, 3, 3)."""
    clean = clean_observation(observed)
    last, velocity = clean[:, -1], (clean[:, -1] - clean[:, -2]) / DT_S
    horizon = (np.arange(1, steps + 1) * DT_S)[None, :, None, None]
    return {"constant_velocity": last[:, None] + velocity[:, None] * horizon,
            "zero_velocity": np.repeat(last[:, None], steps, axis=1)}


def displacement_errors(pred: np.ndarray, truth: np.ndarray) -> dict[str, dict[str, float]]:
    """ADE and FDE (m) of each joint between joints (B, M, 3, 3)."""
    dist = np.linalg.norm(pred - truth, axis=-1)  # (B, M, 3)
    return {name: {"ade_m": float(dist[..., j].mean()), "fde_m": float(dist[:, -1, j].mean())}
            for name, j in JOINTS.items()}


def _accuracy(mean: np.ndarray, observed: np.ndarray, truth: np.ndarray, samples: int) -> dict:
    methods = {"model_mc_mean": mean, **baselines(observed, truth.shape[1])}
    out = {name: displacement_errors(pred, truth) for name, pred in methods.items()}
    score = {m: out[m]["elbow"]["ade_m"] + out[m]["wrist"]["ade_m"] for m in methods}
    best = min(("constant_velocity", "zero_velocity"), key=score.get)
    per_joint = {}
    for joint in ("elbow", "wrist"):
        base = min(out[m][joint]["ade_m"] for m in ("constant_velocity", "zero_velocity"))
        per_joint[joint] = out["model_mc_mean"][joint]["ade_m"] / base
    return {"windows": len(truth), "samples_k": samples, "methods": out, "best_baseline": best,
            "ade_ratio_to_best_baseline": score["model_mc_mean"] / score[best],
            "ade_ratio_to_best_baseline_per_joint": per_joint}


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.ravel(a), np.ravel(b)
    if a.std() < 1e-15 or b.std() < 1e-15:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def pearson_ci(a: np.ndarray, b: np.ndarray, groups: np.ndarray | None = None, seed: int = 0,
               draws: int = BOOTSTRAP_DRAWS) -> list[float]:
    """Bootstrap 95 % interval of Pearson r between ``a`` and ``b`` (B,): resampling the ``groups``
    (B,) labels (e.g. the trajectory each window is cut from: windows of one trajectory are not
    independent) with replacement, each drawn group bringing all its windows; windows if None."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    _, member = np.unique(np.arange(len(a)) if groups is None else np.asarray(groups), return_inverse=True)
    n = member.max() + 1
    counts = np.random.default_rng(seed).multinomial(n, np.full(n, 1.0 / n), size=draws)  # (draws, groups)
    w = counts[:, member].astype(float)  # (draws, B) weight of each window in each draw
    w /= w.sum(axis=1, keepdims=True)
    da, db = a[None] - (w * a).sum(1, keepdims=True), b[None] - (w * b).sum(1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = (w * da * db).sum(1) / np.sqrt((w * da ** 2).sum(1) * (w * db ** 2).sum(1))
    return [float(np.nanquantile(r, 0.025)), float(np.nanquantile(r, 0.975))]


def _uncertainty(error: np.ndarray, unc: dict[str, np.ndarray], poses: int, seed: int,
                 quantiles: dict[str, np.ndarray] | None, groups: np.ndarray | None = None) -> dict:
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(error), size=min(poses, len(error)), replace=False))
    out = {"poses": len(pick), "bootstrap": f"{BOOTSTRAP_DRAWS} draws of " + ("windows" if groups is None
                                                                            else "trajectories"), "variants": {}}
    for name, u in unc.items():
        row = {"pearson_r": {j: _pearson(error[pick].mean(1)[:, i], u[pick].mean(1)[:, i])
                             for j, i in JOINTS.items() if j != "shoulder"},
               "pearson_r_per_step": {j: _pearson(error[pick][..., i], u[pick][..., i])
                                      for j, i in JOINTS.items() if j != "shoulder"},
               "pearson_r_all_windows": {j: _pearson(error.mean(1)[:, i], u.mean(1)[:, i])
                                         for j, i in JOINTS.items() if j != "shoulder"},
               "pearson_r_all_windows_ci95": {j: pearson_ci(error.mean(1)[:, i], u.mean(1)[:, i], groups, seed)
                                              for j, i in JOINTS.items() if j != "shoulder"},
               "mean_uncertainty_m": {j: float(u[..., i].mean()) for j, i in JOINTS.items()}}
        if quantiles is not None and name in quantiles:
            radius = quantiles[name][None] * u
            cover = conformal.coverage(error, radius)  # (M, 3)
            row["coverage"] = {j: float(cover[:, i].mean()) for j, i in JOINTS.items()}
            row["coverage_min_step"] = {j: float(cover[:, i].min()) for j, i in JOINTS.items()}
            row["mean_radius_m"] = {j: float(np.where(np.isfinite(radius[..., i]), radius[..., i], np.nan).mean())
                                    for j, i in JOINTS.items()}
        out["variants"][name] = row
    out["pose_indices"] = pick
    return out


def radius_table(error: np.ndarray, radius: np.ndarray, groups: np.ndarray, steps=TABLE_STEPS) -> dict:
    """Per group of windows (``groups`` (B,) names): windows, coverage over all steps and its
    worst step, and at each of ``steps`` the mean radius and the empirical 95 % quantile of the
    error (m) of elbow and wrist, from errors and radii (B, M, 3) m."""
    out = {}
    for name in np.unique(groups):
        m = groups == name
        cover = conformal.coverage(error[m], radius[m])  # (M, 3)
        row = {"windows": int(m.sum()), "coverage": {}, "coverage_min_step": {}, "steps_s": [(k + 1) * DT_S for k in steps],
               "mean_radius_m": {}, "error_95_m": {}}
        for joint in ("elbow", "wrist"):
            i = JOINTS[joint]
            row["coverage"][joint] = float(cover[:, i].mean())
            row["coverage_min_step"][joint] = float(cover[:, i].min())
            row["mean_radius_m"][joint] = [float(radius[m][:, k, i].mean()) for k in steps]
            row["error_95_m"][joint] = [float(np.quantile(error[m][:, k, i], 0.95)) for k in steps]
        out[str(name)] = row
    return out


def window_types(moving: np.ndarray, observed: int) -> np.ndarray:
    """The type (B,) of each window from its reach labels ``moving`` (B, T) bool: "in_motion" (a reach
    at the last observed frame), "onset" (not reaching then, but a reach starts within the horizon;
    only a lead-in, in the generator's data from 0.15-0.4 s before the transport, or the rhythm of
    the dwell can announce it) or "idle" (no reach at the last observed frame nor in the horizon)."""
    moving = np.asarray(moving, bool)
    now, ahead = moving[:, observed - 1], moving[:, observed:].any(axis=1)
    return np.where(now, "in_motion", np.where(ahead, "onset", "idle"))


def reach_oracle(observed: np.ndarray, truth: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """An upper bound on what extrapolating motion in progress can do (B, M, 3, 3) m: the truth
    until the reach in progress at the last observed frame ends (its first frame out of the reach,
    where it arrives), then held there; the zero-velocity
    prediction for windows with no reach in progress. ``moving`` (B, N + M) bool reach labels."""
    n = observed.shape[1]
    out = baselines(observed, truth.shape[1])["zero_velocity"]
    for w in np.flatnonzero(moving[:, n - 1]):
        ahead = moving[w, n:]
        end = int(np.argmin(ahead)) + 1 if not ahead.all() else len(ahead)  # through the reach's end point
        out[w, :end], out[w, end:] = truth[w, :end], truth[w, end - 1]
    return out


def by_window_type(mean: np.ndarray, observed: np.ndarray, truth: np.ndarray, moving: np.ndarray) -> dict:
    """ADE (elbow + wrist) of the MC ``mean`` (B, M, 3, 3) and of :func:`reach_oracle` over the zero-velocity
    ADE, over all windows and per :func:`window_types`, with each type's share of windows and of the
    zero-velocity error: how much of the error any predictor of this data can remove; the onset windows
    also by how far ahead the reach starts (:data:`ONSET_BINS_S`)."""
    zero = baselines(observed, truth.shape[1])["zero_velocity"]
    ade = lambda p: np.linalg.norm(p - truth, axis=-1)[..., [ELBOW, WRIST]].mean(axis=(1, 2))  # noqa: E731
    e_model, e_zero, e_oracle = ade(mean), ade(zero), ade(reach_oracle(observed, truth, moving))
    types = window_types(moving, observed.shape[1])
    lead_s = (np.argmax(np.asarray(moving, bool)[:, observed.shape[1]:], axis=1) + 1) * DT_S  # onset's time ahead
    subsets = {"all": np.ones(len(types), bool), "in_motion": types == "in_motion", "onset": types == "onset",
               **{f"onset_{lo:g}_{hi:g}s": (types == "onset") & (lead_s > lo) & (lead_s <= hi) for lo, hi in ONSET_BINS_S},
               "idle": types == "idle"}
    out = {}
    for name, m in subsets.items():
        if not m.any():
            continue
        out[name] = {"windows": int(m.sum()), "share_of_windows": float(m.mean()),
                     "share_of_zero_velocity_error": float(e_zero[m].sum() / e_zero.sum()),
                     "zero_velocity_ade_m": float(e_zero[m].mean()),
                     "model_ratio_to_zero_velocity": float(e_model[m].sum() / e_zero[m].sum()),
                     "reach_oracle_ratio_to_zero_velocity": float(e_oracle[m].sum() / e_zero[m].sum())}
    return out


def error_by_state_correlation(error: np.ndarray, observed: np.ndarray, moving: np.ndarray, bins: int = 10) -> dict:
    """How well an uncertainty that knew a window's state could rank its error: Pearson r between the
    horizon-mean error (B, M, 3) m of each window and the mean error of the windows in the same cell
    (in-sample). Cells: ``wrist_speed``, the decile of the wrist's speed over the last 0.12 s of the
    cleaned observation; ``reach_under_way_and_speed``, that decile and whether a reach is under way
    at the last observed frame by the generator's labels ``moving`` (B, T) — optimistic for what an
    observation shows, since the first frames of a reach hardly move; ``plus_unannounced_onset``,
    those cells split by whether a reach starts inside the horizon, which an observation shows at
    most through a lead-in or the dwell's rhythm."""
    clean = clean_observation(observed)
    speed = np.linalg.norm(clean[:, -1, WRIST] - clean[:, -4, WRIST], axis=-1) / (3 * DT_S)
    decile = np.digitize(speed, np.quantile(speed, np.linspace(0, 1, bins + 1)[1:-1]))
    types = window_types(moving, observed.shape[1])
    seen = decile * 2 + (types == "in_motion")
    cells = {"wrist_speed": decile, "reach_under_way_and_speed": seen,
             "plus_unannounced_onset": seen * 2 + (types == "onset")}
    per_window = error.mean(axis=1)  # (B, 3)
    out = {}
    for name, cell in cells.items():
        _, index = np.unique(cell, return_inverse=True)
        out[name] = {}
        for joint in ("elbow", "wrist"):
            e = per_window[:, JOINTS[joint]]
            means = np.bincount(index, weights=e) / np.bincount(index)
            out[name][joint] = _pearson(e, means[index])
    return out


def evaluate_windows(predictor: Predictor, windows: np.ndarray, samples: int = SAMPLES_K, seed: int = 0,
                     poses: int = 200, quantiles: dict[str, np.ndarray] | None = None,
                     advance: Callable[[int], None] | None = None, moving: np.ndarray | None = None,
                     groups: np.ndarray | None = None) -> dict:
    """Accuracy and uncertainty on ``windows`` (B, 100, 3, 3). ``quantiles``: per variant (M, 3)
    conformal quantiles for coverage (default the model's stored calibration, if any). ``moving``
    (B, 100) bool reach labels of a synthetic dataset add the accuracy per window type
    (:func:`by_window_type`). ``groups`` (B,): the trajectory of each window, which the bootstrap
    interval of r over all windows resamples (windows if None)."""
    n = predictor.config.observed
    obs, truth = windows[:, :n], windows[:, n:]
    joints, sigma = predict_windows(predictor, obs, samples, seed, advance=advance)
    mean = joints.mean(axis=1)
    error = np.linalg.norm(mean - truth, axis=-1)
    unc = uncertainties(joints, sigma)
    cal = predictor.calibration
    if quantiles is None and cal is not None:
        quantiles = {k: np.asarray(v, float) for k, v in cal["variants"].items()}
    states = predictor.states(obs)
    if quantiles is not None and cal is not None and cal.get("states"):
        # the radius itself is these variants' uncertainty (quantile 1): q of the window's state times u
        for variant in (BY_STATE, STATE_AND_POOLED):
            unc[variant] = np.stack([predictor.quantile(str(g), variant) for g in states]) * unc["combined"]
            quantiles = {**quantiles, variant: np.ones_like(quantiles["combined"])}
    study = _uncertainty(error, unc, poses, seed, quantiles, groups)
    pick = study.pop("pose_indices")
    if quantiles is not None:
        groups = {"state": states}
        if moving is not None:
            groups["window_type"] = window_types(moving, n)
        study["radius_by_group"] = {v: {by: radius_table(error, quantiles[v][None] * unc[v], g) for by, g in groups.items()}
                                    for v in RADIUS_VARIANTS if v in quantiles}
    accuracy = _accuracy(mean, obs, truth, samples)
    if moving is not None:
        accuracy["by_window_type"] = by_window_type(mean, obs, truth, moving)
        study["pearson_r_of_state_mean_error"] = error_by_state_correlation(error, obs, moving)
    return {"accuracy": accuracy, "uncertainty": study,
            "level": LEVEL if quantiles is not None else None,
            "fig6": {"error_m": {j: error[pick].mean(1)[:, i] for j, i in JOINTS.items() if j != "shoulder"},
                     "std_m": {j: uncertainties(joints[pick], sigma[pick])["combined"].mean(1)[..., i]
                               for j, i in JOINTS.items() if j != "shoulder"}}}


def calibrate(predictor: Predictor, windows: np.ndarray, level: float = LEVEL, samples: int = SAMPLES_K,
              seed: int = 0, advance: Callable[[int], None] | None = None, variant: str = "combined") -> dict:
    """Split-conformal quantiles per step and joint for every variant on calibration ``windows``.

    Returns the calibration a :class:`Predictor` stores: ``level``, ``samples_k``, ``n`` (windows),
    ``quantile`` (M, 3) of the combined variant pooled over all windows, ``variants``, and
    ``states``: the group-conditional quantiles of the combined variant per motion state
    (``edges_m_s``, ``quantile`` per state, calibration ``windows`` per state and the states
    ``pooled`` for want of windows). ``variant`` names the one the radius uses, one of
    :data:`~hrcplan.human.predictor.RADIUS_VARIANTS`: "combined" (pooled), "combined_by_state" or
    "combined_state_and_pooled" (see :meth:`~hrcplan.human.predictor.Predictor.quantile`)."""
    if variant not in RADIUS_VARIANTS:
        raise ValueError(f"variant must be one of {RADIUS_VARIANTS}, got {variant!r}")
    n = predictor.config.observed
    joints, sigma = predict_windows(predictor, windows[:, :n], samples, seed, advance=advance)
    error = np.linalg.norm(joints.mean(axis=1) - windows[:, n:], axis=-1)
    unc = uncertainties(joints, sigma)
    variants = {k: conformal.calibrate(error, u, level) for k, u in unc.items()}
    states = predictor.states(windows[:, :n], STATE_EDGES_M_S)
    per_state, pooled = conformal.calibrate_by_group(error, unc["combined"], states, STATES, level)
    return {"level": level, "samples_k": samples, "n": len(windows), "variant": variant,
            "quantile": variants["combined"].tolist(), "variants": {k: v.tolist() for k, v in variants.items()},
            "states": {"edges_m_s": list(STATE_EDGES_M_S), "quantile": {k: v.tolist() for k, v in per_state.items()},
                       "windows": {k: int((states == k).sum()) for k in STATES}, "pooled": pooled}}


def still_arm(predictor: Predictor, samples: int = SAMPLES_K, seed: int = 0) -> list[dict]:
    """Wrist drift (m) of the MC mean at 2 s from 50 identical frames, at bench poses (wrist on a
    bench 0.3-0.45 m in front, to the side, at the tool box), places and headings."""
    rows = []
    poses = {"bench": [0.30, 0.05, -0.35], "side": [0.15, -0.35, -0.25], "high": [0.35, -0.25, -0.05]}
    for i, (place, heading) in enumerate(((0.8, 0.0), (-1.5, 2.0), (0.3, -2.4), (2.0, 1.0))):
        for name, wrist in poses.items():
            shoulder = np.array([place, -0.4 * place, 1.35])
            rot = rot_z(np.asarray(heading))
            reference = rot @ np.array([0.0, -0.5, -1.0]) / np.sqrt(1.25)  # elbow down and out to the right
            arm = arm_ik(shoulder[None], (shoulder + rot @ np.array(wrist))[None], 0.30, 0.27, 0.0, reference)[0]
            obs = np.repeat(arm[None], predictor.config.observed, axis=0)
            pred = predictor.predict(obs, samples, seed + i)
            rows.append({"pose": name, "shoulder_m": shoulder.tolist(), "heading_rad": heading,
                         "wrist_drift_2s_m": float(np.linalg.norm(pred.mean_joints[-1, WRIST] - arm[WRIST]))})
    return rows


def sampling_table(predictor: Predictor, windows: np.ndarray, ks=(5, 10, 20), seed: int = 0,
                   timing_repeats: int = 5) -> list[dict]:
    """Paper Table II: mean MC spread (m) of elbow and wrist and inference time (s) for each K."""
    n, rows = predictor.config.observed, []
    for k in ks:
        joints, _ = predict_windows(predictor, windows[:, :n], k, seed)
        std = np.sqrt(joints.var(axis=1, ddof=1).sum(-1))
        obs = windows[0, :n]
        predictor.predict(obs, k, seed)  # warm-up
        times = [predictor.predict(obs, k, seed + r).inference_time_s for r in range(timing_repeats)]
        rows.append({"samples_k": k, "elbow_std_m": float(std[..., ELBOW].mean()),
                     "wrist_std_m": float(std[..., WRIST].mean()), "inference_time_s": float(np.median(times))})
    return rows


def inference_timing(predictor: Predictor, observed: np.ndarray, samples: int = 20, repeats: int = 10,
                     seed: int = 0) -> dict:
    """Seconds for K samples as one batched pass vs K sequential single-sample passes (median of repeats)."""
    def batched():
        predictor.sample(observed[None], samples, seed)

    def sequential():
        for k in range(samples):
            predictor.sample(observed[None], 1, seed + k)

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


# ---- which windows of a file may be scored -----------------------------------------------------

def held_out_windows(predictor: Predictor, path: Path, trajs: list[np.ndarray], sha256: str,
                     stride: int) -> tuple[np.ndarray, str, np.ndarray]:
    """The windows of a file the model may be scored on, which part that is, and the indices of the
    trajectories they are cut from.

    A motion dataset the model was trained on (same sha256) gives its test split, rebuilt with the
    training seed; a capture file it was trained on is refused; any other file gives all windows.
    """
    from hrcplan.human.training import cut_windows, split

    record = predictor.meta
    for source in record.get("data", []):
        if source.get("sha256") != sha256:
            continue
        if path.suffix.lower() != ".npz":
            raise InputError("the model was trained on this capture file; evaluate it on files it has not seen", path)
        part = split(len(trajs), int(record["split_seed"]))["test"]
        return cut_windows([trajs[i] for i in part], stride), "test split of the training dataset", part
    return cut_windows(trajs, stride), "all windows (not in the model's training data)", np.arange(len(trajs))
