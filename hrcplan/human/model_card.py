"""The model card written beside a trained predictor: how it was made and how well it does."""

from __future__ import annotations

from pathlib import Path

from hrcplan.learning import write_model_card

CMU_ACKNOWLEDGEMENT = [
    "Real captured arm motion: CMU Graphics Lab Motion Capture Database (mocap.cs.cmu.edu), retargeted by "
    "DragonForgedTheArtist/IClone-CMU-Mocap (commit 79529f96); see data/cmu-arm/README.md.",
    "",
    "\"The data used in this project was obtained from mocap.cs.cmu.edu. The database was created with funding "
    "from NSF EIA-0196217.\"",
    "",
    "CMU's terms: \"This data is free for use in research projects. You may include this data in commercially-sold "
    "products, but you may not resell this data directly, even in converted form.\"",
]
SUMMARY = (
    "Three stacked LSTMs (dropout p = 0.1 after each, Monte Carlo dropout at prediction time) over bone unit "
    "vectors, their increments and the shoulder's displacement, in a frame computed from the observation itself "
    "(origin at the mean shoulder, heading of the mean horizontal arm direction): 50 observed steps (2 s at "
    "25 Hz) -> 50 predicted steps of residual increments (zero output = the zero-velocity prediction, gated to "
    "zero for a still arm), plus a heteroscedastic head (Gaussian NLL; with motion cues, an MLP on the LSTM state "
    "and the observed speeds, lift, dwell time and hand position, trained after the mean so that the MC spread "
    "plus its variance fit the MC mean's error). The calibrated radius (finite-sample "
    "split-conformal per step and joint, on a calibration split; with variant combined_by_state per motion state "
    "of the observation: still, slow or moving; with combined_state_and_pooled the larger of the state's and the "
    "pooled quantile) is what `predict` reports and what the planner's collision checker widens the arm capsules "
    "by.")


def _accuracy_table(name: str, acc: dict) -> dict:
    rows = []
    for method, m in acc["methods"].items():
        rows.append([method, *(m[j][k] for j in ("shoulder", "elbow", "wrist") for k in ("ade_m", "fde_m"))])
    ratio = acc["ade_ratio_to_best_baseline_per_joint"]
    return {"title": f"Accuracy: {name} ({acc['windows']} windows, K = {acc['samples_k']}, MC mean)",
            "columns": ["method", "shoulder ADE m", "shoulder FDE m", "elbow ADE m", "elbow FDE m", "wrist ADE m",
                        "wrist FDE m"], "rows": rows,
            "note": f"ADE (elbow + wrist) / better baseline ({acc['best_baseline']}): "
                    f"{acc['ade_ratio_to_best_baseline']:.3f}; per joint vs its better baseline: elbow "
                    f"{ratio['elbow']:.3f}, wrist {ratio['wrist']:.3f}."}


def _window_type_table(name: str, by_type: dict) -> dict:
    rows = [[t, v["windows"], v["share_of_zero_velocity_error"], v["zero_velocity_ade_m"],
             v["model_ratio_to_zero_velocity"], v["reach_oracle_ratio_to_zero_velocity"]] for t, v in by_type.items()]
    return {"title": f"Accuracy by window type: {name}",
            "columns": ["windows", "count", "share of zero-velocity error", "zero-velocity ADE m",
                        "model / zero velocity", "reach oracle / zero velocity"], "rows": rows,
            "note": "ADE of elbow and wrist. in_motion: a reach is under way at the last observed frame; onset: the "
                    "arm is not reaching then but a reach starts within the 2 s horizon (onset_A_Bs: it starts A-B s "
                    "ahead; within 0.4 s the lead-in is under way); idle: neither. The reach "
                    "oracle knows the truth until the reach under way ends and holds it there (zero velocity "
                    "otherwise): no predictor that extrapolates motion in progress can do better than it."}


def _uncertainty_table(name: str, unc: dict, windows: int | None = None) -> dict:
    rows = []
    for variant, v in unc["variants"].items():
        cov, rad = v.get("coverage", {}), v.get("mean_radius_m", {})
        every, ci = v.get("pearson_r_all_windows", {}), v.get("pearson_r_all_windows_ci95", {})
        interval = {j: f"[{ci[j][0]:.3f}, {ci[j][1]:.3f}]" if j in ci else None for j in ("elbow", "wrist")}
        rows.append([variant, v["pearson_r"]["elbow"], v["pearson_r"]["wrist"], v["pearson_r_per_step"]["elbow"],
                     v["pearson_r_per_step"]["wrist"], every.get("elbow"), interval["elbow"], every.get("wrist"),
                     interval["wrist"], cov.get("elbow"), cov.get("wrist"), rad.get("elbow"), rad.get("wrist")])
    poses = ("the same, every window" if windows is not None and unc["poses"] >= windows  # nothing drawn
             else f"over {unc['poses']} windows drawn with the seed, which moves by a few hundredths with the draw")
    note = " ".join(filter(None, [
        f"r (all windows): over every window, with a bootstrap 95 % interval ({unc['bootstrap']}); r (poses): {poses}."
        if "bootstrap" in unc else None, _state_note(unc.get("pearson_r_of_state_mean_error"))]))
    return {"title": f"Uncertainty: {name} ({unc['poses']} poses for r)",
            "columns": ["variant", "r elbow (poses)", "r wrist (poses)", "r elbow (pose, step)", "r wrist (pose, step)",
                        "r elbow (all windows)", "95 % CI", "r wrist (all windows)", "95 % CI",
                        "95 % coverage elbow", "95 % coverage wrist", "mean radius elbow m", "mean radius wrist m"],
            "rows": rows, "note": note or None}


def _radius_tables(name: str, by_group: dict) -> list[dict]:
    tables = []
    for variant, groupings in by_group.items():
        for by, groups in groupings.items():
            rows = []
            for group, v in groups.items():
                for joint in ("elbow", "wrist"):
                    rows.append([group, joint, v["windows"], v["coverage"][joint], v["coverage_min_step"][joint],
                                 *(f"{r:.3f} / {e:.3f}" for r, e in zip(v["mean_radius_m"][joint], v["error_95_m"][joint]))])
            steps = next(iter(groups.values()))["steps_s"]
            tables.append({"title": f"Calibrated radius by {by.replace('_', ' ')}: {name}, variant {variant}",
                           "columns": [by.replace("_", " "), "joint", "windows", "coverage", "worst step coverage",
                                       *(f"radius / 95 % error m at {t:.2f} s" for t in steps)], "rows": rows})
    return tables


def _state_note(bound: dict | None) -> str | None:
    if not bound:
        return None
    speed, seen, onset = bound["wrist_speed"], bound["reach_under_way_and_speed"], bound["plus_unannounced_onset"]
    return (f"Reference (all windows, in-sample): the mean error of the windows in the same state as a window "
            f"correlates with its error at r = {speed['elbow']:.3f} (elbow) / {speed['wrist']:.3f} (wrist) for the wrist "
            f"speed decile alone, {seen['elbow']:.3f} / {seen['wrist']:.3f} for the state "
            f"(reach under way or not by the generator's labels, which the first frames of a reach hardly show; "
            f"wrist speed decile), {onset['elbow']:.3f} / {onset['wrist']:.3f} if it also knew whether a reach starts "
            f"inside the horizon.")


def card(meta: dict, calibration: dict | None) -> dict:
    """The :func:`hrcplan.learning.model_card` dict of a trained predictor's ``meta``."""
    cfg, settings = meta["config"], meta["settings"]
    fit = ("the LSTMs and mean head kept from the init (--head-only)" if settings.get("head_only")
           else f"best validation epoch {meta['best_epoch']} of {len(meta['history'])}")
    facts = [f"torch {meta['torch']}; {meta['training_time_s']:.0f} s of training on {settings['threads']} CPU thread(s); "
             + fit,
             f"network: hidden {cfg['hidden']}, layers {cfg['layers']}, dropout {cfg['dropout']}, "
             f"{meta['parameters']} parameters; still-arm gate speed {cfg['still_speed_m_s']} m/s; sigma head "
             + (f"an MLP on the LSTM state and {cfg['cues']} motion cues" if cfg.get("cues") else "linear on the LSTM state")
             + (f"; mean head linear plus an MLP (width {cfg['mean_hidden']}) on the LSTM state and the motion cues"
                if cfg.get("mean_hidden") else "")
             + (f"; a path encoder (a two-layer MLP with dropout) of the last {cfg['path_frames']} frames' joint path "
                "beside the LSTM state, read by the mean head (added to the increments) and a cue-fed sigma head"
                if cfg.get("path_frames") else ""),
             f"training settings: {settings}", f"initialised from: {meta.get('init') or 'random'}",
             f"split: per dataset, 70 % train / 7.5 % validation (early stopping) / 7.5 % calibration / 15 % test, "
             f"by trajectory, seed {meta['split_seed']}; windows {meta['windows']}"]
    head = meta.get("uncertainty_head")
    if head:
        drawn = "augmented" if settings.get("augment", True) else "clean (not augmented)"
        facts.append(f"uncertainty head: trained alone after the mean on {head['windows']} {drawn} training windows "
                     f"(K = {head['samples_k']}), best validation epoch {head['best_epoch']} of {head['epochs_run']} "
                     f"(validation loss {head['best_val_loss']:.4f}), {head['seconds']:.0f} s")
    for syn in meta.get("synthetic", []):
        if syn:
            facts.append(f"`{syn['file']}` made by: `hrcplan dataset motions --out {syn['file']} --per-kind "
                         f"{syn['per_kind']} --varied {syn['varied']} --seed {syn['seed']}`")
    if calibration is not None:
        facts.append(f"calibration: level {calibration['level']}, K = {calibration['samples_k']}, "
                     f"{calibration['n']} calibration windows, variant {calibration['variant']}")
        if calibration.get("states"):
            st = calibration["states"]
            facts.append(f"motion states (fastest joint's speed over the last 0.12 s, edges {st['edges_m_s']} m/s): "
                         f"calibration windows {st['windows']}" + (f"; pooled for want of windows: {st['pooled']}"
                                                                   if st["pooled"] else ""))
    if meta.get("calibrated_by"):
        facts.append(f"calibrated by: `{meta['calibrated_by']['command']}` (seed {meta['calibrated_by']['seed']}; "
                     f"weights unchanged)")
    tables = []
    for name, score in meta["scores"].items():
        tables.append(_accuracy_table(name, score["accuracy"]))
        if score["accuracy"].get("by_window_type"):
            tables.append(_window_type_table(name, score["accuracy"]["by_window_type"]))
        tables.append(_uncertainty_table(name, score["uncertainty"], score["accuracy"].get("windows")))
        tables += _radius_tables(name, score["uncertainty"].get("radius_by_group", {}))
    tables.append({"title": "Still arm (50 identical frames)", "columns": ["pose", "shoulder m", "heading rad",
                                                                         "wrist drift at 2 s m"],
                   "rows": [[r["pose"], [round(v, 2) for v in r["shoulder_m"]], r["heading_rad"], r["wrist_drift_2s_m"]]
                            for r in meta["still_arm"]]})
    if meta.get("table_ii"):
        tables.append({"title": "Table II (MC spread and inference time)",
                       "columns": ["K", "elbow std m", "wrist std m", "inference time s"],
                       "rows": [[r["samples_k"], r["elbow_std_m"], r["wrist_std_m"], r["inference_time_s"]]
                                for r in meta["table_ii"]]})
    data = list(meta["data"]) + [{**t, "use": "test only"} for t in meta.get("test_files", [])]
    uses_cmu = any("cmu" in d.get("file", "").lower() or d.get("file", "")[:3].isdigit() for d in data)
    return {"title": "hrcplan arm-motion predictor", "summary": SUMMARY, "command": meta["command"],
            "seed": meta["seed"], "facts": facts, "data": data, "tables": tables, "notes": meta.get("notes", []),
            "acknowledgements": CMU_ACKNOWLEDGEMENT if uses_cmu else []}


def write(folder: str | Path, meta: dict, calibration: dict | None) -> Path:
    """Write ``folder``/model_card.md."""
    return write_model_card(Path(folder) / "model_card.md", card(meta, calibration))
