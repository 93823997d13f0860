"""The evaluation criterion of a stable gait (``train.stability``; paper fig. 7, issue 22).

Every ``every_env_steps`` environment steps the trainer evaluates the deterministic policy on
the training simulation, under the training randomization and from the training start states:
``episodes`` randomized episodes at each of ``speeds`` (null: ``count`` speeds evenly over the
commanded range, 0.1-3.5 m/s on the running library), each cut at ``steps`` policy steps. The
pooled fraction of episodes that last all ``steps`` is the evaluation's *survival*. A run is
stable once ``consecutive`` evaluations in a row reach ``survival`` (default 2 at >= 0.95); its
steps to stable are the env steps of the first of them (:func:`steps_to_stable_eval`).

Each evaluation is a row of ``stability.csv`` in the run directory (env steps, iteration,
survival, mean episode length, per-speed survival and, where turns were asked for, the judged
turns and their success fraction, :mod:`srbm.rl.eval_episodes`) and its columns in that iteration's
``metrics.csv`` row; its policy is kept as ``stability/env_steps_<N>.pt`` (a published-size
file), so that any point can be judged again later, e.g. on ``env/sim=paper``
(``python -m srbm task=eval checkpoint=<run>/stability/env_steps_<N>.pt env/sim=paper``).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from srbm.io import atomic_write_text

CSV_NAME = "stability.csv"
DIR_NAME = "stability"
COLUMNS = ("env_steps", "iteration", "survival", "episodes", "mean_episode_length", "speeds", "survival_per_speed",
           "turns_judged", "turn_success")        # the last two empty where no turn was asked for


def stability_speeds(speeds, count: int, speed_range: tuple[float, float]) -> list[float]:
    """``speeds``, or ``count`` speeds evenly over ``speed_range``."""
    if speeds:
        return [float(v) for v in speeds]
    lo, hi = speed_range
    return [round(float(v), 4) for v in np.linspace(lo, hi, int(count))]


def due(previous_steps: int, steps: int, every: int) -> bool:
    """Whether an evaluation falls between ``previous_steps`` (exclusive) and ``steps``."""
    return every > 0 and steps // every > previous_steps // every


def evaluate_stability(models, episode_factory: Callable[[float], Any], speeds, episodes: int, steps: int,
                       seed: int) -> dict[str, Any]:
    """The pooled survival of ``episodes`` randomized episodes per speed (see the module docstring)."""
    from srbm.rl.eval_episodes import evaluate_episodes

    per_speed = [evaluate_episodes(models, episode_factory(float(v)), float(v), int(episodes), int(steps), seed=seed)
                 for v in speeds]
    total = sum(r["episodes"] for r in per_speed)
    survived = sum(r["survived_fraction"] * r["episodes"] for r in per_speed)
    lengths = [length for r in per_speed for length in r["episode_lengths"]]
    turns = [r["turns"] for r in per_speed if r.get("turns")]
    judged = sum(t["judged"] for t in turns)
    return {"survival": survived / max(total, 1), "episodes": total,
            "mean_episode_length": float(np.mean(lengths)) if lengths else math.nan,
            "speeds": [float(v) for v in speeds],
            "survival_per_speed": [float(r["survived_fraction"]) for r in per_speed],
            "turns_judged": judged if turns else None,
            "turn_success": sum(t["succeeded"] for t in turns) / judged if judged else None}


def append_row(run_dir: Path, row: dict[str, Any]) -> None:
    """Add an evaluation to ``stability.csv`` (rewritten atomically). Rows at or past its env steps
    are dropped first: they are evaluations of a run resumed from an earlier checkpoint, on a
    timeline that the resumed run replaces."""
    rows = [r for r in read_rows(run_dir) if r["env_steps"] < int(row["env_steps"])]
    rows.append(row)
    _write_rows(run_dir, rows)


def drop_rows_after(run_dir: Path, env_steps: int) -> list[int]:
    """Remove the evaluations past ``env_steps`` (a run resumed from a checkpoint older than its
    last evaluations); returns their env steps. Their policy files stay in ``stability/``."""
    rows = read_rows(run_dir)
    dropped = [r["env_steps"] for r in rows if r["env_steps"] > int(env_steps)]
    if dropped:
        _write_rows(run_dir, [r for r in rows if r["env_steps"] <= int(env_steps)])
    return dropped


def _write_rows(run_dir: Path, rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (" ".join(f"{x:g}" for x in r[k]) if isinstance(r.get(k), list) else r.get(k))
                         for k in COLUMNS})
    atomic_write_text(Path(run_dir) / CSV_NAME, buf.getvalue())


def read_rows(run_dir: Path) -> list[dict[str, Any]]:
    path = Path(run_dir) / CSV_NAME
    if not path.is_file():
        return []
    out = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            out.append({"env_steps": int(float(r["env_steps"])), "iteration": int(float(r["iteration"])),
                        "survival": float(r["survival"]), "episodes": int(float(r["episodes"])),
                        "mean_episode_length": float(r["mean_episode_length"]),
                        "speeds": [float(x) for x in r["speeds"].split()],
                        "survival_per_speed": [float(x) for x in r["survival_per_speed"].split()],
                        "turns_judged": int(float(r["turns_judged"])) if r.get("turns_judged") else None,
                        "turn_success": float(r["turn_success"]) if r.get("turn_success") else None})
    return out


def steps_to_stable_eval(rows: list[dict[str, Any]], survival: float = 0.95, consecutive: int = 2) -> float | None:
    """Env steps of the first of ``consecutive`` evaluations in a row with survival >= ``survival``."""
    run = 0
    rows = sorted(rows, key=lambda r: r["env_steps"])
    for i, r in enumerate(rows):
        run = run + 1 if r["survival"] >= survival else 0
        if run >= consecutive:
            return float(rows[i - consecutive + 1]["env_steps"])
    return None
