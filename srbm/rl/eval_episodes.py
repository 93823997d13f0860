"""Evaluation over randomized episodes (``train.eval.episodes`` per speed, ``task=eval``).

:func:`evaluate_episodes` runs ``episodes`` robots at once (one batched env) at a fixed
commanded speed, from the training start-state distribution (random reference phase, initial
noise) and under the ``randomization`` group, with the policy's deterministic action; every
robot's first episode counts, cut at ``steps`` policy steps (a *full* episode lasts that long).
Per speed it gives

* ``mean_episode_length``, ``survived_fraction`` (the fraction of full episodes) and
  ``episode_lengths``;
* ``speed_error``: mean over episodes of |mean of v_x - v_goal over the episode| (m/s; v_x forward
  in the reference's heading frame, the world x until a turn: :mod:`srbm.env.turns`), v_goal
  the speed asked for at each step (``v_cmd`` unless an event changes it: :mod:`srbm.env.commands`);
* ``vx_error``: mean over episodes of the episode's mean |v_x - v_x^ref| (m/s), likewise
  ``orientation_error_deg`` (pelvis vs SRBM), ``foot_x_error`` / ``foot_y_error`` (feet
  relative to the CoM vs the reference's, m);
* ``termination_reasons``: episodes per reason (``time_limit``: full, or truncated by the env);
* ``lateral_offset_end``: each full episode's drift from the reference path at its last step,
  the CoM's |offset| from the path (m, :func:`srbm.env.path.lateral_offset`; the reference's own
  sway about it, < 1 cm, not counted) (``max_lateral_offset_end``: the largest);
* with ``recover_after`` (s, a disturbance's time): ``recovery_times``, per full episode the time
  from ``recover_after`` until the CoM's forward speed, averaged over a centred window of
  ``RECOVERY_WINDOW`` s, comes within ``RECOVERY_TOLERANCE`` of v_goal for the rest of the episode
  (0: it never left; None: it never came back), and their mean and largest;
* where a turn was asked for (a ``turn`` or ``random_turns`` event, :mod:`srbm.env.turns`):
  ``turns``, issue 24's turn success of each episode's first accepted turn: no fall (no termination
  by any of the env's terms at any time, the low-reward one included: outcome ``terminated``), and
  ``TURN_JUDGE_AFTER`` s after the turn's end the pelvis heading within ``TURN_HEADING_TOL_DEG`` of
  the target and the CoM's speed along it (averaged over ``RECOVERY_WINDOW`` s) within
  ``TURN_SPEED_TOL`` of the command; an episode cut by its time limit before then is not judged,
  one whose every turn was refused (e.g. at a speed outside the turn libraries') counts as
  ``refused`` and is not judged either: the refusal is the command's, not the policy's. Each verdict also gives ``path_deviation``,
  the largest distance (m) of the CoM from the reference CoM's path over the turn and the judging
  time after it (from the turn's start to its judging time or the episode's end): the distance of
  each CoM point to the nearest point of the polyline the (spliced, world-placed) reference CoM
  draws over the episode, so a robot that lags its reference along the path is not counted as
  off it (:func:`path_deviation`). ``com_path`` and ``ref_path`` hold both paths (x, y, m) from
  ``PATH_LEAD`` s before the turn's start to its judging time, for the top view.
"""

from __future__ import annotations

import copy
from collections import Counter
from typing import Any

import numpy as np
import torch
from torchrl.envs import ExplorationType, set_exploration_type

from srbm import rotations as quat
from srbm.env.path import lateral_offset
from srbm.env.rewards import to_heading

ERROR_KEYS = ("vx_error", "orientation_error_deg", "foot_x_error", "foot_y_error")
RECOVERY_WINDOW = 0.5        # s, the forward speed's moving average (about one running stride)
RECOVERY_TOLERANCE = 0.2     # m/s
TURN_JUDGE_AFTER = 2.0       # s after a turn's end (issue 24)
TURN_HEADING_TOL_DEG = 10.0
TURN_SPEED_TOL = 0.25        # m/s
PATH_LEAD = 0.5              # s of running before a turn's start kept in its verdict's paths
PATH_STRIDE = 2              # every 2nd policy step (20 Hz)


def path_deviation(points: np.ndarray, path: np.ndarray) -> float:
    """The largest distance (m) of ``points`` (k, 2) to the polyline through ``path`` (m, 2)."""
    points, path = np.asarray(points, float), np.asarray(path, float)
    if len(points) == 0:
        return 0.0
    if len(path) == 1:
        return float(np.linalg.norm(points - path[0], axis=1).max())
    a, d = path[:-1], np.diff(path, axis=0)                               # segments a + s d, s in [0, 1]
    rel = points[:, None, :] - a[None]                                    # (k, m-1, 2)
    s = np.clip(np.einsum("kmi,mi->km", rel, d) / np.maximum(np.einsum("mi,mi->m", d, d), 1e-18), 0.0, 1.0)
    return float(np.linalg.norm(rel - s[..., None] * d[None], axis=2).min(axis=1).max())


def turn_outcome(log: list[dict], refused: int, time: np.ndarray, yaw: np.ndarray, vel: np.ndarray,
                 goal: np.ndarray, length: int, fell: bool, com_xy: np.ndarray | None = None,
                 ref_xy: np.ndarray | None = None) -> dict[str, Any] | None:
    """One episode's turn verdict (module docstring) from its accepted turns ``log``
    (:attr:`LocomotionEnv.turn_log`), its refused count and its per-step time, pelvis yaw, CoM
    planar velocity (steps, 2) and goal speed, and where given its CoM's and reference CoM's planar
    positions (steps, 2) for the path deviation; None: no turn asked for."""
    if not log:
        return {"outcome": "refused", "success": None} if refused else None   # not the policy's: not judged
    turn = log[0]
    judge = turn["end"] + TURN_JUDGE_AFTER
    t = time[:length]
    if com_xy is not None and ref_xy is not None and length:
        over = (t >= turn["start"]) & (t <= judge)
        shown = (t >= turn["start"] - PATH_LEAD) & (t <= judge)
        turn = {**turn, "path_deviation": path_deviation(com_xy[:length][over], ref_xy[:length]) if over.any()
                else None,
                # the top view's paths (srbm.rl.robustness.plot_turn_paths), every PATH_STRIDE-th step, mm
                "com_path": np.round(com_xy[:length][shown][::PATH_STRIDE], 3).tolist(),
                "ref_path": np.round(ref_xy[:length][shown][::PATH_STRIDE], 3).tolist()}
    if fell:                                   # strict: a termination at any time of the episode
        return {"outcome": "terminated", "success": False, **turn}
    if length == 0 or t[-1] < judge:
        return {"outcome": "not_judged", "success": None, **turn}
    k = int(np.searchsorted(t, judge))
    error = float(np.degrees(quat.wrap_angle(yaw[k] - turn["target_heading"])))
    window = (t >= judge - 0.5 * RECOVERY_WINDOW) & (t <= judge + 0.5 * RECOVERY_WINDOW)
    direction = np.array([np.cos(turn["target_heading"]), np.sin(turn["target_heading"])])
    speed = float(np.mean(vel[:length][window] @ direction))
    ok = abs(error) <= TURN_HEADING_TOL_DEG and abs(speed - float(goal[k])) <= TURN_SPEED_TOL
    return {"outcome": "success" if ok else "missed", "success": bool(ok), "heading_error_deg": error,
            "speed": speed, "goal": float(goal[k]), **turn}


def episode_env_configs(env_cfg, speed: float) -> dict[str, Any]:
    """A copy of the (plain) env config with the commanded speed fixed (all else as in training)."""
    env = copy.deepcopy(dict(env_cfg))
    env["command"] = dict(env.get("command") or {}, speed=float(speed))
    return env


def _step_errors(state) -> dict[str, np.ndarray]:
    ref = state.ref
    rel = state.foot_pos - state.com[:, None, :]
    rel_ref = ref["foot_pos"] - ref["p"][:, None, :]
    vx, vx_ref = to_heading(state, state.com_vel)[:, 0], to_heading(state, ref["v"])[:, 0]   # forward, after turns too
    return {
        "vx": vx,
        "vx_error": np.abs(vx - vx_ref),
        "orientation_error_deg": np.degrees(quat.angle(state.pelvis_quat, ref["q"])),
        "foot_x_error": np.abs(rel[..., 0] - rel_ref[..., 0]).mean(axis=1),
        "foot_y_error": np.abs(rel[..., 1] - rel_ref[..., 1]).mean(axis=1),
    }


def recovery_times(time: np.ndarray, vx: np.ndarray, goal: np.ndarray, length: int, after: float,
                   window: float = RECOVERY_WINDOW, tolerance: float = RECOVERY_TOLERANCE) -> float | None:
    """One episode's recovery time (see the module docstring) from its per-step ``time``, ``vx``
    and ``goal`` (the first ``length`` steps count)."""
    t, v, g = time[:length], vx[:length], goal[:length]
    if length == 0:
        return None
    cum = np.concatenate([[0.0], np.cumsum(v)])
    lo = np.searchsorted(t, t - 0.5 * window, side="left")
    hi = np.searchsorted(t, t + 0.5 * window, side="right")
    mean = (cum[hi] - cum[lo]) / np.maximum(hi - lo, 1)
    # windows cut by the episode's end are not judged (the last half window)
    judged = t <= t[-1] - 0.5 * window
    bad = judged & (t >= after) & (np.abs(mean - g) > tolerance)
    if not judged[t >= after].any():
        return None
    if not bad.any():
        return 0.0
    last = int(np.flatnonzero(bad)[-1])
    if last + 1 >= length or not judged[last + 1]:
        return None
    return float(t[last + 1] - after)


def evaluate_episodes(models, env_factory, speed: float, episodes: int, steps: int, seed: int = 0,
                      recover_after: float | None = None) -> dict[str, Any]:
    """``episodes`` randomized episodes at ``speed`` (see the module docstring); ``env_factory``
    is a ``(num_envs=, seed=, seed_torch=) -> env`` over :func:`episode_env_configs`."""
    from srbm.env.rollout import run_first_episodes

    n = int(episodes)
    env = env_factory(num_envs=n, seed=seed, seed_torch=False)
    try:
        base = env.base_env
        full = min(int(steps), int(base.episode_steps))
        sums = {k: np.zeros(n) for k in ("vx", "vx_goal", *ERROR_KEYS)}
        traces: dict[str, list[np.ndarray]] = {"time": [], "vx": [], "goal": [], "y_offset": [], "yaw": [],
                                               "vxy": [], "com_xy": [], "ref_xy": []}
        turn_logs: list[list[dict]] = [[] for _ in range(n)]
        refused = np.zeros(n, int)

        def accumulate(alive: np.ndarray) -> None:
            state = base.last_state
            errors = _step_errors(state)
            goal = base.speed_goal
            errors["vx_goal"] = errors["vx"] - goal
            for key in sums:
                sums[key] += np.where(alive, errors[key], 0.0)
            traces["time"].append(base.episode_time)
            traces["vx"].append(errors["vx"])
            traces["goal"].append(goal)
            traces["y_offset"].append(np.abs(lateral_offset(state)))
            traces["yaw"].append(quat.yaw(state.pelvis_quat))
            traces["vxy"].append(state.com_vel[:, :2].copy())
            traces["com_xy"].append(state.com[:, :2].copy())
            traces["ref_xy"].append(np.asarray(state.ref["p"])[:, :2].copy())
            for i in np.flatnonzero(alive):          # the first episode's turns (a reset clears them)
                turn_logs[i] = [dict(x) for x in getattr(base, "turn_log", [[]] * n)[i]]
                refused[i] = int(base.turns.refused[i]) if hasattr(base, "turns") else 0

        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            first = run_first_episodes(env, models.collect_policy, full, accumulate, base.termination_reasons)
    finally:
        env.close()
    lengths, reasons = first.lengths, first.reasons
    means = {k: v / np.maximum(lengths, 1) for k, v in sums.items()}
    out: dict[str, Any] = {
        "speed": float(speed),
        "episodes": n,
        "steps": full,
        "mean_episode_length": float(lengths.mean()),
        "survived_fraction": float(np.mean([r == "time_limit" for r in reasons])),
        "speed_error": float(np.abs(means["vx_goal"]).mean()),
        "mean_forward_speed": float(means["vx"].mean()),
    }
    out.update({k: float(means[k].mean()) for k in ERROR_KEYS})
    out["termination_reasons"] = dict(Counter(reasons))
    out["episode_lengths"] = lengths.tolist()
    trace = {k: np.stack(v, axis=1) for k, v in traces.items()}          # (n, steps taken)
    full_episodes = np.flatnonzero(np.array([r == "time_limit" for r in reasons]))
    ends = [float(trace["y_offset"][i, lengths[i] - 1]) for i in full_episodes]
    out["lateral_offset_end"] = ends
    out["max_lateral_offset_end"] = max(ends) if ends else None
    verdicts = [turn_outcome(turn_logs[i], int(refused[i]), trace["time"][i], trace["yaw"][i], trace["vxy"][i],
                             trace["goal"][i], int(lengths[i]), reasons[i] != "time_limit", trace["com_xy"][i],
                             trace["ref_xy"][i]) for i in range(n)]
    asked = [v for v in verdicts if v is not None]
    if asked:
        judged = [v for v in asked if v["success"] is not None]
        deviations = [v["path_deviation"] for v in judged if v.get("path_deviation") is not None]
        out["turns"] = {"asked": len(asked), "judged": len(judged),
                        "succeeded": sum(bool(v["success"]) for v in judged),
                        "success_fraction": (sum(bool(v["success"]) for v in judged) / len(judged)) if judged else None,
                        "max_path_deviation": max(deviations) if deviations else None,
                        "outcomes": dict(Counter(v["outcome"] for v in asked)), "episodes": verdicts}
    if recover_after is not None:
        times = [recovery_times(trace["time"][i], trace["vx"][i], trace["goal"][i], int(lengths[i]),
                                float(recover_after)) for i in full_episodes]
        out["recovery_times"] = times
        known = [x for x in times if x is not None]
        out["recovered_fraction"] = len(known) / len(times) if times else None
        out["mean_recovery_time"] = float(np.mean(known)) if known else None
        out["max_recovery_time"] = max(known) if known else None
    return out
