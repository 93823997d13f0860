"""The PPO training loop (paper §V-B): collect, estimate advantages, update, log, checkpoint.

One iteration:

1. the collector gathers ``frames_per_iteration`` steps (rounded up so that each of the
   ``robots = workers * envs_per_worker`` robots contributes a whole number of ``seq_len``
   sequences), a ``[robots, T]`` batch;
2. ``GAE`` over the whole batch under ``set_recurrent_mode(True)`` (values of the recurrent
   critic from the hidden states stored during collection);
3. ``epochs`` passes over shuffled minibatches of ``batch_size`` whole trajectories, padded
   and masked, each starting from its stored LSTM state (``train.sgd.minibatch=trajectories``,
   the default) or of ``seq_len``-step chunks (``chunks``) (:mod:`srbm.rl.minibatch`), each a
   masked clipped-PPO step (:class:`srbm.rl.loss.MaskedClipPPO`) under recurrent mode; one
   Adam, a learning rate per network, the gradient norm clipped per network; with
   ``sgd.target_kl`` the passes stop after an epoch whose mean approximate KL exceeds it;
   metrics.csv logs ``adam_steps``, ``epochs``, ``kl_early_stop``, ``kl_approx``,
   ``clip_fraction``, ``explained_variance`` (mean over minibatches) and
   ``explained_variance_before`` (the critic on the whole batch before the update);
4. the observation normaliser takes in this batch (after the update, so that every update sees
   the statistics its data were collected with), new weights go to the workers;
5. one row of metrics (:mod:`srbm.rl.metrics`; ``terminated_<name>``: the fraction of the
   iteration's finished episodes ended by each termination term, ``terminated_truncated`` at
   the time limit), a checkpoint every ``checkpoint_every`` iterations, an evaluation
   (:mod:`srbm.rl.evaluate`: a recorded rollout and ``eval.episodes`` randomized episodes) every
   ``eval.every``.

The pieces live beside it: :mod:`srbm.rl.ppo_update` (steps 2-4), :mod:`srbm.rl.resume`,
:mod:`srbm.rl.interrupts`, :mod:`srbm.rl.ablation`, :mod:`srbm.rl.checkpoint`,
:mod:`srbm.rl.metrics`. The trainer takes an :class:`srbm.rl.inputs.RLRun` (plain data) and
returns the run's summary; ``srbm.tasks.train`` builds the one and writes the other.

Checkpoints (``checkpoint.pt`` in the run directory, replaced atomically) hold the networks
(with the normaliser's statistics), the optimizer, the iteration and step counters, the wall
time, the metrics rows and the torch RNG state. ``train.resume=PATH`` (a checkpoint or a run
directory) continues from there: same iteration count, optimizer state and metrics history, new
episodes (the simulators' states are not saved); worker seeds are drawn from ``(seed,
iteration)`` so a resumed run does not replay the randomness of its first iterations.
``train.init_from=PATH`` (a checkpoint, run directory or published policy) starts a *new* run
from those networks instead, under this command's reward, environment and terminations (fine-
tuning); Adam starts fresh, the counters continue (``summary.json`` ``init_from`` says from what).
Its observation may have more blocks than the checkpoint's (:mod:`srbm.rl.widen`: their inputs
start with zero weights, so the policy starts as it was).

Ctrl-C (SIGINT) or SIGTERM: while collecting, the batch is dropped at once; while updating, the
update finishes first (a second Ctrl-C stops at once, without saving). Then a checkpoint of the
last finished iteration is written and :class:`KeyboardInterrupt` propagates (the app exits with
status 130, printing where the run is).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from srbm.errors import ConfigError, SrbmError
from srbm.rl.ablation import ablate
from srbm.rl import stability
from srbm.rl.checkpoint import CHECKPOINT, CHECKPOINT_FORMAT, published_state, save_checkpoint
from srbm.rl.collector import batches as rollout_batches
from srbm.rl.collector import carry_states, env_factory, make_collector, robots, sync_weights, worker_seed
from srbm.rl.eval_episodes import episode_env_configs
from srbm.rl.evaluate import eval_env_configs, evaluate
from srbm.rl.inputs import RLRun
from srbm.rl.interrupts import Interrupts
from srbm.rl.loss import make_loss, make_optimizer
from srbm.rl.metrics import MetricsLog
from srbm.rl.models import make_models
from srbm.rl.ppo_update import episode_stats, ppo_update
from srbm.rl.resume import load_initial, load_resumable
from srbm.rl.widen import load_widened


def sizes(tcfg) -> tuple[int, int, int]:
    """(robots, steps per robot per iteration T, frames per iteration = robots * T)."""
    n = robots(tcfg.collector)
    seq = int(tcfg.sgd.seq_len)
    if n < 1 or seq < 1:
        raise ConfigError("train.collector needs workers * envs_per_worker >= 1 and train.sgd.seq_len >= 1")
    steps = math.ceil(int(tcfg.frames_per_iteration) / (n * seq)) * seq
    return n, steps, n * steps



def build_checked(factory):
    """The first env of a run, with a bad setting in its configs (a ValueError, TypeError or
    KeyError of a term, a gain list, a solver name) turned into a one-line ConfigError."""
    try:
        return factory(num_envs=1, seed=0, seed_torch=False)
    except SrbmError:
        raise
    except (ValueError, TypeError, KeyError) as exc:
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise ConfigError(f"the environment: {message}") from None

class Trainer:
    def __init__(self, run: RLRun, out_dir: Path, provider) -> None:
        if not isinstance(run, RLRun):
            raise TypeError(f"Trainer takes an srbm.rl.inputs.RLRun (srbm.tasks.rl_config.rl_run(cfg)), "
                            f"not {type(run).__name__}")
        torch.set_num_threads(1)
        self.run_inputs = run
        self.tcfg = run.train
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.provider = provider
        self.seed = int(run.seed)
        torch.manual_seed(self.seed)
        np.random.seed(self.seed)

        self.reward_cfg = ablate(run.reward or {}, self.tcfg.ablate_terms)
        self.model_cfg = dataclasses.asdict(self.tcfg.model)
        self.factory = self._factory(run.env, run.randomization)
        probe = build_checked(self.factory)
        try:
            self.obs_dim = int(probe.observation_spec["observation"].shape[-1])
            self.action_spec = probe.action_spec_unbatched
            self.term_names = list(probe.base_env.rewards.names)
            self.termination_reasons = tuple(probe.base_env.termination_reasons)
        finally:
            probe.close()

        self.models = make_models(self.model_cfg, self.obs_dim, self.action_spec)
        self.loss = make_loss(dataclasses.asdict(self.tcfg.loss), self.models.actor, self.models.critic)
        self.optim = make_optimizer(self.models.actor, self.models.critic, **dataclasses.asdict(self.tcfg.optim))
        self.robots, _, self.frames_per_iteration = sizes(self.tcfg)

        self.iteration = 0
        self.env_steps = 0
        self.wall_time = 0.0
        self.rows: list[dict[str, Any]] = []
        self.resumed_from: str | None = None
        self.init_from: dict[str, Any] | None = None
        if run.resume:   # a resumed fine-tuning run keeps its own networks; its init_from is in the checkpoint
            self._resume(run.resume)
        elif run.init_from:
            self._init_from(run.init_from)
        # the budget is in environment steps: whole iterations until env_steps >= total_frames
        # (at least one for a new run), so a resume with other collector sizes still meets it
        remaining = max(int(self.tcfg.total_frames) - self.env_steps, 0 if run.resume else 1)
        self.iterations = self.iteration + math.ceil(remaining / self.frames_per_iteration)

    def _factory(self, env_cfg, randomization_cfg):
        run = self.run_inputs
        return env_factory(env_cfg, self.reward_cfg, randomization_cfg, self.provider, run.mjcf, self.model_cfg,
                           termination_cfg=run.termination)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict[str, Any]:
        return {
            "format": CHECKPOINT_FORMAT,
            "iteration": self.iteration,
            "env_steps": self.env_steps,
            "wall_time_s": self.wall_time,
            "frames_per_iteration": self.frames_per_iteration,
            "models": self.models.state_dict(),
            "optimizer": self.optim.adam.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "metrics": self.rows,
            "model_config": self.model_cfg,
            "obs_dim": self.obs_dim,
            "reward": self.reward_cfg,
            "reward_terms": self.term_names,
            "config": self.run_inputs.config,
            "init_from": self.init_from,
        }

    def save(self) -> Path:
        return save_checkpoint(self.out_dir / CHECKPOINT, self.checkpoint_state())

    def _resume(self, path) -> None:
        file, state = load_resumable(path, self.model_cfg, self.term_names, self.run_inputs.config)
        self.models.load_state_dict(state["models"])
        self.optim.adam.load_state_dict(state["optimizer"])
        # the command's learning rates and Adam epsilon apply (and are what metrics.csv logs)
        optim = self.tcfg.optim
        for group, lr in zip(self.optim.adam.param_groups, (optim.actor_lr, optim.critic_lr)):
            group["lr"], group["eps"] = float(lr), float(optim.eps)
        torch.set_rng_state(state["torch_rng"])
        self.iteration = int(state["iteration"])
        self.env_steps = int(state["env_steps"])
        self.wall_time = float(state["wall_time_s"])
        self.rows = list(state["metrics"])
        self.resumed_from = str(file)
        self.init_from = state.get("init_from")
        print(f"srbm: resuming {file} at iteration {self.iteration} ({self.env_steps} env steps)", file=sys.stderr)
        dropped = stability.drop_rows_after(self.out_dir, self.env_steps)
        if dropped:
            print(f"srbm: {stability.CSV_NAME}: dropped the evaluations at {', '.join(map(str, dropped))} env steps, "
                  f"past the checkpoint (they are made again as the run gets there)", file=sys.stderr)

    def _init_from(self, path) -> None:
        """A new run whose networks (normaliser statistics included) are the checkpoint's, with a
        fresh Adam; the iteration and step counters continue from it, so ``env_steps`` counts all
        the experience the policy has had and ``train.total_frames`` is that total."""
        file, state, widening = load_initial(path, self.model_cfg, self.obs_dim, self.run_inputs.config)
        load_widened(self.models, state["models"], widening, source=str(file))
        self.iteration = int(state.get("iteration") or 0)
        self.env_steps = int(state.get("env_steps") or 0)
        widths = dict(widening.new)
        self.init_from = {"path": str(file), "iteration": self.iteration, "env_steps": self.env_steps,
                          "reward": (state.get("reward") or {}).get("name"), "observation_added": widening.added}
        print(f"srbm: starting from the networks of {file} (iteration {self.iteration}, "
              f"{self.env_steps} env steps)", file=sys.stderr)
        if widening.added:
            print("srbm: train.init_from: the observation gains the blocks "
                  + ", ".join(f"{name} ({widths[name]})" for name in widening.added)
                  + "; their first-layer weights start at zero, their normaliser statistics fresh", file=sys.stderr)

    # ------------------------------------------------------------------ one iteration
    def episode_stats(self, data) -> dict[str, Any]:
        return episode_stats(data, self.term_names, self.termination_reasons)

    def update(self, data) -> dict[str, Any]:
        """:func:`srbm.rl.ppo_update.ppo_update` with this trainer's networks, loss and optimizer."""
        return ppo_update(self.models, self.loss, self.optim, data, self.tcfg.sgd)

    # ------------------------------------------------------------------ evaluation
    def eval_factory(self, speed: float):
        run = self.run_inputs
        env_cfg, rand_cfg = eval_env_configs(run.env, run.randomization, speed, bool(self.tcfg.eval.randomize))
        return self._factory(env_cfg, rand_cfg)

    def episode_factory(self, speed: float):
        """Env factory of the randomized evaluation episodes (the training distribution at ``speed``)."""
        return self._factory(episode_env_configs(self.run_inputs.env, speed), self.run_inputs.randomization)

    def evaluate(self, speeds, out_dir: Path | None, tag: str = "") -> list[dict[str, Any]]:
        ecfg = self.tcfg.eval
        return evaluate(self.models, self.eval_factory, speeds, int(ecfg.steps), out_dir,
                        float(ecfg.side_offset), bool(ecfg.record), seed=self.seed, tag=tag,
                        episodes=int(ecfg.episodes), make_episode_factory=self.episode_factory)

    def _training_eval(self) -> dict[str, Any]:
        speeds = list(self.tcfg.eval.speeds)
        if not speeds:
            return {}
        speed = float(speeds[len(speeds) // 2])
        (result,) = self.evaluate([speed], self.out_dir / "eval", tag=f"iter_{self.iteration:06d}_")
        rollout = result.get("rollout", result)
        row = {f"eval_rollout_{k}": float(rollout[k]) for k in ("steps", "angular_momentum_error", "return")}
        keys = ("mean_episode_length", "survived_fraction", "speed_error", "vx_error", "orientation_error_deg",
                "foot_x_error", "foot_y_error")
        row.update({f"eval_{k}": float(result[k]) for k in keys if k in result})
        return row

    def _stability_eval(self) -> dict[str, Any]:
        """The evaluation criterion's run at this point (srbm.rl.stability): its row in
        stability.csv, its policy file, and the columns for this iteration's metrics row."""
        scfg = self.tcfg.stability
        env = self.run_inputs.env
        command_range = (env.get("command") or {}).get("speed_range") or self.provider.speed_range
        speeds = stability.stability_speeds(scfg.speeds, int(scfg.count), tuple(command_range))
        result = stability.evaluate_stability(self.models, self.episode_factory, speeds, int(scfg.episodes),
                                              int(scfg.steps), seed=self.seed)
        stability.append_row(self.out_dir, {"env_steps": self.env_steps, "iteration": self.iteration, **result})
        save_checkpoint(self.out_dir / stability.DIR_NAME / f"env_steps_{self.env_steps:010d}.pt",
                        published_state(self.checkpoint_state(), str(self.out_dir / CHECKPOINT)))
        row = {"stability_survival": result["survival"], "stability_mean_episode_length": result["mean_episode_length"]}
        if result.get("turn_success") is not None:
            row["stability_turn_success"] = result["turn_success"]
        return row

    # ------------------------------------------------------------------ the loop
    def run(self) -> dict[str, Any]:
        """Train to the budget (see the module docstring); the run's summary."""
        from tqdm import tqdm

        tcfg = self.tcfg
        reward_name = str(self.reward_cfg.get("name"))
        log = MetricsLog(self.out_dir, self.rows, rerun=bool(tcfg.rerun),
                         title=f"train {reward_name} seed {self.seed}")
        self.rows = log.rows
        interrupts = Interrupts()
        bar = tqdm(total=self.env_steps + (self.iterations - self.iteration) * self.frames_per_iteration,
                   initial=self.env_steps, unit="step",
                   unit_scale=True, dynamic_ncols=True, disable=not bool(tcfg.progress), file=sys.stderr,
                   desc=f"{reward_name} seed {self.seed}", mininterval=1.0)
        collector = None
        consistent = True
        finished = False
        eval_every = int(tcfg.eval.every)
        stability_every = int(tcfg.stability.every_env_steps)
        wall_base, wall_start = self.wall_time, time.perf_counter()   # wall time includes the start-up
        try:
            interrupts.install()
            if bool(tcfg.stability.at_start):
                self._stability_eval()
            if self.iteration < self.iterations:
                interrupts.phase = "startup"   # deferred like an update: the workers must be shut down
                collector = make_collector(tcfg.collector, self.factory, self.models,
                                           self.frames_per_iteration, worker_seed(self.seed, self.iteration))
                torch.set_num_threads(1)
                batches = rollout_batches(collector, self.models)
                if interrupts.requested:
                    raise KeyboardInterrupt
            while self.iteration < self.iterations:
                t0 = time.perf_counter()
                interrupts.phase = "collect"
                data = next(batches)
                t1 = time.perf_counter()
                interrupts.phase = "update"
                consistent = False
                row = self.episode_stats(data)
                carry_states(collector, self.models, data)      # before the update changes the critic
                torch.set_num_threads(max(int(tcfg.sgd.threads), 1))
                try:
                    row.update(self.update(data))
                finally:
                    torch.set_num_threads(1)
                sync_weights(collector, self.models)
                t2 = time.perf_counter()
                self.iteration += 1
                self.env_steps += self.frames_per_iteration
                if eval_every > 0 and self.iteration % eval_every == 0 and self.iteration < self.iterations:
                    row.update(self._training_eval())
                if stability.due(self.env_steps - self.frames_per_iteration, self.env_steps, stability_every):
                    row.update(self._stability_eval())
                t3 = time.perf_counter()
                self.wall_time = wall_base + t3 - wall_start
                # steps/s of training (collection + update); the evaluation's time is eval_s
                row.update(iteration=self.iteration, env_steps=self.env_steps, wall_time_s=self.wall_time,
                           collect_s=t1 - t0, update_s=t2 - t1, eval_s=t3 - t2, iteration_s=t3 - t0,
                           steps_per_s=self.frames_per_iteration / (t2 - t0),
                           collect_steps_per_s=self.frames_per_iteration / (t1 - t0),
                           lr_actor=float(tcfg.optim.actor_lr), lr_critic=float(tcfg.optim.critic_lr))
                log.append(row)
                consistent = True
                if self.iteration % max(int(tcfg.checkpoint_every), 1) == 0:
                    self.save()
                bar.update(self.frames_per_iteration)
                bar.set_postfix(it=self.iteration, len=f"{row['mean_episode_length']:.0f}",
                                ret=f"{row['mean_return']:.2f}", sps=f"{row['steps_per_s']:.0f}")
                if interrupts.requested:
                    raise KeyboardInterrupt
            finished = True
        except KeyboardInterrupt:
            bar.close()
            if consistent:
                path = self.save()
                print(f"srbm: saved {path} at iteration {self.iteration}; continue with "
                      f"train.resume={path}", file=sys.stderr)
            else:
                print(f"srbm: stopped inside an update; the last checkpoint is {self.out_dir / CHECKPOINT}",
                      file=sys.stderr)
            raise
        finally:
            interrupts.restore()
            bar.close()
            if collector is not None:
                collector.shutdown()
            torch.set_num_threads(1)   # the collector's shutdown sets it back to its own value
            if not finished:
                log.close()
        try:
            path = self.save()
            final = self.evaluate(list(tcfg.eval.speeds), self.out_dir / "eval", tag="final_") \
                if eval_every >= 0 else []
        finally:
            log.close()
        return self.summary(path, final)

    def summary(self, checkpoint: Path, final_eval: list[dict[str, Any]]) -> dict[str, Any]:
        last = self.rows[-1] if self.rows else {}
        rates = [r["steps_per_s"] for r in self.rows if "steps_per_s" in r]
        return {
            "task": "train",
            "reward": str(self.reward_cfg.get("name")),
            "ablate_terms": list(self.tcfg.ablate_terms),
            "seed": self.seed,
            "iterations": self.iteration,
            "env_steps": self.env_steps,
            "frames_per_iteration": self.frames_per_iteration,
            "robots": self.robots,
            "wall_time_s": self.wall_time,
            # None, not NaN, where nothing was measured (no episode ended): a NaN fails the run
            "steps_per_s": float(np.median(rates)) if rates else None,
            "mean_episode_length": _measured(last.get("mean_episode_length")),
            "mean_return": _measured(last.get("mean_return")),
            "checkpoint": str(checkpoint),
            "metrics": str(self.out_dir / "metrics.csv"),
            "resumed_from": self.resumed_from,
            "init_from": self.init_from,
            "final_eval": final_eval,
        }


def _measured(value):
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else value
