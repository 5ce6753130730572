"""Pictures of predictions and of the error-vs-uncertainty study (matplotlib, Agg, written atomically)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hrcplan.human.arm import ELBOW, WRIST  # noqa: E402
from hrcplan.human.predictor import ArmPrediction  # noqa: E402
from hrcplan.io import atomic_save  # noqa: E402


def _save(fig, path: str | Path) -> None:
    atomic_save(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)


def plot_prediction(observed: np.ndarray, prediction: ArmPrediction, path: str | Path) -> None:
    """Elbow and wrist x, y, z over time: observed (N, 3, 3), the MC mean and an envelope: the
    calibrated interval radius per step when the model has one, else +-2 std of the samples."""
    n, m = len(observed), prediction.joints.shape[1]
    t_obs = (np.arange(n) - (n - 1)) * prediction.dt_s
    t_pred = np.arange(1, m + 1) * prediction.dt_s
    mean = prediction.mean_joints
    if prediction.radius_m is not None:
        band, label = np.repeat(prediction.radius_m[..., None], 3, axis=-1), f"{prediction.level:.0%} radius"
    else:
        std = prediction.joints.std(axis=0, ddof=1) if len(prediction.joints) > 1 else np.zeros_like(mean)
        band, label = 2 * std, "+- 2 std"
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, axis in zip(axes, "xyz"):
        c = "xyz".index(axis)
        for joint, name, colour in ((ELBOW, "elbow", "tab:blue"), (WRIST, "wrist", "tab:red")):
            ax.plot(t_obs, observed[:, joint, c], color=colour, label=f"{name} observed")
            ax.plot(t_pred, mean[:, joint, c], "--", color=colour, label=f"{name} mean")
            s = band[:, joint, c]
            ax.fill_between(t_pred, mean[:, joint, c] - s, mean[:, joint, c] + s, color=colour, alpha=0.2)
        ax.axvline(0.0, color="grey", lw=0.8)
        ax.set_ylabel(f"{axis} (m)")
    axes[0].legend(ncol=2, fontsize=8)
    axes[0].set_title(f"arm prediction, K = {len(prediction.joints)} (envelope: {label})")
    axes[-1].set_xlabel("time from the current pose (s)")
    fig.tight_layout()
    _save(fig, path)


def plot_study(study: dict, path: str | Path) -> None:
    """Fig. 4: predictive error and quantified uncertainty of elbow and wrist over the selected poses."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), gridspec_kw={"width_ratios": [3, 1]})
    for row, name in enumerate(("elbow", "wrist")):
        err, std = study["error_m"][name], study["std_m"][name]
        ax = axes[row, 0]
        ax.plot(err, label="predictive error (m)")
        ax.plot(std, label="uncertainty: combined (m)")
        ax.set_ylabel(name)
        ax.legend(fontsize=8)
        axes[row, 1].scatter(std, err, s=6)
        axes[row, 1].set_title(f"Pearson r = {study['pearson_r'][name]:.2f}", fontsize=9)
        axes[row, 1].set_xlabel("uncertainty (m)")
        axes[row, 1].set_ylabel("error (m)")
    axes[-1, 0].set_xlabel("test pose")
    fig.suptitle(f"predictive error vs quantified uncertainty ({study['poses']} test poses, K = {study['samples_k']})")
    fig.tight_layout()
    _save(fig, path)
