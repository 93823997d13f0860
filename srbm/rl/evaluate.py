"""Evaluation rollouts: a policy at one commanded speed, its tracking errors against the SRBM
reference, and a Rerun recording with the robot and its reference side by side.

:func:`rollout` runs one robot (``num_envs=1``) with the commanded speed fixed, the reference
starting at phase 0 (so that reference time = episode time), the policy's deterministic action
(the Gaussian's mean) and, unless ``randomize``, no dynamics randomization. It returns per
step the quantities the reward compares (:class:`~srbm.env.sim.StepState` and the reference at
the same time) plus the robot's body positions for drawing.

Tracking errors (:func:`tracking_errors`, means over the steps survived): CoM velocity per axis
``|v - v_ref|`` (m/s), forward speed ``|mean v_x - command|``, pelvis-vs-SRBM orientation angle
(deg), angular momentum about the CoM ``||L - L_ref||`` (body frames, N m s), feet relative to
the CoM ``|.|`` in x and y (m), CoM height (m); plus the final lateral drift ``|y|``, the steps
survived and why the episode ended.

Recording layout (:func:`record_rollout`, drawn by :mod:`srbm.viz.rerun_rollout`)::

    eval/robot/world/...      the robot: Cassie's meshes posed by its qpos, feet (coloured
                              while loaded), CoM trace
    eval/reference/...        the SRBM reference (:func:`srbm.viz.rerun_trajectory.log_trajectory`:
                              torso box, footsteps, GRF arrows and plots), drawn ``side_offset``
                              metres to the robot's left
    eval/plots/<q>/{robot,reference}   forward speed, CoM height, lateral position; orientation
                              error and reward
"""

from __future__ import annotations

import uuid
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import OmegaConf
from torchrl.envs import ExplorationType, set_exploration_type
from torchrl.envs.utils import step_mdp

from srbm import rotations as quat
from srbm.rl.models import Models

LEG_CHAIN = ("hip-pitch", "knee", "shin", "tarsus", "foot")
ROBOT_COLOR = (70, 90, 120)
PELVIS_HALF_SIZES = (0.1, 0.12, 0.07)


def eval_env_configs(env_cfg, randomization_cfg, speed: float, randomize: bool):
    """Copies of the env / randomization configs for an evaluation at ``speed``."""
    env = OmegaConf.create(OmegaConf.to_container(env_cfg, resolve=True))
    env.command.speed = float(speed)
    env.init.random_phase = False
    rand = (OmegaConf.create(OmegaConf.to_container(randomization_cfg, resolve=True)) if randomize
            else OmegaConf.create({"name": "none", "terms": {}}))
    return env, rand


def rollout(models: Models, env_factory, speed: float, steps: int, seed: int = 0) -> dict[str, Any]:
    """One deterministic episode at ``speed`` (see the module docstring); ``env_factory`` is a
    ``(num_envs=, seed=, seed_torch=) -> env`` over the evaluation configs."""
    env = env_factory(num_envs=1, seed=seed, seed_torch=False)
    try:
        base = env.base_env
        model = base.sim.models[0]
        names = [model.body(i).name for i in range(model.nbody)]
        chains = _leg_chains(names)
        rec: dict[str, list] = {k: [] for k in (
            "t", "com", "com_vel", "pelvis_pos", "pelvis_quat", "angmom_body", "foot_pos", "foot_force",
            "reward", "ref_p", "ref_q", "ref_v", "ref_w", "ref_L", "ref_foot_pos", "ref_foot_force",
            "ref_contact", "ref_mode", "bodies", "qpos")}
        td = env.reset()
        reason = 0
        survived = 0
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            _append(rec, base, 0.0, 0.0)
            for k in range(int(steps)):
                td = models.collect_policy(td)
                td = env.step(td)
                survived = k + 1
                _append(rec, base, float(base.episode_time[0]), float(td["next", "reward"].reshape(-1)[0]))
                if bool(td["next", "done"].reshape(-1)[0]):
                    reason = int(td["next", "termination_reason"].reshape(-1)[0])
                    break
                td = step_mdp(td)
        out = {k: np.asarray(v) for k, v in rec.items()}
        out.update(speed=float(speed), steps=survived, requested_steps=int(steps),
                   terminated=reason > 0, termination_reason=_reason_name(reason),
                   reference=base.references()[0], chains=chains, model=model)
        return out
    finally:
        env.close()


def _append(rec, base, t: float, reward: float) -> None:
    s = base.last_state
    ref = s.ref
    rec["t"].append(t)
    rec["com"].append(s.com[0])
    rec["com_vel"].append(s.com_vel[0])
    rec["pelvis_pos"].append(s.pelvis_pos[0])
    rec["pelvis_quat"].append(s.pelvis_quat[0])
    rec["angmom_body"].append(s.pelvis_rot[0].T @ s.angmom[0])
    rec["foot_pos"].append(s.foot_pos[0])
    rec["foot_force"].append(s.foot_force[0])
    rec["reward"].append(reward)
    rec["ref_p"].append(ref["p"][0])
    rec["ref_q"].append(ref["q"][0])
    rec["ref_v"].append(ref["v"][0])
    rec["ref_w"].append(ref["w"][0])
    rec["ref_L"].append(ref["angular_momentum"][0])
    rec["ref_foot_pos"].append(ref["foot_pos"][0])
    rec["ref_foot_force"].append(ref["foot_force"][0])
    rec["ref_contact"].append(ref["contact"][0])
    rec["ref_mode"].append(ref["mode_index"][0])
    rec["bodies"].append(base.sim.datas[0].xpos.copy())
    rec["qpos"].append(base.sim.datas[0].qpos.copy())


def _leg_chains(names: list[str]) -> list[list[int]]:
    index = {n: i for i, n in enumerate(names)}
    pelvis = index.get("cassie-pelvis", 1)
    chains = []
    for side in ("left", "right"):
        chain = [pelvis] + [index[f"{side}-{b}"] for b in LEG_CHAIN if f"{side}-{b}" in index]
        if len(chain) > 1:
            chains.append(chain)
    return chains


def _reason_name(code: int) -> str:
    from srbm.env.cassie_env import TERMINATION_REASONS

    return TERMINATION_REASONS[code] if 0 <= code < len(TERMINATION_REASONS) else str(code)


def tracking_errors(r: dict[str, Any]) -> dict[str, float]:
    """Mean tracking errors of a :func:`rollout` over its steps after the initial state."""
    sl = slice(1, None) if len(r["t"]) > 1 else slice(None)
    v, vr = r["com_vel"][sl], r["ref_v"][sl]
    rel = r["foot_pos"][sl] - r["com"][sl, None, :]
    rel_ref = r["ref_foot_pos"][sl] - r["ref_p"][sl, None, :]
    return {
        "speed": r["speed"],
        "steps": int(r["steps"]),
        "survived_fraction": r["steps"] / max(r["requested_steps"], 1),
        "terminated": bool(r["terminated"]),
        "termination_reason": r["termination_reason"],
        "mean_forward_speed": float(v[:, 0].mean()),
        "speed_error": float(abs(v[:, 0].mean() - r["speed"])),
        "vx_error": float(np.abs(v[:, 0] - vr[:, 0]).mean()),
        "vy_error": float(np.abs(v[:, 1] - vr[:, 1]).mean()),
        "vz_error": float(np.abs(v[:, 2] - vr[:, 2]).mean()),
        "orientation_error_deg": float(np.degrees(quat.angle(r["pelvis_quat"][sl], r["ref_q"][sl])).mean()),
        "angular_momentum_error": float(np.linalg.norm(r["angmom_body"][sl] - r["ref_L"][sl], axis=-1).mean()),
        "foot_x_error": float(np.abs(rel[..., 0] - rel_ref[..., 0]).mean()),
        "foot_y_error": float(np.abs(rel[..., 1] - rel_ref[..., 1]).mean()),
        "com_height_error": float(np.abs(r["com"][sl, 2] - r["ref_p"][sl, 2]).mean()),
        "final_lateral_drift": float(abs(r["com"][-1, 1])),
        "mean_reward": float(r["reward"][sl].mean()),
        "return": float(r["reward"][sl].sum()),
    }


# ---------------------------------------------------------------------- recording
def reference_trajectory(r: dict[str, Any], offset_y: float, rate_hz: float = 200.0):
    """The reference over the rollout's duration as a :class:`~srbm.Trajectory` (shifted by
    ``offset_y``), sampled at ``rate_hz``; mode indices count up through the loops."""
    from srbm.trajectory import Trajectory

    ref = r["reference"]
    duration = max(float(r["t"][-1]), 1.0 / rate_hz)
    t = np.linspace(0.0, duration, max(int(round(duration * rate_hz)) + 1, 2))
    s = ref.at(t)
    mode = np.asarray(s["mode_index"], int)
    running = np.concatenate([[0], np.cumsum(mode[1:] != mode[:-1])])
    names = list(getattr(ref.traj, "modes", []) or [])
    modes = [names[m] if m < len(names) else f"mode {m}" for m in mode[np.r_[0, np.flatnonzero(np.diff(running)) + 1]]]
    shift = np.array([0.0, offset_y, 0.0])
    return Trajectory(t=t, p=s["p"] + shift, q=s["q"], v=s["v"], w=s["w"], contact=np.asarray(s["contact"], bool),
                      foot_pos=s["foot_pos"] + shift, foot_force=s["foot_force"], mode_index=running,
                      modes=modes, mass=float(ref.mass), inertia=np.asarray(ref.inertia),
                      meta={"speed": r["speed"], "reference": True})


def log_rollout(rec, r: dict[str, Any], side_offset: float = 1.0, entity: str = "eval") -> None:
    """Log a :func:`rollout` into the recording ``rec`` (layout in the module docstring)."""
    from srbm.viz.rerun_rollout import log_rollout as draw

    draw(rec, r.get("model"), _robot_rollout(r), entity, side_offset)


def _robot_rollout(r: dict[str, Any]):
    """A :func:`rollout` as :class:`srbm.viz.rerun_rollout.RobotRollout`, with its plots."""
    from srbm.viz.rerun_rollout import RobotRollout, reference_over

    series = {
        "forward_speed": {"robot": r["com_vel"][:, 0], "reference": r["ref_v"][:, 0]},
        "com_height": {"robot": r["com"][:, 2], "reference": r["ref_p"][:, 2]},
        "lateral_position": {"robot": r["com"][:, 1], "reference": r["ref_p"][:, 1]},
        "orientation_error_deg": {"error": np.degrees(quat.angle(r["pelvis_quat"], r["ref_q"]))},
        "reward": {"reward": r["reward"]},
    }
    return RobotRollout(t=r["t"], qpos=r["qpos"], com=r["com"], foot_pos=r["foot_pos"],
                        foot_force=r["foot_force"], reference=reference_over(r["reference"], r["t"][-1]),
                        series=series)


EVAL_PLOT_TITLES = {"forward_speed": "forward speed [m/s]", "com_height": "CoM height [m]",
                    "lateral_position": "lateral CoM position [m]",
                    "orientation_error_deg": "pelvis vs SRBM orientation [deg]", "reward": "reward"}


def rollout_blueprint(entity: str = "eval", r: dict[str, Any] | None = None, side_offset: float = 1.0):
    """3-D view (the camera follows the pelvis, from behind-right) beside the plots."""
    from srbm.viz.rerun_rollout import rollout_blueprint as layout
    from srbm.viz.rerun_robot import robot_scene

    roll = _robot_rollout(r) if r is not None else None
    robot = robot_scene(r.get("model")) if r is not None else None
    return layout(roll, entity, side_offset, EVAL_PLOT_TITLES, robot=robot)


def record_rollout(r: dict[str, Any], path: str | Path, side_offset: float = 1.0, title: str | None = None) -> Path:
    """Write one rollout to a new ``.rrd`` (temp file, then renamed into place)."""
    from srbm.viz.rerun_rollout import record_rollout as record

    return record(path, r.get("model"), _robot_rollout(r), "eval", side_offset, EVAL_PLOT_TITLES,
                  recording_id=f"eval-{uuid.uuid4()}", title=title)


def evaluate(models: Models, make_factory, speeds, steps: int, out_dir: Path | None, side_offset: float,
             record: bool, seed: int = 0, tag: str = "", episodes: int = 0,
             make_episode_factory=None) -> list[dict[str, Any]]:
    """Roll out at each speed; errors per speed, and a recording per speed under ``out_dir``.
    ``make_factory(speed)`` gives the env factory for that speed. With ``episodes`` > 0 and
    ``make_episode_factory(speed)``, each speed's result is that many randomized episodes'
    statistics (:func:`srbm.rl.eval_episodes.evaluate_episodes`) with the recorded rollout's
    :func:`tracking_errors` under ``"rollout"``; else it is the rollout's errors."""
    from srbm.rl.eval_episodes import evaluate_episodes

    results = []
    for speed in speeds:
        r = rollout(models, make_factory(float(speed)), float(speed), steps, seed=seed)
        errors = tracking_errors(r)
        if record and out_dir is not None:
            name = f"{tag}speed_{float(speed):.2f}.rrd"
            errors["recording"] = str(record_rollout(r, Path(out_dir) / name, side_offset,
                                                     title=f"eval {tag}{float(speed):.2f} m/s"))
        if int(episodes) > 0 and make_episode_factory is not None:
            result = evaluate_episodes(models, make_episode_factory(float(speed)), float(speed), int(episodes),
                                       steps, seed=seed)
            result["recording"] = errors.pop("recording", None)
            result["rollout"] = errors
            errors = result
        results.append(errors)
    return results



def policy_env_config(env_cfg, state: dict[str, Any]):
    """``env_cfg`` with the policy's action interface (``env.pd``: gains, action scale and centre)
    taken from its checkpoint: a policy's actions mean what they meant in training."""
    saved = ((state.get("config") or {}).get("env") or {}).get("pd")
    env = OmegaConf.create(OmegaConf.to_container(env_cfg, resolve=True))
    if saved:
        env.pd = OmegaConf.merge(env.pd, saved)
    return env


def evaluate_checkpoint(cfg, out_dir: Path, provider) -> dict[str, Any]:
    """``task=eval``: the checkpoint's policy at ``speed`` (else ``train.eval.speeds``); the
    networks and the reward come from the checkpoint, the environment from ``cfg.env``."""
    from srbm.io import atomic_write_json
    from srbm.rl.collector import env_factory
    from srbm.rl.models import make_models
    from srbm.rl.checkpoint import load_checkpoint, resolve_checkpoint
    from srbm.errors import ConfigError

    path = resolve_checkpoint(cfg.checkpoint)
    state = load_checkpoint(path)
    ecfg = cfg.train.eval
    speeds = [float(cfg.speed)] if cfg.get("speed") is not None else [float(s) for s in ecfg.speeds]
    lo, hi = provider.speed_range
    bad = [s for s in speeds if not lo - 1e-9 <= s <= hi + 1e-9]
    if bad:
        raise ConfigError(f"speed {bad[0]} is outside the reference library's range [{lo}, {hi}] m/s")
    mjcf = cfg.robot.get("mjcf") if cfg.get("robot") is not None else None
    model_cfg = state["model_config"]
    reward_cfg = OmegaConf.create(state["reward"])

    termination_cfg = cfg.get("termination")
    env_base = policy_env_config(cfg.env, state)

    def make_factory(speed: float):
        env_cfg, rand_cfg = eval_env_configs(env_base, cfg.randomization, speed, bool(ecfg.randomize))
        return env_factory(env_cfg, reward_cfg, rand_cfg, provider, mjcf, model_cfg, termination_cfg=termination_cfg)

    def make_episode_factory(speed: float):
        from srbm.rl.eval_episodes import episode_env_configs

        return env_factory(episode_env_configs(env_base, speed), reward_cfg, cfg.randomization, provider, mjcf,
                           model_cfg, termination_cfg=termination_cfg)

    probe = make_factory(speeds[0])(num_envs=1, seed=0, seed_torch=False)
    try:
        models = make_models(model_cfg, int(probe.observation_spec["observation"].shape[-1]),
                             probe.action_spec_unbatched)
    finally:
        probe.close()
    models.load_state_dict(state["models"])
    results = evaluate(models, make_factory, speeds, int(ecfg.steps), Path(out_dir), float(ecfg.side_offset),
                       bool(ecfg.record), seed=int(cfg.seed), episodes=int(ecfg.get("episodes", 0)),
                       make_episode_factory=make_episode_factory)
    summary = {"task": "eval", "checkpoint": str(path), "iteration": int(state["iteration"]),
               "env_steps": int(state["env_steps"]), "reward": state["reward"].get("name"),
               "sim": OmegaConf.to_container(cfg.env.sim, resolve=True) if "sim" in cfg.env else None,
               "randomization": cfg.randomization.get("name"), "results": results}
    atomic_write_json(Path(out_dir) / "summary.json", summary)
    return summary


EPISODE_COLUMNS = (("speed", "speed", "{:.2f}"), ("episodes", "episodes", "{:d}"),
                   ("mean len", "mean_episode_length", "{:.1f}"), ("survived", "survived_fraction", "{:.2f}"),
                   ("|v̄x-cmd|", "speed_error", "{:.3f}"), ("|v_x err|", "vx_error", "{:.3f}"),
                   ("orient deg", "orientation_error_deg", "{:.1f}"), ("foot x", "foot_x_error", "{:.3f}"),
                   ("foot y", "foot_y_error", "{:.3f}"))


def format_results(results: list[dict[str, Any]]) -> str:
    """A small table of :func:`tracking_errors` per speed (of the episode statistics and their
    termination reasons where the results have them)."""
    if results and "episodes" in results[0]:
        lines = ["  ".join(f"{c[0]:>10}" for c in EPISODE_COLUMNS) + "  ends"]
        for r in results:
            ends = ", ".join(f"{k} {v}" for k, v in sorted(r["termination_reasons"].items()))
            lines.append("  ".join(f"{c[2].format(r[c[1]]):>10}" for c in EPISODE_COLUMNS) + f"  {ends}")
        return "\n".join(lines)
    cols = (("speed", "speed", "{:.2f}"), ("steps", "steps", "{:d}"), ("end", "termination_reason", "{}"),
            ("v_x mean", "mean_forward_speed", "{:.2f}"), ("|v_x err|", "vx_error", "{:.3f}"),
            ("|v_y err|", "vy_error", "{:.3f}"), ("|v_z err|", "vz_error", "{:.3f}"),
            ("orient deg", "orientation_error_deg", "{:.1f}"), ("|L err|", "angular_momentum_error", "{:.2f}"),
            ("foot x", "foot_x_error", "{:.3f}"), ("foot y", "foot_y_error", "{:.3f}"),
            ("height", "com_height_error", "{:.3f}"))
    header = "  ".join(f"{c[0]:>10}" for c in cols)
    lines = [header]
    for r in results:
        lines.append("  ".join(f"{c[2].format(r[c[1]]):>10}" for c in cols))
    return "\n".join(lines)
