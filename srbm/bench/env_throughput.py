"""Policy steps per second of the Cassie environment vs the raw ``mj_step`` loop, on the
paper's simulation setting and on the fast one (``conf/env/sim/{paper,fast}.yaml``).

    python -m srbm.bench.env_throughput [--num-envs 32] [--steps 100] [--repeats 3] [--workers 2]
                                        [--fast-solver Newton --fast-timestep 0.001 ...] [--json F]

Scenario (identical physics on both sides of a setting): ``num_envs`` robots in one process,
the nominal standing start (no initial velocity or noise, no randomization), zero actions (the
PD servos hold the nominal set-points; the robot slowly slumps) and no terminations but
``diverged``, so that no episode ends within ``--steps`` (< 250) and both sides integrate the
very same trajectories.

* raw: the same ``MjModel``/``MjData`` objects (restored to the post-reset state), one
  ``mj_step(model, data, nstep=substeps)`` per robot and policy step with the same controls:
  physics only.
* env: ``env.step_and_maybe_reset`` (what a TorchRL collector calls) with a zero-action policy,
  i.e. physics + observation + rewards + terminations + TensorDict/TorchRL overhead.

Every (setting, side) is timed ``--repeats`` times, interleaved, and the best of each is
reported, as policy steps per second of this process's CPU time (robust to other jobs sharing
the cores; the wall-clock rates are in the JSON as ``*_per_wall_s``); ``fast_over_paper`` is the ratio of the env's policy steps/s on the two settings
(the goal of issue 9: >= 2.5), ``fast_over_paper_raw`` the same for the raw loop. With
``--workers N > 0`` the paper-setting env also runs in a ``ParallelEnv`` of N processes (each
with ``num_envs`` robots). One torch thread per process.
"""

from __future__ import annotations

import argparse
import functools
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

from srbm.bench.synthetic_reference import SyntheticProvider
from srbm.io import atomic_write_json
from srbm.robot_model import DEFAULT_ROBOT

CONF = Path(__file__).resolve().parents[2] / "conf"
BENCH_OVERRIDES = {
    "init": {"mode": "standing", "random_phase": False,   # the synthetic reference has no full-body states "velocity_fraction": 0.0, "velocity_noise": 0.0,
             "angular_velocity_noise": 0.0, "tilt_noise": 0.0, "yaw_noise": 0.0, "joint_noise": 0.0},
    "command": {"speed": 1.0},
}
# no terminations but a diverged simulation: the robots slump the same way on both sides
BENCH_TERMINATION = {"name": "bench", "terms": {"diverged": {"func": "diverged"}}}
SETTINGS = ("paper", "fast")


def sim_setting(name: str, **overrides) -> dict:
    """``env/sim=<name>`` as the CLI composes it, with ``overrides`` (keys of env.sim whose value
    is not None)."""
    from omegaconf import OmegaConf

    from srbm.config import compose

    cfg = OmegaConf.to_container(compose([f"+env={DEFAULT_ROBOT}", f"env/sim={name}"], config_name=None).env.sim)
    cfg.update({k: v for k, v in overrides.items() if v is not None})
    return cfg


def _configs(reward: str, sim: dict):
    """The env and reward groups as the CLI composes them (schemas included), the bench's
    overrides and ``sim`` on top; no randomization."""
    from omegaconf import OmegaConf

    from srbm.config import compose

    cfg = compose([f"+env={DEFAULT_ROBOT}", f"+reward={reward}"], config_name=None)
    env_cfg = OmegaConf.merge(cfg.env, BENCH_OVERRIDES, {"sim": sim})
    return env_cfg, cfg.reward, OmegaConf.create({"name": "none", "terms": {}})


def make_bench_env(num_envs: int, mjcf: str | None, reward: str, sim: dict | None = None, seed: int = 0):
    torch.set_num_threads(1)
    from srbm.env import make_env

    env_cfg, reward_cfg, rand_cfg = _configs(reward, sim or sim_setting("paper"))
    return make_env(env_cfg, reward_cfg, rand_cfg, SyntheticProvider(), mjcf=mjcf, num_envs=num_envs, seed=seed,
                    termination_cfg=BENCH_TERMINATION)


def _clock() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def _since(start: tuple[float, float]) -> tuple[float, float]:
    """(wall, CPU) seconds since ``start``."""
    wall, cpu = _clock()
    return wall - start[0], cpu - start[1]


def _time_env(env, steps: int) -> tuple[float, float]:
    td = env.reset()
    zeros = torch.zeros(env.action_spec.shape)
    td["action"] = zeros
    start = _clock()
    for _ in range(steps):
        _, td = env.step_and_maybe_reset(td)
        td["action"] = zeros
    return _since(start)


def _time_raw(env, steps: int) -> float:
    env.reset()
    sim = env.sim
    ctrl = sim.ctrl_for(np.tile(sim.nominal_motor, (sim.num, 1)))
    pairs = list(zip(sim.models, sim.datas, [int(s) for s in sim.substeps], ctrl))
    start = _clock()
    for _ in range(steps):
        for m, d, nstep, c in pairs:
            d.ctrl[:] = c
            mujoco.mj_step(m, d, nstep=nstep)
    return _since(start)


def _check_no_episode_ends(env, steps: int) -> bool:
    td = env.reset()
    for _ in range(steps):
        td["action"] = torch.zeros(env.action_spec.shape)
        td = env.step(td)
        if bool(td["next", "done"].any()):
            return True
        td = td["next"]
    return False


def compare_settings(num_envs: int, steps: int, repeats: int, mjcf: str | None, reward: str,
                     sims: dict[str, dict]) -> dict:
    """Raw and env policy steps/s of each simulation setting in ``sims``, timed interleaved."""
    envs = {name: make_bench_env(num_envs, mjcf, reward, sim) for name, sim in sims.items()}
    times = {name: {"raw": [], "env": []} for name in envs}
    for env in envs.values():
        _time_env(env, 5)   # warm-up
    for _ in range(repeats):
        for name, env in envs.items():
            times[name]["raw"].append(_time_raw(env, steps))
            times[name]["env"].append(_time_env(env, steps))
    n = num_envs * steps
    out = {}
    for name, env in envs.items():
        t = times[name]
        # rates from the process's CPU time (robust to other jobs on the cores), best of the repeats
        raw_rate, env_rate = n / min(c for _, c in t["raw"]), n / min(c for _, c in t["env"])
        opt = env.sim.base.opt
        out[name] = {"sim": sims[name], "num_envs": num_envs, "policy_steps": n,
                     "substeps": int(env.sim.base_substeps), "timestep": float(opt.timestep),
                     "raw_policy_steps_per_s": raw_rate, "env_policy_steps_per_s": env_rate,
                     "ratio": env_rate / raw_rate,
                     "raw_policy_steps_per_wall_s": n / min(w for w, _ in t["raw"]),
                     "env_policy_steps_per_wall_s": n / min(w for w, _ in t["env"]),
                     "episode_ended_during_timing": _check_no_episode_ends(env, steps),
                     "raw_times_s": times[name]["raw"], "env_times_s": times[name]["env"]}
        env.close()
    return out


def parallel(workers: int, num_envs: int, steps: int, mjcf: str | None, reward: str, sim: dict) -> dict:
    from torchrl.envs import ParallelEnv

    factory = functools.partial(make_bench_env, num_envs, mjcf, reward, sim)
    penv = ParallelEnv(workers, factory)
    try:
        _time_env(penv, 5)
        elapsed, _ = _time_env(penv, steps)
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
                        help="the model file (default: the robot's environment variable, else ../shared beside "
                             "the repository when present, else Menagerie)")
    parser.add_argument("--reward", default="reference")
    for key, kind in (("solver", str), ("iterations", int), ("ls-iterations", int), ("timestep", float)):
        parser.add_argument(f"--fast-{key}", type=kind, default=None,
                            help=f"override the fast setting's env.sim.{key.replace('-', '_')}")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    if not 0 < args.steps < 250:
        parser.error("--steps must be in 1..249 (no episode may end while timing)")
    torch.set_num_threads(1)
    sims = {"paper": sim_setting("paper"),
            "fast": sim_setting("fast", solver=args.fast_solver, iterations=args.fast_iterations,
                                ls_iterations=args.fast_ls_iterations, timestep=args.fast_timestep)}
    settings = compare_settings(args.num_envs, args.steps, args.repeats, args.mjcf, args.reward, sims)
    paper, fast = settings["paper"], settings["fast"]
    result = {"settings": settings, "single": paper,
              "fast_over_paper": fast["env_policy_steps_per_s"] / paper["env_policy_steps_per_s"],
              "fast_over_paper_raw": fast["raw_policy_steps_per_s"] / paper["raw_policy_steps_per_s"]}
    print(f"one process, {args.num_envs} robots, policy steps/s:")
    print(f"  {'setting':<8} {'solver':>7} {'iter':>5} {'dt ms':>6} {'substeps':>8} {'raw':>9} {'env':>9} {'env/raw':>8}")
    for name, s in settings.items():
        sim = s["sim"]
        print(f"  {name:<8} {sim['solver']:>7} {sim['iterations']:>5} {1e3 * s['timestep']:>6.2f} {s['substeps']:>8} "
              f"{s['raw_policy_steps_per_s']:>9.1f} {s['env_policy_steps_per_s']:>9.1f} {s['ratio']:>8.3f}")
        if s["episode_ended_during_timing"]:
            print(f"  WARNING: an episode ended during the {name} check run; the scenarios may differ")
    print(f"  fast / paper: env {result['fast_over_paper']:.2f}x, raw {result['fast_over_paper_raw']:.2f}x")
    if args.workers > 0:
        p = parallel(args.workers, args.num_envs, args.steps, args.mjcf, args.reward, sims["paper"])
        result["parallel"] = p
        print(f"ParallelEnv (paper setting), {p['workers']} workers x {p['num_envs_per_worker']} robots: "
              f"{p['env_policy_steps_per_s']:8.1f} policy steps/s")
    if args.json:
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    main()
