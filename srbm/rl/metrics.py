"""Per-iteration metrics: ``metrics.csv`` (rewritten atomically every iteration, so a crash never
leaves a torn file) and the same scalars in a Rerun recording ``metrics.rrd``.

The CSV's first columns are always ``iteration, env_steps, mean_episode_length, mean_return,
wall_time_s``; the rest follow in the order they first appear (a row without a value, e.g. an
iteration without an evaluation, leaves the cell empty). Rerun entities: ``train/<group>/<name>``
on the timelines ``iteration`` and ``env_steps``; groups ``episode``, ``reward_terms``, ``loss``,
``optim``, ``speed``, ``eval``, ``termination``.
"""

from __future__ import annotations

import csv
import io
import math
import uuid
from pathlib import Path
from typing import Any, Iterable

from srbm.io import atomic_write_text

FIRST_COLUMNS = ("iteration", "env_steps", "mean_episode_length", "mean_return", "wall_time_s")
CSV_NAME = "metrics.csv"
RRD_NAME = "metrics.rrd"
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


def write_csv(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    rows = list(rows)
    columns = list(FIRST_COLUMNS)
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(row.get(k)) for k in columns})
    atomic_write_text(path, buf.getvalue())


def read_csv(path: str | Path) -> list[dict[str, float]]:
    """Rows of a ``metrics.csv`` as floats (empty cells -> NaN)."""
    with open(path, newline="") as fh:
        return [{k: (float(v) if v not in ("", None) else math.nan) for k, v in row.items()}
                for row in csv.DictReader(fh)]


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return value


class MetricsLog:
    """Holds every row of the run (resumed rows included) and writes both outputs per row."""

    def __init__(self, out_dir: Path, rows: list[dict[str, Any]] | None = None, rerun: bool = True,
                 recording_id: str | None = None, title: str | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.rows: list[dict[str, Any]] = [dict(r) for r in rows or []]
        self.rec = None
        if rerun:
            import rerun as rr

            self.rec = rr.RecordingStream("srbm", recording_id=recording_id or f"train-{uuid.uuid4()}")
            self.rec.save(self.out_dir / RRD_NAME)
            self.rec.send_blueprint(self._blueprint(), make_active=True, make_default=True)
            if title:
                self.rec.send_recording_name(title)
            for row in self.rows:      # a resumed run's recording starts with the earlier rows
                self._log(row)
        if self.rows:
            write_csv(self.out_dir / CSV_NAME, self.rows)

    def append(self, row: dict[str, Any]) -> None:
        self.rows.append(dict(row))
        write_csv(self.out_dir / CSV_NAME, self.rows)
        if self.rec is not None:
            self._log(row)
            self.rec.flush()

    def _log(self, row: dict[str, Any]) -> None:
        import rerun as rr

        self.rec.set_time("iteration", sequence=int(row["iteration"]))
        self.rec.set_time("env_steps", sequence=int(row["env_steps"]))
        for key, value in row.items():
            if key in ("iteration", "env_steps") or not isinstance(value, (int, float)):
                continue
            if isinstance(value, float) and not math.isfinite(value):
                continue
            self.rec.log(entity_of(key), rr.Scalars(float(value)))

    @staticmethod
    def _blueprint():
        import rerun.blueprint as rrb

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

    def close(self) -> None:
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None
