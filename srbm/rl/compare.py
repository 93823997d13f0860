"""The paper's experiment (§VI-A, fig. 7): reference-based vs reference-free training, the same
seeds, budget (``train.total_frames``) and everything else; mean episode length vs environment
steps, and the steps each needs to reach a stable gait.

``task=compare`` runs one training per (reward, seed) of ``train.compare`` as its own process
(``python -m srbm task=train reward=R seed=S`` plus every override of this command, output in
``<dir>/<R>_seed<S>/``; then ``train.compare.arm_overrides[R]``, what else that arm changes), one
after the other, then aggregates. Re-running with
``train.resume=<dir>`` skips finished runs and resumes unfinished ones from their checkpoints,
so a long experiment survives interruptions; the aggregation alone is
:func:`aggregate` (also what a finished re-run does).

Outputs in ``<dir>``: ``curves.csv`` (reward, seed, iteration, env_steps, mean_episode_length,
mean_return: one row per run and iteration), ``fig7.png`` (per-seed curves thin, the mean over
seeds bold, the 250-step maximum dashed, the stable points marked), ``summary.json``.

"Stable gait" (the paper: "consistently reaches the maximum episode length of 250"): the mean
episode length of an iteration is at least ``stable.fraction * env.episode_steps`` for
``stable.consecutive`` iterations in a row; the steps to reach it are the ``env_steps`` at the
end of the first of those iterations. Reported per seed, and for the mean curve over seeds.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from srbm.errors import NotConverged
from srbm.io import atomic_write_json, atomic_write_text
from srbm.rl.metrics import read_csv

DROPPED_KEYS = ("task", "reward", "seed", "train.resume", "resume", "hydra")
COLORS = {"reference": "tab:blue", "reference_free": "tab:orange"}


def steps_to_stable(env_steps, lengths, threshold: float, consecutive: int) -> float | None:
    """``env_steps`` at the first of ``consecutive`` iterations in a row with length >= threshold."""
    run = 0
    for i, value in enumerate(lengths):
        run = run + 1 if (value is not None and not math.isnan(value) and value >= threshold) else 0
        if run >= consecutive:
            return float(env_steps[i - consecutive + 1])
    return None


def forwarded_overrides(overrides: list[str]) -> tuple[list[str], bool]:
    """The command's overrides minus the ones each run sets itself; and whether ``reward`` was
    added (``+reward=``) rather than overridden."""
    kept, plus_reward = [], False
    for item in overrides:
        key = item.split("=", 1)[0]
        bare = key.lstrip("+~")
        if bare == "reward" and key.startswith("+"):
            plus_reward = True
        if bare in DROPPED_KEYS or bare.split(".")[0] == "hydra" or bare.startswith("hydra/"):
            continue
        kept.append(item)
    return kept, plus_reward


def run_name(reward: str, seed: int) -> str:
    return f"{reward}_seed{int(seed)}"


def _run_state(run_dir: Path, budget: int) -> str:
    """``done`` | ``partial`` | ``new``."""
    import json

    summary = run_dir / "summary.json"
    if summary.is_file():
        try:
            if int(json.loads(summary.read_text()).get("env_steps", 0)) >= budget:
                return "done"
        except (ValueError, OSError):
            pass
    return "partial" if (run_dir / "checkpoint.pt").is_file() else "new"


def _run_child(cmd: list[str], env: dict[str, str]) -> int:
    """Run one training and return its exit code. The child runs in a session of its own, so a
    terminal's Ctrl-C reaches only this process, which passes every SIGINT / SIGTERM / SIGHUP on
    to the child exactly once: the first makes it save a checkpoint and stop, a second stops it
    at once (the training's own semantics). ``kill <this pid>`` therefore stops the experiment
    too, not only a Ctrl-C in the terminal. Raises KeyboardInterrupt once the child has stopped
    on such a signal, even if it had finished its work already."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return subprocess.run(cmd, env=env).returncode
    child = subprocess.Popen(cmd, env=env, start_new_session=True)
    stopped: list[int] = []

    def forward(signum, frame):
        stopped.append(signum)
        print(f"\nsrbm: compare: signal {signum}; passed on to the running training, which saves and stops",
              file=sys.stderr, flush=True)
        try:
            child.send_signal(signal.SIGINT if signum == signal.SIGINT else signal.SIGTERM)
        except ProcessLookupError:
            pass

    sigs = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    old = {sig: signal.signal(sig, forward) for sig in sigs}
    try:
        code = child.wait()
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
    if stopped:
        raise KeyboardInterrupt
    return code


def compare(cfg: DictConfig, out_dir: Path) -> dict[str, Any]:
    from hydra.core.hydra_config import HydraConfig

    ccfg = cfg.train.compare
    resume = cfg.train.get("resume") or cfg.get("resume")
    root = Path(resume).expanduser() if resume else Path(out_dir)
    root.mkdir(parents=True, exist_ok=True)
    overrides, plus_reward = forwarded_overrides(list(HydraConfig.get().overrides.task))
    budget = int(cfg.train.total_frames)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    for reward in ccfg.rewards:
        for seed in ccfg.seeds:
            run_dir = root / run_name(reward, seed)
            state = _run_state(run_dir, budget)
            if state == "done":
                print(f"srbm: compare: {run_dir.name} is finished", file=sys.stderr)
                continue
            cmd = [sys.executable, "-m", "srbm", *overrides, "task=train",
                   f"{'+' if plus_reward else ''}reward={reward}", f"seed={int(seed)}", f"hydra.run.dir={run_dir}",
                   *[str(o) for o in (ccfg.get("arm_overrides") or {}).get(reward, [])]]
            if state == "partial":
                cmd.append(f"train.resume={run_dir}")
            print(f"srbm: compare: {'resuming' if state == 'partial' else 'starting'} {run_dir.name}",
                  file=sys.stderr, flush=True)
            code = _run_child(cmd, env)
            if code in (130, -2):
                raise KeyboardInterrupt
            if code != 0:
                raise NotConverged(f"training run {run_dir.name} failed (exit {code}); "
                                   f"command: {' '.join(cmd)}")
    summary = aggregate(root, list(ccfg.rewards), list(ccfg.seeds), int(cfg.env.episode_steps),
                        float(ccfg.stable.fraction), int(ccfg.stable.consecutive))
    summary["budget"] = budget
    summary["command_overrides"] = overrides
    atomic_write_json(root / "summary.json", summary)
    return summary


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
    result["report"] = _report(result)
    _plot(root / "fig7.png", curves, means, result, episode_steps)
    result["curves"] = str(root / "curves.csv")
    result["figure"] = str(root / "fig7.png")
    return result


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
    if result.get("sample_efficiency_ratio"):
        lines.append(f"reference_free / reference steps to stable: {result['sample_efficiency_ratio']:.2f}x "
                     f"(paper: ~2.5x, 2.0e7 vs 0.8e7)")
    return lines


def _plot(path: Path, curves, means, result, episode_steps: int) -> None:
    """Left: the paper's view (0 to the 250-step maximum). Right: the same curves zoomed to their
    own range, so that arms far below the maximum can still be told apart."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from srbm.viz.plots import save_figure

    fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.8), dpi=150)
    styles = {"reference": "-", "reference_free": "--"}
    for ax in axes:
        for reward, runs in curves.items():
            color = COLORS.get(reward)
            for c in runs.values():
                ax.plot(c["env_steps"], c["mean_episode_length"], color=color, alpha=0.3, linewidth=0.8)
            if reward in means:
                steps, mean = means[reward]
                label = reward.replace("_", "-")
                ax.plot(steps, mean, color=color, linewidth=2.0, linestyle=styles.get(reward, "-"),
                        label=f"{label} (mean of {len(runs)})")
                stable = result["rewards"][reward].get("mean_curve_steps_to_stable")
                if stable is not None:
                    ax.axvline(stable, color=color, linestyle=":", linewidth=1.2)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    full, zoom = axes
    full.axhline(episode_steps, color="0.4", linestyle="--", linewidth=1.0, label=f"maximum ({episode_steps})")
    full.set_ylim(0, episode_steps * 1.08)
    full.set_ylabel("mean episode length [steps]")
    full.set_title("Mean training episode length (paper fig. 7)", fontsize=10)
    full.legend(loc="upper left", fontsize=8)
    zoom.set_title("the same, zoomed to the curves", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=150)
    plt.close(fig)
