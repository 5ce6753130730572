"""The model card written beside a trained predictor: how it was made and how well it does."""

from __future__ import annotations

from pathlib import Path

from hrcplan.io import atomic_write_text


def _accuracy_rows(acc: dict) -> list[str]:
    rows = ["| method | elbow ADE (m) | elbow FDE (m) | wrist ADE (m) | wrist FDE (m) |", "|---|---|---|---|---|"]
    for name, m in acc["methods"].items():
        rows.append(f"| {name} | {m['elbow']['ade_m']:.4f} | {m['elbow']['fde_m']:.4f} | "
                    f"{m['wrist']['ade_m']:.4f} | {m['wrist']['fde_m']:.4f} |")
    return rows


def render(meta: dict) -> str:
    """Markdown for a predictor's ``meta`` (as stored in its checkpoint)."""
    cfg, rep, cal = meta["config"], meta["report"], meta["report"]["calibration"]
    acc = rep["accuracy"]
    lines = [
        "# hrcplan arm-motion predictor", "",
        "LSTM (3 stacked layers, dropout after each, dense head) predicting 50 steps (2 s) of arm bone",
        "vectors from 50 observed steps at 25 Hz, with Monte Carlo dropout for uncertainty (paper Sec. III).",
        "", "## Made by", "", f"```\n{meta['command']}\n```", "",
        f"- seed: {meta['seed']} (split seed {rep['split_seed']}); torch {meta['torch']}; "
        f"{meta['training_time_s']:.0f} s on {meta['settings']['threads']} CPU thread(s)",
        *([f"- synthetic data made by: `hrcplan dataset motions --out FILE --per-kind {syn['per_kind']} "
             f"--seed {syn['seed']}`"] if (syn := meta.get("synthetic")) else []),
        "- data: " + "; ".join(f"{s['file']} ({s['trajectories']} trajectories, sha256 {s['sha256'][:12]})"
                               for s in meta["data"]),
        f"- network: hidden {cfg['hidden']}, layers {cfg['layers']}, dropout {cfg['dropout']}, "
        f"{meta['parameters']} parameters",
        f"- training: {meta['settings']}; best validation epoch {meta['best_epoch']} of {len(meta['history'])}",
        f"- initialised from: {meta.get('init') or 'random'}",
        "", f"## Test split ({rep['windows']['test']} windows, K = {acc['samples_k']}, MC mean)", "",
        *_accuracy_rows(acc), "",
        f"ADE (elbow + wrist) relative to the better baseline ({acc['best_baseline']}): "
        f"{acc['ade_ratio_to_best_baseline']:.3f}", "",
        f"## Calibration ({cal['level']:.0%} ball of radius c * std_m, K = {cal['samples_k']})", "",
        "| joint | c (fitted on validation) | coverage val | coverage test | test coverage, Gaussian c = 1.614 |",
        "|---|---|---|---|---|",
    ]
    for j in ("elbow", "wrist"):
        lines.append(f"| {j} | {cal['scale'][j]:.3f} | {cal['coverage_val'][j]:.3f} | "
                     f"{cal['coverage_test'].get(j, float('nan')):.3f} | "
                     f"{cal['coverage_test_uncalibrated'].get(j, float('nan')):.3f} |")
    if "table_ii" in rep:
        lines += ["", "## Table II (mean std over test windows and steps)", "",
                  "| K | elbow std (m) | wrist std (m) | inference time (s) |", "|---|---|---|---|"]
        lines += [f"| {r['samples_k']} | {r['elbow_std_m']:.2e} | {r['wrist_std_m']:.2e} | "
                  f"{r['inference_time_s']:.4f} |" for r in rep["table_ii"]]
        r, rs = rep["uncertainty_study"]["pearson_r"], rep["uncertainty_study"]["pearson_r_per_step"]
        lines += ["", f"## Fig. 6 study ({rep['uncertainty_study']['poses']} test poses)", "",
                  f"Pearson r between predictive error and std, across poses (horizon means): elbow {r['elbow']:.3f}, "
                  f"wrist {r['wrist']:.3f}; across (pose, step) pairs: elbow {rs['elbow']:.3f}, wrist {rs['wrist']:.3f}"]
    if meta.get("notes"):
        lines += ["", "## Notes", "", *(f"- {note}" for note in meta["notes"])]
    lines += ["", "Reproduce the numbers: `hrcplan eval predictor --data <the same data>` "
              "(or without --data for the synthetic set, regenerated from its seed).", ""]
    return "\n".join(lines)


def write(folder: str | Path, meta: dict) -> Path:
    path = Path(folder) / "model_card.md"
    atomic_write_text(path, render(meta))
    return path
