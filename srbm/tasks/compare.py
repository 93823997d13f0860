"""``task=compare`` (paper §VI-A, fig. 7): reference-based vs reference-free training, the same
seeds, budget (``train.total_frames``) and everything else.

    python -m srbm task=compare train.total_frames=1433600
    python -m srbm task=compare train.resume=<dir>          # skip finished runs, resume the others

One training per (reward, seed) of ``train.compare`` runs as its own process (``python -m srbm
task=train reward=R seed=S`` plus every override of this command, output in
``<dir>/<R>_seed<S>/``; then ``train.compare.arm_overrides[R]``, what else that arm changes), one
after the other; then :func:`srbm.rl.compare.aggregate` draws the curves and finds the steps to
a stable gait, and this command writes ``summary.json``. A signal to this process is passed on to
the running training, which saves its checkpoint and stops; the next one never starts.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from srbm.errors import NotConverged
from srbm.io import atomic_write_json
from srbm.tasks import TASKS
from srbm.tasks.rl_config import require_groups, rl_provider, rl_run

DROPPED_KEYS = ("task", "reward", "seed", "train.resume", "resume", "hydra")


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


def compare(cfg: DictConfig, out_dir: Path, overrides: list[str]) -> dict[str, Any]:
    """Run (or resume) every arm's trainings with the command's ``overrides``, then aggregate."""
    from srbm.rl.compare import aggregate, run_name

    ccfg = cfg.train.compare
    resume = cfg.train.get("resume") or cfg.get("resume")
    root = Path(resume).expanduser() if resume else Path(out_dir)
    root.mkdir(parents=True, exist_ok=True)
    overrides, plus_reward = forwarded_overrides(overrides)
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
    summary["budget_env_steps"] = budget
    summary["arm_overrides"] = {r: list(v) for r, v in (ccfg.get("arm_overrides") or {}).items()}
    summary["command_overrides"] = overrides
    atomic_write_json(root / "summary.json", summary)
    return summary


@TASKS.register("compare")
def compare_task(cfg: DictConfig, out_dir: Path) -> dict:
    from hydra.core.hydra_config import HydraConfig

    require_groups(cfg, "compare", "train", "env", "reward", "randomization")
    rl_provider(cfg, rl_run(cfg))   # check the config and build the library once, before the runs start
    summary = compare(cfg, out_dir, list(HydraConfig.get().overrides.task))
    for line in summary["report"]:
        print(line)
    return summary
