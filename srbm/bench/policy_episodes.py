"""What the policy diagnostics share (srbm.bench.friction_demand, srbm.bench.push_timing): a
policy's randomized episodes at one commanded speed, run as ``task=robustness`` runs them (the
policy's networks, reward and interface from its file, the environment from the app's config with
``env/sim=paper`` by default, deterministic actions, every robot's first episode), with a callback
after each step, and the command-line arguments for them."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np


def add_arguments(ap: argparse.ArgumentParser, episodes: int) -> None:
    """The policy, the app's overrides, the episodes and the outputs."""
    ap.add_argument("checkpoint", help="a policy file, checkpoint.pt or training run directory")
    ap.add_argument("overrides", nargs="*", help="the app's overrides (env/sim=..., termination=...)")
    ap.add_argument("--min-force", type=float, default=50.0, help="N: a foot carrying less is not in stance")
    ap.add_argument("--episodes", type=int, default=episodes)
    ap.add_argument("--steps", type=int, default=250)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, help="write the results as JSON")
    ap.add_argument("--plot", type=Path, help="draw them (PNG)")


def check_arguments(ap: argparse.ArgumentParser, a: argparse.Namespace) -> None:
    if a.episodes < 1 or a.steps < 1 or a.min_force < 0:
        ap.error("--episodes and --steps must be >= 1, --min-force >= 0")


class PolicyEpisodes:
    """The policy of ``checkpoint`` under the app's config composed from ``overrides``, and the
    reference library that config names."""

    def __init__(self, checkpoint: str, overrides: list[str]) -> None:
        from srbm.config import compose
        from srbm.rl.checkpoint import load_checkpoint, resolve_checkpoint
        from srbm.rl.evaluate import policy_env_config, policy_models
        from srbm.tasks.rl_config import rl_provider, rl_run

        cfg = compose(["env/sim=paper", *overrides])
        self.run = rl_run(cfg)
        self.provider = rl_provider(cfg, self.run)
        self.checkpoint = str(checkpoint)
        self.state = load_checkpoint(resolve_checkpoint(checkpoint))
        self.models = policy_models(self.state)
        self.env_cfg = policy_env_config(self.run.env, self.state)

    @property
    def env_steps(self) -> int:
        return int(self.state["env_steps"])

    def run_episodes(self, speed: float, episodes: int, steps: int, seed: int,
                     on_step: Callable[[Any, np.ndarray], None], extra_terms: Mapping[str, Any] | None = None,
                     label: str = "diagnostic"):
        """``episodes`` first episodes at ``speed``, cut at ``steps``, with ``extra_terms`` added
        to the run's randomization; ``on_step(base_env, alive)`` after each step. Returns the
        episodes' lengths and ends (:class:`srbm.env.rollout.FirstEpisodes`)."""
        import torch
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        from srbm.env.rollout import run_first_episodes
        from srbm.env.schedule import with_terms
        from srbm.errors import ConfigError
        from srbm.rl.collector import env_factory
        from srbm.rl.eval_episodes import episode_env_configs

        lo, hi = self.provider.speed_range
        if not lo - 1e-9 <= float(speed) <= hi + 1e-9:
            raise ConfigError(f"speed {speed:g} is outside the reference library's range [{lo:g}, {hi:g}] m/s")
        rand = with_terms(self.run.randomization, dict(extra_terms), label) if extra_terms else self.run.randomization
        env = env_factory(episode_env_configs(self.env_cfg, speed), self.state["reward"], rand, self.provider,
                          self.run.mjcf, self.state["model_config"], termination_cfg=self.run.termination)(
            num_envs=int(episodes), seed=int(seed), seed_torch=False)
        try:
            base = env.base_env
            with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
                return run_first_episodes(env, self.models.collect_policy, int(steps),
                                          lambda alive: on_step(base, alive), base.termination_reasons)
        finally:
            env.close()


def run_main(ap: argparse.ArgumentParser, a: argparse.Namespace, measure: Callable[[], dict],
             summarise: Callable[[dict], dict], table: Callable[[dict], str], plot: Callable[[dict, Path], Path],
             name: str) -> int:
    """Measure, print the table, write the summary (``--out``) and the figure (``--plot``); a bad
    override or setting (a ConfigError, Hydra's or OmegaConf's) is one line and exit code 2."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from srbm.errors import ConfigError
    from srbm.io import atomic_write_json

    try:
        measured = measure()
    except (ConfigError, HydraException, OmegaConfBaseException) as exc:
        ap.exit(2, f"{name}: {str(exc).splitlines()[0]}\n")
    result = summarise(measured)
    print(table(result))
    if a.out:
        atomic_write_json(a.out, result)
    if a.plot:
        print(plot(measured, a.plot))
    return 0
