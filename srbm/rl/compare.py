"""The paper's experiment (§VI-A, fig. 7): reference-based vs reference-free training, the same
seeds, budget (``train.total_frames``) and everything else; mean episode length vs environment
steps, and the steps each needs to reach a stable gait.

``task=compare`` (:mod:`srbm.tasks.compare`) runs one training per (reward, seed), each in
``<dir>/<R>_seed<S>/`` (:func:`run_name`); this module aggregates them (:func:`aggregate`, also
what a finished re-run does).

Outputs in ``<dir>``: ``curves.csv`` (reward, seed, iteration, env_steps, mean_episode_length,
mean_return: one row per run and iteration), ``fig7.png`` (per-seed curves thin, the mean over
seeds bold, the 250-step maximum dashed, the stable points marked); ``srbm.tasks.compare``
writes the returned summary to ``summary.json``.

"Stable gait" (the paper: "consistently reaches the maximum episode length of 250"): the mean
episode length of an iteration is at least ``stable.fraction * env.episode_steps`` for
``stable.consecutive`` iterations in a row; the steps to reach it are the ``env_steps`` at the
end of the first of those iterations. Reported per seed, and for the mean curve over seeds.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from srbm.io import atomic_write_text
from srbm.rl.metrics import read_csv

def steps_to_stable(env_steps, lengths, threshold: float, consecutive: int) -> float | None:
    """``env_steps`` at the first of ``consecutive`` iterations in a row with length >= threshold."""
    run = 0
    for i, value in enumerate(lengths):
        run = run + 1 if (value is not None and not math.isnan(value) and value >= threshold) else 0
        if run >= consecutive:
            return float(env_steps[i - consecutive + 1])
    return None


def run_name(reward: str, seed: int) -> str:
    return f"{reward}_seed{int(seed)}"


def aggregate(root: Path, rewards: list[str], seeds: list[int], episode_steps: int = 250,
              fraction: float = 0.98, consecutive: int = 3) -> dict[str, Any]:
    """``curves.csv``, ``fig7.png`` and the summary dict from the runs under ``root``."""
    root = Path(root)
    threshold = fraction * episode_steps
    curves: dict[str, dict[int, dict[str, np.ndarray]]] = {}
    lines = ["reward,seed,iteration,env_steps,mean_episode_length,mean_return"]
    for reward in rewards:
        curves[reward] = {}
        for seed in seeds:
            path = root / run_name(reward, seed) / "metrics.csv"
            if not path.is_file():
                continue
            rows = read_csv(path)
            c = {k: np.array([r[k] for r in rows]) for k in
                 ("iteration", "env_steps", "mean_episode_length", "mean_return", "wall_time_s")}
            curves[reward][int(seed)] = c
            for i in range(len(rows)):
                lines.append(f"{reward},{int(seed)},{int(c['iteration'][i])},{int(c['env_steps'][i])},"
                             f"{c['mean_episode_length'][i]:.6g},{c['mean_return'][i]:.6g}")
    atomic_write_text(root / "curves.csv", "\n".join(lines) + "\n")

    result: dict[str, Any] = {"task": "compare", "dir": str(root), "threshold": threshold,
                              "consecutive": consecutive, "rewards": {}}
    means: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for reward, runs in curves.items():
        per_seed = {seed: steps_to_stable(c["env_steps"], c["mean_episode_length"], threshold, consecutive)
                    for seed, c in runs.items()}
        entry: dict[str, Any] = {"seeds": sorted(runs), "steps_to_stable": per_seed}
        # the cost of each run: wall time of its training (cumulative over resumes) and steps/s
        entry["wall_time_s"] = {seed: float(c["wall_time_s"][-1]) for seed, c in runs.items()}
        entry["steps_per_s"] = {seed: float(c["env_steps"][-1] / c["wall_time_s"][-1])
                                for seed, c in runs.items() if c["wall_time_s"][-1] > 0}
        if runs:
            n = min(len(c["env_steps"]) for c in runs.values())
            steps = next(iter(runs.values()))["env_steps"][:n]
            mean = np.nanmean(np.stack([c["mean_episode_length"][:n] for c in runs.values()]), axis=0)
            means[reward] = (steps, mean)
            entry["mean_curve_steps_to_stable"] = steps_to_stable(steps, mean, threshold, consecutive)
            entry["env_steps"] = int(steps[-1]) if n else 0
            entry["final_mean_episode_length"] = float(mean[-1]) if n else math.nan
            entry["best_mean_episode_length"] = float(np.nanmax(mean)) if n else math.nan
            reached = [v for v in per_seed.values() if v is not None]
            entry["seeds_stable"] = len(reached)
            entry["median_steps_to_stable"] = float(np.median(reached)) if len(reached) == len(runs) else None
        result["rewards"][reward] = entry

    ref, free = result["rewards"].get("reference", {}), result["rewards"].get("reference_free", {})
    a, b = ref.get("mean_curve_steps_to_stable"), free.get("mean_curve_steps_to_stable")
    result["sample_efficiency_ratio"] = (b / a) if (a and b) else None
    result["steps_to_stable"] = {reward: e.get("mean_curve_steps_to_stable") for reward, e in result["rewards"].items()}
    result["sample_efficiency_bound"] = _ratio_bound(a, b, ref.get("env_steps"), free.get("env_steps"))
    result["report"] = _report(result)
    from srbm.viz.learning_curves import plot_learning_curves

    plot_learning_curves(root / "fig7.png", curves, means, result, episode_steps)
    result["curves"] = str(root / "curves.csv")
    result["figure"] = str(root / "fig7.png")
    return result


def _ratio_bound(reference: float | None, free: float | None, reference_budget, free_budget) -> dict[str, Any] | None:
    """What the runs say about reference_free / reference steps to stable where an arm did not
    get there: an arm that did not reach it needed more than its budget."""
    if reference and free:
        return {"kind": "measured", "value": free / reference}
    if reference and not free and free_budget:
        return {"kind": "lower", "value": float(free_budget) / reference}     # ratio > this
    if free and not reference and reference_budget:
        return {"kind": "upper", "value": free / float(reference_budget)}     # ratio < this
    return None


def _fmt(steps: float | None) -> str:
    return "not reached" if steps is None else f"{steps:.3g} steps"


def _report(result: dict[str, Any]) -> list[str]:
    lines = [f"stable gait = mean episode length >= {result['threshold']:.0f} for "
             f"{result['consecutive']} iterations in a row"]
    for reward, e in result["rewards"].items():
        seeds = ", ".join(f"seed {s}: {_fmt(v)}" for s, v in e.get("steps_to_stable", {}).items())
        lines.append(f"{reward}: mean curve {_fmt(e.get('mean_curve_steps_to_stable'))} "
                     f"(of {e.get('env_steps', 0):.3g}; final mean episode length "
                     f"{e.get('final_mean_episode_length', math.nan):.1f}); {seeds}")
        cost = ", ".join(f"seed {s}: {e['wall_time_s'][s]:.0f} s, {e['steps_per_s'].get(s, math.nan):.0f} steps/s"
                         for s in e.get("wall_time_s", {}))
        if cost:
            lines.append(f"{reward}: wall time {cost}")
    bound = result.get("sample_efficiency_bound")
    if bound:
        word = {"measured": "", "lower": "more than ", "upper": "less than "}[bound["kind"]]
        lines.append(f"reference_free / reference steps to stable: {word}{bound['value']:.2f}x "
                     f"(paper: ~2.5x, 2.0e7 vs 0.8e7)")
    elif result["rewards"]:
        lines.append("reference_free / reference steps to stable: unknown (neither arm reached a stable gait "
                     "within its budget)")
    return lines
