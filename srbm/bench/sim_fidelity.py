"""What the fast simulation setting changes: the same actions from the same state on both.

    python -m srbm.bench.sim_fidelity [--seeds 5] [--duration 1.0] [--noise 0.15] [--json F]

For each seed, two single-robot environments, one on the paper's setting
(``conf/env/sim/paper.yaml``) and one on the fast one (``fast.yaml``), start from the same
state (the env's reset with that seed: a reference start at 1 m/s with the default initial
noise, no dynamics randomization; checked equal) and receive the same action sequence (PD
set-point offsets uniform in +-``noise`` rad around the nominal pose at 40 Hz, drawn from the
seed). Only a diverged simulation ends an episode. Reported: the distance between the two
robots' CoMs and the angle between their pelvis orientations after ``duration`` seconds (and
at half of it), per seed and their mean and max. Identical settings give exactly 0. As a
yardstick, ``--yardstick`` also compares the paper's setting with a finer one (PGS at 0.25 ms):
how far the paper's own discretisation is from converged.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from srbm.bench.env_throughput import BENCH_TERMINATION, sim_setting
from srbm import rotations as quat
from srbm.bench.synthetic_reference import SyntheticProvider
from srbm.io import atomic_write_json
from srbm.robot_model import DEFAULT_ROBOT



def _env(sim: dict, seed: int, mjcf, speed: float):
    from omegaconf import OmegaConf

    from srbm.env import make_env

    from srbm.config import compose

    cfg = compose([f"+env={DEFAULT_ROBOT}", "+reward=reference"], config_name=None)   # as the CLI composes them
    env_cfg = OmegaConf.merge(cfg.env, {"sim": sim, "command": {"speed": float(speed)},
                                        "init": {"mode": "standing"}})   # the synthetic reference starts standing
    return make_env(env_cfg, cfg.reward, OmegaConf.create({"name": "none", "terms": {}}),
                    SyntheticProvider(), mjcf=mjcf, num_envs=1, seed=seed, termination_cfg=BENCH_TERMINATION)


def _trace(env, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    td = env.reset()
    com, q = [], []
    diverged = False
    for a in actions:
        td["action"] = torch.as_tensor(a[None], dtype=torch.float32)
        td = env.step(td)
        s = env.last_state
        com.append(s.com[0].copy())
        q.append(s.pelvis_quat[0].copy())
        diverged |= bool(td["next", "diverged"].any())
        td = td["next"]
    return np.asarray(com), np.asarray(q), diverged


def fidelity(fast: dict, paper: dict, seeds=range(5), duration: float = 1.0, noise: float = 0.15,
             mjcf=None, speed: float = 1.0) -> dict:
    """CoM (m) and pelvis-orientation (deg) divergence of ``fast`` from ``paper`` (see the module
    docstring)."""
    rows = []
    for seed in seeds:
        envs = [_env(sim, int(seed), mjcf, speed) for sim in (paper, fast)]
        for env in envs:
            env.reset()
        start = [e.sim.datas[0].qpos.copy() for e in envs]
        if not np.array_equal(start[0], start[1]):
            raise RuntimeError("the two settings start from different states")
        policy_hz = 1.0 / (envs[0].sim.base_substeps * envs[0].dt_sim)
        steps = int(round(duration * policy_hz))
        rng = np.random.default_rng(int(seed))
        actions = rng.uniform(-noise, noise, (steps, envs[0].num_motors)) / envs[0].action_scale
        (c0, q0, d0), (c1, q1, d1) = (_trace(e, actions) for e in envs)
        half = steps // 2 - 1
        rows.append({"seed": int(seed), "steps": steps, "diverged": bool(d0 or d1),
                     "com_m": float(np.linalg.norm(c1[-1] - c0[-1])),
                     "orientation_deg": float(np.degrees(quat.angle(q1[-1], q0[-1]))),
                     "com_half_m": float(np.linalg.norm(c1[half] - c0[half])),
                     "orientation_half_deg": float(np.degrees(quat.angle(q1[half], q0[half]))),
                     "pelvis_height_end_m": [float(c0[-1, 2]), float(c1[-1, 2])]})
        for env in envs:
            env.close()
    out = {"paper": paper, "fast": fast, "duration_s": duration, "noise_rad": noise, "seeds": rows}
    for key in ("com_m", "orientation_deg", "com_half_m", "orientation_half_deg"):
        values = [r[key] for r in rows]
        out[f"mean_{key}"] = float(np.mean(values))
        out[f"max_{key}"] = float(np.max(values))
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--duration", type=float, default=1.0, help="seconds")
    parser.add_argument("--noise", type=float, default=0.15, help="rad, uniform set-point offsets")
    parser.add_argument("--mjcf", default=None)
    for key, kind in (("solver", str), ("iterations", int), ("ls-iterations", int), ("timestep", float)):
        parser.add_argument(f"--fast-{key}", type=kind, default=None)
    parser.add_argument("--yardstick", action="store_true", help="also: paper vs PGS at 0.25 ms")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    fast = sim_setting("fast", solver=args.fast_solver, iterations=args.fast_iterations,
                       ls_iterations=args.fast_ls_iterations, timestep=args.fast_timestep)
    out = fidelity(fast, sim_setting("paper"), range(args.seeds), args.duration, args.noise, args.mjcf)
    if args.yardstick:
        fine = sim_setting("paper", timestep=0.00025)
        out["yardstick"] = fidelity(fine, sim_setting("paper"), range(args.seeds), args.duration, args.noise,
                                    args.mjcf)
    print(f"fast {fast['solver']} {fast['iterations']} it {1e3 * fast['timestep']:g} ms vs paper PGS 50 it 0.5 ms, "
          f"same state and actions, {args.seeds} seeds:")
    _report(out, args.duration)
    if args.yardstick:
        print("yardstick: PGS 0.25 ms vs paper PGS 0.5 ms, the same runs:")
        _report(out["yardstick"], args.duration)
    if args.json:
        atomic_write_json(args.json, out)
    return out


def _report(out: dict, duration: float) -> None:
    for r in out["seeds"]:
        print(f"  seed {r['seed']}: after {duration:g} s CoM {1e3 * r['com_m']:7.2f} mm, pelvis "
              f"{r['orientation_deg']:6.3f} deg (at half: {1e3 * r['com_half_m']:.2f} mm, "
              f"{r['orientation_half_deg']:.3f} deg){'  DIVERGED' if r['diverged'] else ''}")
    print(f"  mean {1e3 * out['mean_com_m']:.2f} mm / {out['mean_orientation_deg']:.3f} deg, "
          f"max {1e3 * out['max_com_m']:.2f} mm / {out['max_orientation_deg']:.3f} deg")


if __name__ == "__main__":
    main()
