"""``task=compare`` (paper §VI-A, fig. 7): the arms of ``train.compare.arms`` (the reference
reward with the standing or the feed-forward action centre, the reference-free baseline), the
same seeds, budget (``train.total_frames``, or an arm's own) and everything else.

    python -m srbm task=compare train.total_frames=20000000
    python -m srbm task=compare train.resume=<dir>          # skip finished runs, resume the others

One training per (arm, seed) runs as its own process (``python -m srbm task=train seed=S`` plus
every override of this command, then the arm's overrides, output in ``<dir>/<arm>_seed<S>/``),
one after the other; a run directory that already holds a ``checkpoint.pt`` is resumed (copy a
checkpoint there to continue an earlier run as an arm); then :func:`srbm.rl.compare.aggregate` draws the curves and finds the steps to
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

DROPPED_KEYS = ("task", "seed", "train.resume", "resume", "hydra")


def forwarded_overrides(overrides: list[str], arm: list[str] = ()) -> list[str]:
    """The command's overrides minus the ones each run sets itself and the keys the arm sets."""
    arm_keys = {item.split("=", 1)[0].lstrip("+~") for item in arm}
    kept = []
    for item in overrides:
        bare = item.split("=", 1)[0].lstrip("+~")
        if bare in DROPPED_KEYS or bare in arm_keys or bare.split(".")[0] == "hydra" or bare.startswith("hydra/"):
            continue
        kept.append(item)
    return kept


def arm_budget(arm: list[str], budget: int) -> int:
    """The arm's own ``train.total_frames=`` if it has one, else the command's."""
    for item in arm:
        key, _, value = item.partition("=")
        if key.lstrip("+") == "train.total_frames":
            return int(float(value))
    return budget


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
    budget = int(cfg.train.total_frames)
    arms = {name: [str(o) for o in items] for name, items in ccfg.arms.items()}
    env = dict(os.environ, OMP_NUM_THREADS="1")
    for name, arm in arms.items():
        for seed in ccfg.seeds:
            run_dir = root / run_name(name, seed)
            state = _run_state(run_dir, arm_budget(arm, budget))
            if state == "done":
                print(f"srbm: compare: {run_dir.name} is finished", file=sys.stderr)
                continue
            cmd = [sys.executable, "-m", "srbm", *forwarded_overrides(overrides, arm), "task=train",
                   f"seed={int(seed)}", f"hydra.run.dir={run_dir}", *arm]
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
    scfg = cfg.train.stability
    summary = aggregate(root, list(arms), list(ccfg.seeds), int(cfg.env.episode_steps),
                        float(ccfg.stable.fraction), int(ccfg.stable.consecutive), float(scfg.survival),
                        int(scfg.consecutive), baseline=str(ccfg.baseline))
    summary["budget"] = budget
    summary["budget_env_steps"] = {name: arm_budget(arm, budget) for name, arm in arms.items()}
    summary["arm_overrides"] = arms
    summary["command_overrides"] = forwarded_overrides(overrides)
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
