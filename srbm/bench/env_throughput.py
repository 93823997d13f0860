"""Policy steps per second of the Cassie environment vs the raw ``mj_step`` loop.

    python -m srbm.bench.env_throughput [--num-envs 32] [--steps 100] [--repeats 3] [--workers 2]

Scenario (identical physics on both sides): ``num_envs`` robots in one process, the nominal
standing start (no initial velocity or noise, no randomization), zero actions (the PD servos
hold the nominal set-points; the robot slowly slumps) and terminations switched off, so that no
episode ends within ``--steps`` (< 250) and both sides integrate the very same trajectories.

* raw: the same ``MjModel``/``MjData`` objects (restored to the post-reset state), one
  ``mj_step(model, data, nstep=50)`` per robot and policy step with the same controls: physics
  only.
* env: ``env.step_and_maybe_reset`` (what a TorchRL collector calls) with a zero-action policy,
  i.e. physics + observation + rewards + terminations + TensorDict/TorchRL overhead.

The two are timed alternately ``--repeats`` times and the best of each is reported with their
ratio. With ``--workers N > 0`` the same env runs in a ``ParallelEnv`` of N processes (each with
``num_envs`` robots). One torch thread per process.
"""

from __future__ import annotations

import argparse
import functools
import os
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

from srbm.env.synthetic import SyntheticProvider
from srbm.io import atomic_write_json

BENCH_OVERRIDES = {
    "init": {"random_phase": False, "velocity_fraction": 0.0, "velocity_noise": 0.0,
             "angular_velocity_noise": 0.0, "tilt_noise": 0.0, "yaw_noise": 0.0, "joint_noise": 0.0},
    "command": {"speed": 1.0},
    # no terminations: the robots slump under the fixed set-points, the same way on both sides
    "termination": {"min_pelvis_height": -1.0e9, "max_tilt": 10.0, "fall_contact_bodies": []},
}


def _configs(reward: str):
    from omegaconf import OmegaConf

    conf = Path(__file__).resolve().parents[2] / "conf"
    env_cfg = OmegaConf.merge(_load(conf / "env/cassie.yaml"), BENCH_OVERRIDES)
    return env_cfg, _load(conf / f"reward/{reward}.yaml"), OmegaConf.create({"name": "none", "terms": {}})


def _load(path):
    from omegaconf import OmegaConf

    cfg = OmegaConf.load(path)
    cfg.pop("defaults", None)
    return cfg


def make_bench_env(num_envs: int, mjcf: str | None, reward: str, seed: int = 0):
    torch.set_num_threads(1)
    from srbm.env import make_env

    env_cfg, reward_cfg, rand_cfg = _configs(reward)
    return make_env(env_cfg, reward_cfg, rand_cfg, SyntheticProvider(), mjcf=mjcf, num_envs=num_envs, seed=seed)


def _time_env(env, steps: int) -> float:
    td = env.reset()
    zeros = torch.zeros(env.action_spec.shape)
    td["action"] = zeros
    start = time.perf_counter()
    for _ in range(steps):
        _, td = env.step_and_maybe_reset(td)
        td["action"] = zeros
    return time.perf_counter() - start


def _time_raw(env, steps: int) -> float:
    env.reset()
    sim = env.sim
    ctrl = sim.ctrl_for(np.tile(sim.nominal_motor, (sim.num, 1)))
    pairs = list(zip(sim.models, sim.datas, [int(s) for s in sim.substeps], ctrl))
    start = time.perf_counter()
    for _ in range(steps):
        for m, d, nstep, c in pairs:
            d.ctrl[:] = c
            mujoco.mj_step(m, d, nstep=nstep)
    return time.perf_counter() - start


def single_process(num_envs: int, steps: int, repeats: int, mjcf: str | None, reward: str) -> dict:
    env = make_bench_env(num_envs, mjcf, reward)
    _time_env(env, 5)   # warm-up
    raw, envt = [], []
    for _ in range(repeats):
        raw.append(_time_raw(env, steps))
        envt.append(_time_env(env, steps))
    n = num_envs * steps
    raw_rate, env_rate = n / min(raw), n / min(envt)
    # the scenario is meant to be identical on both sides: check that nothing fell
    td = env.reset()
    for _ in range(steps):
        td["action"] = torch.zeros(env.action_spec.shape)
        td = env.step(td)
        done = bool(td["next", "done"].any())
        if done:
            break
        td = td["next"]
    env.close()
    return {"num_envs": num_envs, "policy_steps": n, "substeps": int(env.sim.base_substeps),
            "raw_policy_steps_per_s": raw_rate, "env_policy_steps_per_s": env_rate,
            "ratio": env_rate / raw_rate, "episode_ended_during_timing": done,
            "raw_times_s": raw, "env_times_s": envt}


def parallel(workers: int, num_envs: int, steps: int, mjcf: str | None, reward: str) -> dict:
    from torchrl.envs import ParallelEnv

    factory = functools.partial(make_bench_env, num_envs, mjcf, reward)
    penv = ParallelEnv(workers, factory)
    try:
        _time_env(penv, 5)
        elapsed = _time_env(penv, steps)
    finally:
        penv.close()
        torch.set_num_threads(1)
    n = workers * num_envs * steps
    return {"workers": workers, "num_envs_per_worker": num_envs, "policy_steps": n,
            "env_policy_steps_per_s": n / elapsed}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=32, help="robots per process")
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=0, help="also time a ParallelEnv of N workers")
    parser.add_argument("--mjcf", default=None,
                        help="cassie.xml (default: SRBM_CASSIE_MJCF, else ../shared/models/cassie/cassie.xml "
                             "beside the repository when present, else Menagerie)")
    parser.add_argument("--reward", default="reference")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    if not 0 < args.steps < 250:
        parser.error("--steps must be in 1..249 (no episode may end while timing)")
    if args.mjcf is None and not os.environ.get("SRBM_CASSIE_MJCF"):
        beside = Path(__file__).resolve().parents[3] / "shared/models/cassie/cassie.xml"
        args.mjcf = str(beside) if beside.is_file() else None
    torch.set_num_threads(1)
    result = {"single": single_process(args.num_envs, args.steps, args.repeats, args.mjcf, args.reward)}
    s = result["single"]
    print(f"one process, {s['num_envs']} robots, {s['substeps']} substeps per policy step:")
    print(f"  raw mj_step loop : {s['raw_policy_steps_per_s']:8.1f} policy steps/s")
    print(f"  environment      : {s['env_policy_steps_per_s']:8.1f} policy steps/s")
    print(f"  ratio env / raw  : {s['ratio']:8.3f}")
    if s["episode_ended_during_timing"]:
        print("  WARNING: an episode ended during the check run; the scenarios may differ")
    if args.workers > 0:
        p = parallel(args.workers, args.num_envs, args.steps, args.mjcf, args.reward)
        result["parallel"] = p
        print(f"ParallelEnv, {p['workers']} workers x {p['num_envs_per_worker']} robots: "
              f"{p['env_policy_steps_per_s']:8.1f} policy steps/s")
    if args.json:
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    main()
