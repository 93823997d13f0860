"""Evaluation rollouts: a policy at one commanded speed, its tracking errors against the SRBM
reference, and a Rerun recording with the robot and its reference side by side.

:func:`rollout` runs one robot (``num_envs=1``) with the commanded speed fixed, the reference
starting at phase 0 (so that reference time = episode time), the policy's deterministic action
(the Gaussian's mean) and, unless ``randomize``, no dynamics randomization, through the one
episode loop (:func:`srbm.env.rollout.run_episode`, also ``task=rollout``'s). It returns per
step the quantities the reward compares (:class:`~srbm.env.sim.StepState` and the reference at
the same time) plus the robot's body positions for drawing.

Tracking errors (:func:`tracking_errors`, means over the steps survived): CoM velocity per axis
``|v - v_ref|`` (m/s), forward speed ``|mean v_x - command|``, pelvis-vs-SRBM orientation angle
(deg), angular momentum about the CoM ``||L - L_ref||`` (body frames, N m s), feet relative to
the CoM ``|.|`` in x and y (m), CoM height (m); plus the final lateral drift ``|y|``, the steps
survived and why the episode ended.

Recording layout (:func:`srbm.viz.rollout_recordings.record_eval_rollout`, drawn by
:mod:`srbm.viz.rerun_rollout`)::

    eval/robot/world/...      the robot: Cassie's meshes posed by its qpos, feet (coloured
                              while loaded), CoM trace
    eval/reference/...        the SRBM reference (:func:`srbm.viz.rerun_trajectory.log_trajectory`:
                              torso box, footsteps, GRF arrows and plots), drawn ``side_offset``
                              metres to the robot's left
    eval/plots/<q>/{robot,reference}   forward speed, CoM height, lateral position; orientation
                              error and reward
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torchrl.envs import ExplorationType, set_exploration_type

from srbm import rotations as quat
from srbm.env.rollout import run_episode
from srbm.env.schedule import last_command_time, schedule_terms, with_schedule
from srbm.rl.models import Models

FRAME_KEYS = ("t", "com", "com_vel", "pelvis_pos", "pelvis_quat", "angmom_body", "foot_pos", "foot_force",
              "reward", "ref_p", "ref_q", "ref_v", "ref_w", "ref_L", "ref_foot_pos", "ref_foot_force",
              "ref_contact", "ref_mode", "bodies", "qpos", "push_force", "speed_goal")
NO_RANDOMIZATION = {"name": "none", "terms": {}}


def eval_env_configs(env_cfg: dict, randomization_cfg: dict | None, speed: float, randomize: bool):
    """Copies of the (plain) env / randomization configs for an evaluation rollout at ``speed``:
    the speed fixed, the reference from phase 0, no randomization unless ``randomize``."""
    env = copy.deepcopy(dict(env_cfg))
    env["command"] = dict(env.get("command") or {}, speed=float(speed))
    env["init"] = dict(env.get("init") or {}, random_phase=False)
    rand = copy.deepcopy(dict(randomization_cfg or NO_RANDOMIZATION)) if randomize else dict(NO_RANDOMIZATION)
    return env, rand


def rollout(models: Models, env_factory, speed: float, steps: int, seed: int = 0) -> dict[str, Any]:
    """One deterministic episode at ``speed`` (see the module docstring); ``env_factory`` is a
    ``(num_envs=, seed=, seed_torch=) -> env`` over the evaluation configs."""
    env = env_factory(num_envs=1, seed=seed, seed_torch=False)
    try:
        base = env.base_env
        model = base.sim.models[0]
        chains = _leg_chains(model, base.layout)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            episode = run_episode(env, models.collect_policy, int(steps), lambda td, action: _frame(base, td, action))
        out = {k: np.asarray([f[k] for f in episode.frames]) for k in FRAME_KEYS}
        reasons = base.termination_reasons
        out.update(speed=float(speed), steps=episode.steps, requested_steps=int(steps),
                   terminated=episode.reason > 0,
                   termination_reason=reasons[episode.reason] if 0 <= episode.reason < len(reasons)
                   else str(episode.reason),
                   reference=base.references()[0], chains=chains, model=model,
                   terrain=None if base.terrain is None else (base.terrain, base.terrain.heights(model),
                                                              base.terrain.origin(model, base.layout.floor_geom)))
        return out
    finally:
        env.close()


def _frame(base, td, action) -> dict[str, Any]:
    """Robot 0 after a reset (``action`` None) or a step, and its reference at that time."""
    s = base.last_state
    ref = s.ref
    return {
        "t": 0.0 if action is None else float(base.episode_time[0]),
        "com": s.com[0], "com_vel": s.com_vel[0], "pelvis_pos": s.pelvis_pos[0], "pelvis_quat": s.pelvis_quat[0],
        "angmom_body": s.pelvis_rot[0].T @ s.angmom[0], "foot_pos": s.foot_pos[0], "foot_force": s.foot_force[0],
        "reward": 0.0 if action is None else float(td.get("reward").reshape(-1)[0]),
        "ref_p": ref["p"][0], "ref_q": ref["q"][0], "ref_v": ref["v"][0], "ref_w": ref["w"][0],
        "ref_L": ref["angular_momentum"][0], "ref_foot_pos": ref["foot_pos"][0],
        "ref_foot_force": ref["foot_force"][0], "ref_contact": ref["contact"][0], "ref_mode": ref["mode_index"][0],
        "bodies": base.sim.datas[0].xpos.copy(), "qpos": base.sim.datas[0].qpos.copy(),
        # the push on the pelvis during the step (xfrc_applied, world frame, N) and the speed asked for
        "push_force": base.sim.datas[0].xfrc_applied[base.layout.pelvis_body, :3].copy(),
        "speed_goal": float(base.speed_goal[0]),
    }


def _leg_chains(model, layout) -> list[list[int]]:
    """Body ids from the base down each leg's kinematic tree to its foot (the stick legs drawn)."""
    chains = []
    for foot in layout.foot_body:
        chain, body = [], int(foot)
        while body > 0 and body != layout.pelvis_body:
            chain.append(body)
            body = int(model.body_parentid[body])
        chains.append([int(layout.pelvis_body)] + chain[::-1])
    return chains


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


def evaluate(models: Models, make_factory, speeds, steps: int, out_dir: Path | None, side_offset: float,
             record: bool, seed: int = 0, tag: str = "", episodes: int = 0,
             make_episode_factory=None, recover_after: float | None = None) -> list[dict[str, Any]]:
    """Roll out at each speed; errors per speed, and a recording per speed under ``out_dir``.
    ``make_factory(speed)`` gives the env factory for that speed. With ``episodes`` > 0 and
    ``make_episode_factory(speed)``, each speed's result is that many randomized episodes'
    statistics (:func:`srbm.rl.eval_episodes.evaluate_episodes`) with the recorded rollout's
    :func:`tracking_errors` under ``"rollout"`` (with ``recover_after``, the last command's time:
    the recovery times too); else it is the rollout's errors."""
    from srbm.rl.eval_episodes import evaluate_episodes
    from srbm.viz.rollout_recordings import record_eval_rollout

    results = []
    for speed in speeds:
        r = rollout(models, make_factory(float(speed)), float(speed), steps, seed=seed)
        errors = tracking_errors(r)
        if record and out_dir is not None:
            name = f"{tag}speed_{float(speed):.2f}.rrd"
            errors["recording"] = str(record_eval_rollout(r, Path(out_dir) / name, side_offset,
                                                          title=f"eval {tag}{float(speed):.2f} m/s"))
        if int(episodes) > 0 and make_episode_factory is not None:
            result = evaluate_episodes(models, make_episode_factory(float(speed)), float(speed), int(episodes),
                                       steps, seed=seed, recover_after=recover_after)
            result["recording"] = errors.pop("recording", None)
            result["rollout"] = errors
            errors = result
        results.append(errors)
    return results


def trained_env(state: dict[str, Any]) -> dict[str, Any]:
    """The env config a checkpoint was trained in, with what it predates written out
    (:func:`srbm.rl.resume.with_declared_defaults`: its robot, its observation terms)."""
    from srbm.rl.resume import with_declared_defaults

    return with_declared_defaults({"env": dict(((state.get("config") or {}).get("env") or {}))})["env"]


def policy_models(state: dict[str, Any]) -> Models:
    """The networks of a loaded checkpoint or published policy, built without an environment."""
    from torchrl.data import Bounded

    from srbm.rl.models import make_models

    from srbm.robot_model import env_robot_model

    actions = env_robot_model(trained_env(state).get("robot"), None).num_motors   # one per motor of the robot it drove
    spec = Bounded(low=-1.0, high=1.0, shape=(actions,), dtype=torch.float32)
    models = make_models(state["model_config"], int(state["obs_dim"]), spec)
    models.load_state_dict(state["models"])
    return models


def policy_env_config(env_cfg, state: dict[str, Any]):
    """A copy of ``env_cfg`` (a mapping, of the same kind) with the policy's interface taken from
    its checkpoint: its action interface (``env.pd``: gains, action scale and centre) and its
    observation (``env.observation.terms``), so that a policy's inputs and actions mean what they
    meant in training. The robot must be the one it was trained on (a ConfigError otherwise)."""
    from srbm.errors import ConfigError
    from srbm.robot_model import env_robot_model

    saved_env = trained_env(state)
    trained_on = env_robot_model(saved_env.get("robot"), None).name
    running = env_robot_model(env_cfg.get("robot"), env_cfg.get("name")).name
    if trained_on != running:
        raise ConfigError(f"the policy was trained on the {trained_on}, this env is the {running}'s: "
                          f"evaluate it with robot={trained_on}")
    env = copy.deepcopy(env_cfg)
    saved = saved_env.get("pd")
    if saved:
        if env.get("pd") is None:
            env["pd"] = {}
        pd = env["pd"]
        for key, value in saved.items():   # the checkpoint's values replace the command's, key by key
            pd[key] = copy.deepcopy(value)
    terms = (saved_env.get("observation") or {}).get("terms")
    if terms:
        if env.get("observation") is None:
            env["observation"] = {}
        env["observation"]["terms"] = copy.deepcopy(terms)
    return env


def check_schedule(schedule: dict[str, Any], run, env_cfg) -> None:
    """The schedule's terms build on the run's env: one line each."""
    if schedule:
        from srbm.checks import check_event_scenario

        check_event_scenario("train.eval.commands", with_schedule(run.randomization, schedule), env_cfg, {})


def evaluate_checkpoint(run, checkpoint: str | Path, speeds: list[float], out_dir: Path, provider) -> dict[str, Any]:
    """The checkpoint's policy at each of ``speeds`` (:func:`evaluate`, recordings under
    ``out_dir``); the networks and the reward come from the checkpoint, the environment from
    ``run`` (an :class:`srbm.rl.inputs.RLRun`) but for the policy's ``env.pd``. Returns the
    summary (``srbm.tasks.evaluate`` writes it)."""
    from srbm.errors import ConfigError
    from srbm.rl.checkpoint import load_checkpoint, resolve_checkpoint
    from srbm.rl.collector import env_factory
    from srbm.rl.eval_episodes import episode_env_configs
    from srbm.rl.models import make_models

    path = resolve_checkpoint(checkpoint)
    state = load_checkpoint(path)
    ecfg = run.train.eval
    lo, hi = provider.speed_range
    bad = [s for s in speeds if not lo - 1e-9 <= s <= hi + 1e-9]
    if bad:
        raise ConfigError(f"speed {bad[0]} is outside the reference library's range [{lo}, {hi}] m/s")
    model_cfg, reward_cfg = state["model_config"], state["reward"]
    env_base = policy_env_config(run.env, state)
    schedule = schedule_terms(list(ecfg.commands or []))       # kept with or without randomization
    check_schedule(schedule, run, env_base)

    def make_factory(speed: float):
        env_cfg, rand_cfg = eval_env_configs(env_base, run.randomization, speed, bool(ecfg.randomize))
        return env_factory(env_cfg, reward_cfg, with_schedule(rand_cfg, schedule), provider, run.mjcf, model_cfg,
                           termination_cfg=run.termination)

    def make_episode_factory(speed: float):
        return env_factory(episode_env_configs(env_base, speed), reward_cfg, with_schedule(run.randomization, schedule),
                           provider, run.mjcf, model_cfg, termination_cfg=run.termination)

    probe = make_factory(speeds[0])(num_envs=1, seed=0, seed_torch=False)
    try:
        models = make_models(model_cfg, int(probe.observation_spec["observation"].shape[-1]),
                             probe.action_spec_unbatched)
    finally:
        probe.close()
    models.load_state_dict(state["models"])
    results = evaluate(models, make_factory, speeds, int(ecfg.steps), Path(out_dir), float(ecfg.side_offset),
                       bool(ecfg.record), seed=run.seed, episodes=int(ecfg.episodes),
                       make_episode_factory=make_episode_factory, recover_after=last_command_time(schedule))
    return {"task": "eval", "checkpoint": str(path), "iteration": int(state["iteration"]),
            "env_steps": int(state["env_steps"]), "reward": state["reward"].get("name"),
            "sim": run.env.get("sim"), "randomization": (run.randomization or {}).get("name"), "results": results}


EPISODE_COLUMNS = (("speed", "speed", "{:.2f}"), ("episodes", "episodes", "{:d}"),
                   ("mean len", "mean_episode_length", "{:.1f}"), ("survived", "survived_fraction", "{:.2f}"),
                   ("|v̄x-cmd|", "speed_error", "{:.3f}"), ("|v_x err|", "vx_error", "{:.3f}"),
                   ("orient deg", "orientation_error_deg", "{:.1f}"), ("foot x", "foot_x_error", "{:.3f}"),
                   ("foot y", "foot_y_error", "{:.3f}"))


def _command_lines(results: list[dict[str, Any]]) -> list[str]:
    """Per speed, the turn success and the recovery after the last command, where there are any."""
    lines = []
    for r in results:
        turns, times = r.get("turns"), r.get("recovery_times")
        if turns:
            deviation = turns.get("max_path_deviation")
            lines.append(f"{r['speed']:.2f} m/s turns: {turns['succeeded']}/{turns['judged']} succeeded "
                         f"({', '.join(f'{k} {v}' for k, v in sorted(turns['outcomes'].items()))})"
                         + (f", largest path deviation {deviation:.2f} m" if deviation is not None else ""))
        if times is not None:
            known = [x for x in times if x is not None]
            lines.append(f"{r['speed']:.2f} m/s after the last command: " + (
                f"{len(known)}/{len(times)} full episodes settled within 0.2 m/s"
                + (f", in {np.mean(known):.2f} s mean / {max(known):.2f} s largest" if known else "")
                if times else "no full episode to judge the settling on"))
    return lines


def format_results(results: list[dict[str, Any]]) -> str:
    """A small table of :func:`tracking_errors` per speed (of the episode statistics and their
    termination reasons where the results have them)."""
    if results and "episodes" in results[0]:
        lines = ["  ".join(f"{c[0]:>10}" for c in EPISODE_COLUMNS) + "  ends"]
        for r in results:
            ends = ", ".join(f"{k} {v}" for k, v in sorted(r["termination_reasons"].items()))
            lines.append("  ".join(f"{c[2].format(r[c[1]]):>10}" for c in EPISODE_COLUMNS) + f"  {ends}")
        return "\n".join(lines + _command_lines(results))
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
