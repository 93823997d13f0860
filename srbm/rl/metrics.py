"""Per-iteration metrics: ``metrics.csv`` (rewritten atomically every iteration, so a crash never
leaves a torn file) and the same scalars in a Rerun recording ``metrics.rrd``
(:class:`srbm.viz.rerun_metrics.MetricsRecording`, which lays out its entities and views).

The CSV's first columns are always ``iteration, env_steps, mean_episode_length, mean_return,
wall_time_s``; the rest follow in the order they first appear (a row without a value, e.g. an
iteration without an evaluation, leaves the cell empty).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any, Iterable

from srbm.io import atomic_write_text

FIRST_COLUMNS = ("iteration", "env_steps", "mean_episode_length", "mean_return", "wall_time_s")
CSV_NAME = "metrics.csv"
RRD_NAME = "metrics.rrd"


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
            from srbm.viz.rerun_metrics import MetricsRecording

            self.rec = MetricsRecording(self.out_dir / RRD_NAME, recording_id=recording_id, title=title)
            for row in self.rows:      # a resumed run's recording starts with the earlier rows
                self.rec.log(row, flush=False)
        if self.rows:
            write_csv(self.out_dir / CSV_NAME, self.rows)

    def append(self, row: dict[str, Any]) -> None:
        self.rows.append(dict(row))
        write_csv(self.out_dir / CSV_NAME, self.rows)
        if self.rec is not None:
            self.rec.log(row)

    def close(self) -> None:
        if self.rec is not None:
            self.rec.close()
            self.rec = None
