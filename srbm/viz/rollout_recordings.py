"""The Rerun recordings of ``task=rollout`` and of the evaluation rollouts (``task=eval``,
training evaluations): each turns its episode's per-step data into a
:class:`~srbm.viz.rerun_rollout.RobotRollout` and writes it with
:func:`srbm.viz.rerun_rollout.record_rollout` (the robot beside its SRBM reference).

* :func:`record_episode`: the frames of :func:`srbm.env.rollout.rollout_episode`, each reward
  term's contribution per step as a time series, the summary as a text document.
* :func:`record_eval_rollout`: a rollout of :func:`srbm.rl.evaluate.rollout` with the tracking
  plots (forward speed, CoM height, lateral position against the reference; the orientation
  error; the reward).
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from srbm import rotations as quat
from srbm.viz.rerun_rollout import RobotRollout, record_rollout, reference_over, series_over

EPISODE_PLOT_TITLES = {"reward_terms": "reward terms", "reward": "reward"}
EVAL_PLOT_TITLES = {"forward_speed": "forward speed [m/s]", "com_height": "CoM height [m]",
                    "lateral_position": "lateral CoM position [m]",
                    "orientation_error_deg": "pelvis vs SRBM orientation [deg]", "reward": "reward"}


def episode_rollout(frames: Sequence[dict[str, Any]], reference, reward_names: Sequence[str],
                    summary: dict[str, Any] | None = None) -> RobotRollout:
    """The frames of a ``task=rollout`` episode as a :class:`RobotRollout`."""
    def stack(key):
        return np.stack([f[key] for f in frames])

    return RobotRollout(
        t=np.array([f["time"] for f in frames]), qpos=stack("qpos"), com=stack("com"),
        foot_pos=stack("foot_pos"), foot_force=stack("foot_force"),
        reference=reference_over(reference, frames[-1]["time"]),
        series={"reward_terms": series_over(list(reward_names), [f["terms"] for f in frames]),
                "reward": {"total": np.array([f["reward"] for f in frames])}},
        summary=None if summary is None else json.dumps(summary, indent=2))


def record_episode(path: str | Path, model, frames, reference, reward_names, summary: dict[str, Any]) -> Path | None:
    """Write a ``task=rollout`` episode to a new ``.rrd``."""
    return record_rollout(path, model, episode_rollout(frames, reference, reward_names, summary), entity="rollout",
                          plot_titles=EPISODE_PLOT_TITLES, application_id="srbm_rollout")


def eval_rollout(r: dict[str, Any]) -> RobotRollout:
    """An evaluation rollout (:func:`srbm.rl.evaluate.rollout`) as a :class:`RobotRollout`."""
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


def record_eval_rollout(r: dict[str, Any], path: str | Path, side_offset: float = 1.0,
                        title: str | None = None) -> Path | None:
    """Write one evaluation rollout to a new ``.rrd`` (temp file, then renamed into place)."""
    return record_rollout(path, r.get("model"), eval_rollout(r), "eval", side_offset, EVAL_PLOT_TITLES,
                          recording_id=f"eval-{uuid.uuid4()}", title=title)
