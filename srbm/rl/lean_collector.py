"""Collector kind ``lean``: worker processes that step the environment's NumPy core and the
policy's plain torch modules, with no tensordict in the loop.

Each of ``workers`` processes builds the same batched environment as TorchRL's collectors would
(``env_factory(num_envs=envs_per_worker, seed=worker_seed(seed, w))``, its base
:class:`~srbm.env.locomotion_env.LocomotionEnv`) and a copy of the networks. Per policy step it calls
the observation normaliser and :meth:`~srbm.rl.models.NetworkCore.step` of the actor, samples
the action from the actor's distribution, and calls :meth:`LocomotionEnv.step_arrays`; robots whose episode
ended are reset with :meth:`LocomotionEnv.reset_arrays` and their recurrent states zeroed, as
TorchRL's ``step_and_maybe_reset`` with ``InitTracker``, ``StepCounter``, ``RewardSum`` and the
state primers does. Steps are written into shared-memory buffers; the trainer's process joins
them into one :class:`~srbm.rl.batch.RolloutBatch`.

The critic: the values are the update's (it runs the critic over whole trajectories for GAE), so
only a recurrent critic's state where a trajectory crosses into the next batch is needed here.
By default (``train.collector.critic_in_collection=false``) the trainer computes it from the
batch with the critic that collected it (:func:`srbm.rl.collector.carry_states`) and writes it
into the buffers (:meth:`LeanCollector.set_initial_states`); with ``true`` the workers step the
critic beside the actor, as TorchRL's collectors do.

Weights: :meth:`LeanCollector.update_policy_weights_` copies the networks' parameters and
buffers (the normaliser's statistics too) into shared memory; each worker loads them before it
collects. Workers ignore SIGINT (Ctrl-C is the trainer's), run one torch thread, and exit when
the trainer's end of their pipe closes. A worker's exception reaches the trainer as a
``RuntimeError`` with the worker's traceback.
"""

from __future__ import annotations

import signal
import traceback
from typing import Any, Callable

import cloudpickle
import numpy as np
import torch
import torch.multiprocessing as mp
from tensordict import TensorDict

from srbm.rl.batch import RolloutBatch

# per-step fields: (key in the batch, trailing shape, dtype); "<obs>" is the observation size
STEP_FIELDS = (
    ("observation", ("obs",), torch.float32),
    ("is_init", (1,), torch.bool),
    ("action", ("act",), torch.float32),
    ("action_log_prob", (), torch.float32),
    (("next", "observation"), ("obs",), torch.float32),
    (("next", "reward"), (1,), torch.float32),
    (("next", "done"), (1,), torch.bool),
    (("next", "terminated"), (1,), torch.bool),
    (("next", "truncated"), (1,), torch.bool),
    (("next", "termination_reason"), (1,), torch.int64),
    (("next", "diverged"), (1,), torch.bool),
    (("next", "step_count"), (1,), torch.int64),
    (("next", "episode_reward"), (1,), torch.float32),
)
ENV_OUTPUTS = ("reward", "done", "terminated", "truncated", "termination_reason", "diverged")


def _name(key) -> str:
    return key if isinstance(key, str) else "/".join(key)


def allocate(robots: int, steps: int, obs_dim: int, act_dim: int, term_names, state_shapes) -> dict[str, torch.Tensor]:
    """Shared-memory buffers of one worker's batch (flat names: ``next/reward``, ``state/actor_h``)."""
    sizes = {"obs": obs_dim, "act": act_dim}
    out = {}
    for key, tail, dtype in STEP_FIELDS:
        shape = (robots, steps, *(sizes.get(d, d) for d in tail))
        out[_name(key)] = torch.zeros(shape, dtype=dtype).share_memory_()
    for name in term_names:
        out[f"next/reward_terms/{name}"] = torch.zeros((robots, steps, 1)).share_memory_()
    for key, shape in state_shapes.items():
        out[f"state/{key}"] = torch.zeros((robots, *shape)).share_memory_()
    return out


def shared_weights(models) -> dict[str, dict[str, torch.Tensor]]:
    return {net: {k: v.detach().clone().share_memory_() for k, v in sd.items()}
            for net, sd in models.state_dict().items()}


class Rollout:
    """One worker's robots, networks and episode bookkeeping between batches."""

    def __init__(self, env, models, seed: int, step_critic: bool = True) -> None:
        torch.manual_seed(int(seed))
        self.env = env
        self.models = models
        n = env.num_envs
        self.n = n
        out = env.reset_arrays(None)
        self.obs = out["observation"]
        self.is_init = np.ones(n, bool)
        self.step_count = np.zeros(n, np.int64)
        self.episode_reward = np.zeros(n, np.float32)
        self.cores = [c for c in (models.actor_core, models.critic_core) if c.recurrent]
        # the networks stepped here; a critic that is not has its batch-start state written into
        # the buffer by the trainer (LeanCollector.set_initial_states)
        self.stepped = [c for c in self.cores if step_critic or c is not models.critic_core]
        self.states = {c.name: c.zero_state(n) for c in self.stepped}

    def state_shapes(self) -> dict[str, tuple[int, int]]:
        return {key: (c.lstm.num_layers, c.lstm.hidden_size) for c in self.cores for key in c.state_keys}

    @torch.no_grad()
    def collect(self, buf: dict[str, torch.Tensor], steps: int, explore: bool = True) -> None:
        models, env = self.models, self.env
        for core in self.stepped:
            for key, s in zip(core.state_keys, self.states[core.name]):
                buf[f"state/{key}"].copy_(s.transpose(0, 1))
        obs_b, init_b = buf["observation"].numpy(), buf["is_init"].numpy()
        act_b, logp_b = buf["action"].numpy(), buf["action_log_prob"].numpy()
        next_obs_b = buf["next/observation"].numpy()
        outs = {k: buf[f"next/{k}"].numpy() for k in ENV_OUTPUTS}
        count_b, ret_b = buf["next/step_count"].numpy(), buf["next/episode_reward"].numpy()
        terms_b = {name: buf[f"next/reward_terms/{name}"].numpy() for name in env.rewards.names}
        critic = models.critic_core if models.critic_core in self.stepped else None
        for t in range(int(steps)):
            obs_b[:, t] = self.obs
            init_b[:, t, 0] = self.is_init
            x = models.obs_norm(torch.from_numpy(self.obs))
            actor_out, self.states["actor"] = models.actor_core.step(x, self.states.get("actor", ()))
            dist = models.dist(actor_out)
            action = dist.sample() if explore else models.deterministic_action(dist)
            logp_b[:, t] = dist.log_prob(action).numpy()
            if critic is not None:
                _, self.states["critic"] = critic.step(x, self.states["critic"])
            action = action.numpy()
            act_b[:, t] = action
            out = env.step_arrays(action)
            for key in ENV_OUTPUTS:
                outs[key][:, t] = out[key]
            for name, value in out["reward_terms"].items():
                terms_b[name][:, t] = value
            next_obs_b[:, t] = out["observation"]
            self.step_count += 1
            self.episode_reward += out["reward"][:, 0]
            count_b[:, t, 0] = self.step_count
            ret_b[:, t, 0] = self.episode_reward
            done = out["done"][:, 0]
            self.obs = out["observation"]
            self.is_init = done.copy()
            if done.any():
                reset = env.reset_arrays(done)
                self.obs = np.where(done[:, None], reset["observation"], self.obs)
                self.step_count[done] = 0
                self.episode_reward[done] = 0.0
                for core in self.stepped:
                    self.states[core.name] = tuple(torch.where(torch.from_numpy(done)[None, :, None],
                                                               torch.zeros_like(s), s)
                                                   for s in self.states[core.name])


def _worker(conn, env_factory: bytes, num_envs: int, seed: int, models, weights, steps: int,
            step_critic: bool = True) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    torch.set_num_threads(1)
    try:
        env = cloudpickle.loads(env_factory)(num_envs=num_envs, seed=seed, seed_torch=False).base_env
        rollout = Rollout(env, models, seed, step_critic)
        buf = allocate(env.num_envs, steps, env.observation_spec["observation"].shape[-1],
                       env.action_spec.shape[-1], env.rewards.names, rollout.state_shapes())
        conn.send(("ready", buf))
    except Exception:  # noqa: BLE001 - reported to the trainer, which raises it
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            command, arg = conn.recv()
        except (EOFError, OSError):
            return
        if command == "close":
            return
        try:
            for net, sd in weights.items():
                getattr(models, net).load_state_dict(sd)
            rollout.collect(buf, steps, explore=bool(arg))
            conn.send(("done", None))
        except Exception:  # noqa: BLE001
            conn.send(("error", traceback.format_exc()))


class LeanCollector:
    """One process of ``envs_per_worker`` robots per seed in ``seeds``; iterating yields one
    :class:`RolloutBatch` of ``frames_per_batch`` steps per iteration."""

    takes_models = True     # update_policy_weights_ takes the Models (srbm.rl.collector.sync_weights)

    def __init__(self, env_factory: Callable[..., Any], models, frames_per_batch: int, seeds: list[int], *,
                 envs_per_worker: int, explore: bool = True, step_critic: bool = True) -> None:
        workers = len(seeds)
        self.steps_critic = bool(step_critic) or not models.critic_core.recurrent
        self.envs_per_worker = int(envs_per_worker)
        self.robots = int(workers) * int(envs_per_worker)
        if int(frames_per_batch) % self.robots:
            raise ValueError(f"frames_per_batch {frames_per_batch} is not a multiple of the {self.robots} robots")
        self.steps = int(frames_per_batch) // self.robots
        self.explore = bool(explore)
        self.weights = shared_weights(models)
        ctx = mp.get_context("spawn")
        factory = cloudpickle.dumps(env_factory)   # as TorchRL's collectors send theirs (configs with dynamic classes)
        self.conns, self.procs, self.buffers = [], [], []
        try:
            for seed in seeds:
                parent, child = ctx.Pipe()
                proc = ctx.Process(target=_worker, daemon=True,
                                   args=(child, factory, int(envs_per_worker), int(seed), models,
                                         self.weights, self.steps, self.steps_critic))
                proc.start()
                child.close()
                self.conns.append(parent)
                self.procs.append(proc)
            self.buffers = [self._receive(conn, "ready") for conn in self.conns]
        except BaseException:
            self.shutdown()
            raise

    def _receive(self, conn, expected: str):
        try:
            message, payload = conn.recv()
        except EOFError:
            raise RuntimeError("a lean collector worker died (see its output above)") from None
        if message == "error":
            raise RuntimeError(f"lean collector worker failed:\n{payload}")
        if message != expected:
            raise RuntimeError(f"lean collector worker sent {message!r}, expected {expected!r}")
        return payload

    def update_policy_weights_(self, models) -> None:
        for net, sd in models.state_dict().items():
            for key, value in sd.items():
                self.weights[net][key].copy_(value)

    def set_initial_states(self, states: dict[str, torch.Tensor]) -> None:
        """The recurrent states (``"<net>_h"`` / ``"<net>_c"``, (robots, layers, hidden), the
        batch's robot order) that the next batch starts from, for the networks the workers do not
        step (see :func:`srbm.rl.collector.carry_states`)."""
        n = self.envs_per_worker
        for key, value in states.items():
            for w, buf in enumerate(self.buffers):
                buf[f"state/{key}"].copy_(value[w * n:(w + 1) * n])

    def __iter__(self):
        while True:
            for conn in self.conns:
                conn.send(("collect", self.explore))
            for conn in self.conns:
                self._receive(conn, "done")
            yield join(self.buffers)

    def shutdown(self) -> None:
        for conn in self.conns:
            try:
                conn.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for proc in self.procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
                proc.join(timeout=5)
        for conn in self.conns:
            conn.close()
        self.conns, self.procs = [], []


def join(buffers: list[dict[str, torch.Tensor]]) -> RolloutBatch:
    """The workers' buffers as one batch (a copy: the next collection reuses the buffers)."""
    names = buffers[0].keys()
    flat = {name: torch.cat([b[name] for b in buffers]) for name in names}
    robots, steps = flat["observation"].shape[:2]
    data = TensorDict({}, batch_size=[robots, steps])
    initial = {}
    for name, value in flat.items():
        if name.startswith("state/"):
            initial[name[len("state/"):]] = value
        else:
            data.set(tuple(name.split("/")), value)
    return RolloutBatch(data=data, initial_state=initial)
