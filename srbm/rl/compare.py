"""The paper's experiment (§VI-A, fig. 7): trainings that differ in one thing (the reward, the
action centre: ``train.compare.arms``), the same seeds and everything else; mean episode length
vs environment steps, and the steps each needs to reach a stable gait.

``task=compare`` (:mod:`srbm.tasks.compare`) runs one training per (arm, seed), each in
``<dir>/<arm>_seed<S>/`` (:func:`run_name`); this module aggregates them (:func:`aggregate`, also
what a finished re-run does).

Outputs in ``<dir>``: ``curves.csv`` (arm, seed, iteration, env_steps, mean_episode_length,
mean_return: one row per run and iteration), ``fig7.png`` (per-seed curves thin, the mean over
seeds bold, the 250-step maximum dashed, the stable points marked); ``srbm.tasks.compare``
writes the returned summary to ``summary.json``.

"Stable gait", two criteria side by side:

1. training curve (the paper: "consistently reaches the maximum episode length of 250"): the
   mean training episode length of an iteration is at least ``stable.fraction *
   env.episode_steps`` for ``stable.consecutive`` iterations in a row; the steps to reach it are
   the ``env_steps`` at the end of the first of them (``steps_to_stable``);
2. evaluation (:mod:`srbm.rl.stability`): pooled survival of the periodic randomized
   evaluations >= ``train.stability.survival`` in ``train.stability.consecutive`` evaluations in
   a row; the first of them (``steps_to_stable_eval``).

Reported per seed and for the mean over seeds; the sample-efficiency ratio of an arm is the
``baseline`` arm's steps to stable over its own (paper: reference-free / reference ≈ 2.5); where
one of the two never got there within its budget, a bound instead (``sample_efficiency_bound``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from srbm.io import atomic_write_text
from srbm.rl.metrics import read_csv

# the paper's steps to a stable gait (sec. VI, fig. 7), read off its figure: with the reference
# and without; marked on fig7.png and quoted beside each ratio
PAPER_REFERENCE_STEPS, PAPER_FREE_STEPS = 0.8e7, 2.0e7
PAPER_MARKS = ((f"paper: {PAPER_REFERENCE_STEPS:.1e} with the reference", PAPER_REFERENCE_STEPS),
               (f"{PAPER_FREE_STEPS:.1e} without", PAPER_FREE_STEPS))


def steps_to_stable(env_steps, lengths, threshold: float, consecutive: int) -> float | None:
    """``env_steps`` at the first of ``consecutive`` iterations in a row with length >= threshold."""
    run = 0
    for i, value in enumerate(lengths):
        run = run + 1 if (value is not None and not math.isnan(value) and value >= threshold) else 0
        if run >= consecutive:
            return float(env_steps[i - consecutive + 1])
    return None


def earliest_possible(env_steps, values, threshold: float) -> float | None:
    """Where a run that has not yet been stable could still start its stable stretch: the steps of
    the trailing values at or above ``threshold`` (a stretch the next ones may complete), else
    after the last (``None`` for no values). A lower bound on its steps to stable: the ``value``
    of ``steps_to_stable_bound`` (``kind`` ``lower``: at least this many steps)."""
    start = None
    for steps, value in zip(env_steps, values):
        ok = value is not None and not math.isnan(value) and value >= threshold
        start = (start if start is not None else float(steps)) if ok else None
    if start is not None:
        return start
    return float(env_steps[-1]) if len(env_steps) else None


def run_name(arm: str, seed: int) -> str:
    return f"{arm}_seed{int(seed)}"


def aggregate(root: Path, arms: list[str], seeds: list[int], episode_steps: int = 250,
              fraction: float = 0.98, consecutive: int = 3, survival: float = 0.95,
              eval_consecutive: int = 2, baseline: str | None = None,
              title: str = "Mean training episode length (paper fig. 7)") -> dict[str, Any]:
    """``curves.csv``, ``fig7.png`` and the summary dict from the runs under ``root``; with the
    evaluation criterion (:mod:`srbm.rl.stability`, each run's ``stability.csv``) beside the
    training curve's."""
    from srbm.rl.stability import read_rows, steps_to_stable_eval

    root = Path(root)
    threshold = fraction * episode_steps
    curves: dict[str, dict[int, dict[str, np.ndarray]]] = {}
    lines = ["arm,seed,iteration,env_steps,mean_episode_length,mean_return"]
    baseline = baseline or arms[-1]
    for arm in arms:
        curves[arm] = {}
        for seed in seeds:
            path = root / run_name(arm, seed) / "metrics.csv"
            if not path.is_file():
                continue
            rows = read_csv(path)
            c = {k: np.array([r[k] for r in rows]) for k in
                 ("iteration", "env_steps", "mean_episode_length", "mean_return", "wall_time_s")}
            curves[arm][int(seed)] = c
            for i in range(len(rows)):
                lines.append(f"{arm},{int(seed)},{int(c['iteration'][i])},{int(c['env_steps'][i])},"
                             f"{c['mean_episode_length'][i]:.6g},{c['mean_return'][i]:.6g}")
    atomic_write_text(root / "curves.csv", "\n".join(lines) + "\n")

    result: dict[str, Any] = {"task": "compare", "dir": str(root), "threshold": threshold,
                              "consecutive": consecutive, "baseline": baseline, "arms": {}}
    means: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for arm, runs in curves.items():
        per_seed = {seed: steps_to_stable(c["env_steps"], c["mean_episode_length"], threshold, consecutive)
                    for seed, c in runs.items()}
        entry: dict[str, Any] = {"seeds": sorted(runs), "steps_to_stable": per_seed}
        evaluations = {seed: sorted(read_rows(root / run_name(arm, seed)), key=lambda r: r["env_steps"])
                       for seed in runs}
        entry["stability_evaluations"] = {seed: [(r["env_steps"], r["survival"]) for r in rows]
                                          for seed, rows in evaluations.items()}
        entry["steps_to_stable_eval"] = {seed: steps_to_stable_eval(rows, survival, eval_consecutive)
                                         for seed, rows in evaluations.items()}
        # the cost of each run: wall time of its training (cumulative over resumes) and steps/s
        entry["wall_time_s"] = {seed: float(c["wall_time_s"][-1]) for seed, c in runs.items()}
        entry["steps_per_s"] = {seed: float(c["env_steps"][-1] / c["wall_time_s"][-1])
                                for seed, c in runs.items() if c["wall_time_s"][-1] > 0}
        if runs:
            n = min(len(c["env_steps"]) for c in runs.values())
            steps = next(iter(runs.values()))["env_steps"][:n]
            mean = np.nanmean(np.stack([c["mean_episode_length"][:n] for c in runs.values()]), axis=0)
            means[arm] = (steps, mean)
            entry["mean_curve_steps_to_stable"] = steps_to_stable(steps, mean, threshold, consecutive)
            entry["env_steps"] = int(steps[-1]) if n else 0
            entry["final_mean_episode_length"] = float(mean[-1]) if n else math.nan
            entry["best_mean_episode_length"] = float(np.nanmax(mean)) if n else math.nan
            reached = [v for v in per_seed.values() if v is not None]
            entry["seeds_stable"] = len(reached)
            entry["median_steps_to_stable"] = float(np.median(reached)) if len(reached) == len(runs) else None
        reached_eval = [v for v in entry["steps_to_stable_eval"].values() if v is not None]
        entry["median_steps_to_stable_eval"] = (float(np.median(reached_eval)) if reached_eval
                                                and len(reached_eval) == len(runs) else None)
        # per seed that has not got there: at least how many steps it needs (what it has run)
        entry["steps_to_stable_bound"] = {
            seed: _lower(earliest_possible(c["env_steps"], c["mean_episode_length"], threshold))
            for seed, c in runs.items() if per_seed[seed] is None}
        entry["steps_to_stable_eval_bound"] = {
            seed: _lower(earliest_possible([r["env_steps"] for r in rows], [r["survival"] for r in rows], survival))
            for seed, rows in evaluations.items() if entry["steps_to_stable_eval"][seed] is None and rows}
        if runs and entry["mean_curve_steps_to_stable"] is None:      # the criterion judges the mean curve
            entry["mean_curve_steps_to_stable_bound"] = _lower(earliest_possible(*means[arm], threshold))
        # the median over seeds is at least the median of each seed's steps or lower bound
        known = [entry["steps_to_stable_eval"][seed] or entry["steps_to_stable_eval_bound"].get(seed, {}).get("value")
                 for seed in runs]
        if runs and entry["median_steps_to_stable_eval"] is None and all(known):
            entry["median_steps_to_stable_eval_bound"] = _lower(float(np.median(known)))
        result["arms"][arm] = entry

    result["steps_to_stable"] = {arm: e.get("mean_curve_steps_to_stable") for arm, e in result["arms"].items()}
    result["steps_to_stable_eval"] = {arm: e.get("median_steps_to_stable_eval") for arm, e in result["arms"].items()}
    result["env_steps_run"] = {arm: e.get("env_steps") for arm, e in result["arms"].items()}
    # the mean curve's (training criterion) and the median seed's (evaluation) lower bound where
    # the arm has not got there: the ratios' bounds below use them
    result["steps_to_stable_bound"] = {arm: e["mean_curve_steps_to_stable_bound"] for arm, e in result["arms"].items()
                                       if e.get("mean_curve_steps_to_stable_bound")}
    result["steps_to_stable_eval_bound"] = {arm: e["median_steps_to_stable_eval_bound"]
                                            for arm, e in result["arms"].items()
                                            if e.get("median_steps_to_stable_eval_bound")}
    result["stability_criterion"] = {"survival": survival, "consecutive": eval_consecutive}
    # ratios: the baseline's steps to stable over each other arm's, under each criterion
    base = result["arms"].get(baseline, {})
    result["sample_efficiency_ratio"], result["sample_efficiency_bound"] = {}, {}
    result["sample_efficiency_ratio_eval"], result["sample_efficiency_bound_eval"] = {}, {}
    for arm, e in result["arms"].items():
        if arm == baseline:
            continue
        for suffix, key in (("", "steps_to_stable"), ("_eval", "steps_to_stable_eval")):
            a, b = result[key].get(arm), result[key].get(baseline)
            lower = result[f"{key}_bound"]
            result[f"sample_efficiency_ratio{suffix}"][arm] = (b / a) if (a and b) else None
            result[f"sample_efficiency_bound{suffix}"][arm] = _ratio_bound(
                a, b, (lower.get(arm) or {}).get("value"), (lower.get(baseline) or {}).get("value"))
    result["report"] = _report(result)
    from srbm.viz.learning_curves import plot_learning_curves

    plot_learning_curves(root / "fig7.png", curves, means, result, episode_steps, title=title,
                         paper_marks=PAPER_MARKS)
    result["curves"] = str(root / "curves.csv")
    result["figure"] = str(root / "fig7.png")
    return result


def _lower(steps: float | None) -> dict[str, Any] | None:
    """A lower bound on steps to stable (``kind`` ``lower``), or ``None`` where there is none."""
    return None if steps is None else {"kind": "lower", "value": steps}


def _ratio_bound(reference: float | None, free: float | None, reference_lower, free_lower) -> dict[str, Any] | None:
    """What the runs say about baseline / arm steps to stable (``free`` the baseline's,
    ``reference`` the arm's; ``*_lower`` the least steps one that did not get there needs, from
    ``earliest_possible``). Where neither got there, both only have lower bounds and the ratio
    is undetermined (``kind`` ``undetermined``, ``value`` null)."""
    if reference and free:
        return {"kind": "measured", "value": free / reference}
    if reference and not free and free_lower:
        return {"kind": "lower", "value": float(free_lower) / reference}     # ratio >= this
    if free and not reference and reference_lower:
        return {"kind": "upper", "value": free / float(reference_lower)}     # ratio <= this
    if not free and not reference and free_lower and reference_lower:
        return {"kind": "undetermined", "value": None, "steps_at_least": float(reference_lower),
                "baseline_steps_at_least": float(free_lower)}
    return None


def _fmt(steps: float | None) -> str:
    return "not reached" if steps is None else f"{steps:.3g} steps"


def _report(result: dict[str, Any]) -> list[str]:
    lines = [f"stable gait (training curve) = mean episode length >= {result['threshold']:.0f} for "
             f"{result['consecutive']} iterations in a row"]
    for arm, e in result["arms"].items():
        seeds = ", ".join(f"seed {s}: {_fmt(v)}" for s, v in e.get("steps_to_stable", {}).items())
        lines.append(f"{arm}: mean curve {_fmt(e.get('mean_curve_steps_to_stable'))} "
                     f"(of {e.get('env_steps', 0):.3g}; final mean episode length "
                     f"{e.get('final_mean_episode_length', math.nan):.1f}); {seeds}")
        cost = ", ".join(f"seed {s}: {e['wall_time_s'][s]:.0f} s, {e['steps_per_s'].get(s, math.nan):.0f} steps/s"
                         for s in e.get("wall_time_s", {}))
        if cost:
            lines.append(f"{arm}: wall time {cost}")
    crit = result["stability_criterion"]
    lines.append(f"stable gait (evaluation) = pooled survival >= {crit['survival']:.2f} in {crit['consecutive']} "
                 f"evaluations in a row (stability.csv)")
    for arm, e in result["arms"].items():
        seeds = ", ".join(f"seed {s}: {_fmt(v)}" for s, v in e.get("steps_to_stable_eval", {}).items())
        lines.append(f"{arm} (evaluation): {seeds or 'no evaluations'}")
    base = result["baseline"]
    for suffix, what in (("", "training curve"), ("_eval", "evaluation")):
        for arm, bound in result[f"sample_efficiency_bound{suffix}"].items():
            if bound and bound["kind"] == "undetermined":
                lines.append(f"{base} / {arm} steps to stable ({what}): undetermined (neither reached a "
                             f"stable gait: {arm} needs at least {bound['steps_at_least']:.3g} steps, "
                             f"{base} at least {bound['baseline_steps_at_least']:.3g})")
            elif bound:
                word = {"measured": "", "lower": "at least ", "upper": "at most "}[bound["kind"]]
                lines.append(f"{base} / {arm} steps to stable ({what}): {word}{bound['value']:.2f}x "
                             f"(paper: ~{PAPER_FREE_STEPS / PAPER_REFERENCE_STEPS:.1f}x, "
                             f"{PAPER_FREE_STEPS:.1e} vs {PAPER_REFERENCE_STEPS:.1e})")
            else:
                lines.append(f"{base} / {arm} steps to stable ({what}): unknown (neither reached a stable "
                             f"gait within its budget)")
    return lines
