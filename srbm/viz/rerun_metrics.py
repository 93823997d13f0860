"""A training's per-iteration scalars in Rerun (``metrics.rrd``).

Entities ``train/<group>/<name>`` on the timelines ``iteration`` and ``env_steps``; groups
``episode``, ``reward_terms``, ``loss``, ``optim``, ``speed``, ``eval``, ``termination`` and
``ppo`` (the rest), laid out as a grid of time-series views.
"""

from __future__ import annotations

import math
import uuid
from pathlib import Path
from typing import Any

import rerun as rr
import rerun.blueprint as rrb

from srbm.viz.rerun_trajectory import switched_off

GROUPS = (("reward_", "reward_terms"), ("loss_", "loss"), ("eval_", "eval"), ("terminated_", "termination"),
          ("grad_norm_", "optim"), ("lr_", "optim"))
EPISODE_KEYS = ("mean_episode_length", "mean_return", "episodes", "mean_reward")
SPEED_KEYS = ("steps_per_s", "collect_steps_per_s", "collect_s", "update_s", "gae_s", "iteration_s", "wall_time_s",
              "minibatches")


def entity_of(key: str) -> str:
    for prefix, group in GROUPS:
        if key.startswith(prefix):
            return f"train/{group}/{key[len(prefix):]}"
    if key in EPISODE_KEYS:
        return f"train/episode/{key}"
    if key in SPEED_KEYS:
        return f"train/speed/{key}"
    return f"train/ppo/{key}"


def metrics_blueprint() -> rrb.Blueprint:
    def view(origin: str, name: str):
        return rrb.TimeSeriesView(origin=origin, name=name, plot_legend=rrb.PlotLegend("RightTop"))

    return rrb.Blueprint(
        rrb.Grid(view("train/episode/mean_episode_length", "mean episode length"),
                 view("train/episode/mean_return", "mean return"),
                 view("train/reward_terms", "reward terms (mean per step)"),
                 view("train/loss", "losses"),
                 view("train/ppo", "KL, clip fraction, entropy, ..."),
                 view("train/speed/steps_per_s", "env steps / s"),
                 view("train/eval", "evaluation tracking errors"),
                 view("train/termination", "terminations (fraction of episodes)")),
        rrb.TimePanel(state="expanded", timeline="env_steps"),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"))


class MetricsRecording:
    """A recording saved to ``path`` as it grows; :meth:`log` one row of scalars per iteration."""

    def __init__(self, path: str | Path, recording_id: str | None = None, title: str | None = None) -> None:
        self.rec = rr.RecordingStream("srbm", recording_id=recording_id or f"train-{uuid.uuid4()}")
        self.enabled = not switched_off(self.rec, Path(path).name)
        if not self.enabled:
            return
        self.rec.save(Path(path))
        self.rec.send_blueprint(metrics_blueprint(), make_active=True, make_default=True)
        if title:
            self.rec.send_recording_name(title)

    def log(self, row: dict[str, Any], flush: bool = True) -> None:
        if not self.enabled:
            return
        self.rec.set_time("iteration", sequence=int(row["iteration"]))
        self.rec.set_time("env_steps", sequence=int(row["env_steps"]))
        for key, value in row.items():
            if key in ("iteration", "env_steps") or not isinstance(value, (int, float)):
                continue
            if isinstance(value, float) and not math.isfinite(value):
                continue
            self.rec.log(entity_of(key), rr.Scalars(float(value)))
        if flush:
            self.rec.flush()

    def close(self) -> None:
        if not self.enabled:
            return
        self.rec.flush()
        self.rec.disconnect()
