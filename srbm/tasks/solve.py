"""`task=solve`: one maneuver -> trajectory.npz, summary.json, recording.rrd, plots."""

from __future__ import annotations

import math
import uuid
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from srbm.io import atomic_write_json
from srbm.tasks import TASKS
from srbm.tasks.maneuver_config import build_problem
from srbm.to.verify import verify
from srbm.trajectory import Trajectory


def key_outcomes(tr: Trajectory) -> dict[str, float]:
    """Numbers a person checks first: apex, final yaw, average speed, durations."""
    horizontal = tr.p[-1, :2] - tr.p[0, :2]
    return {
        "duration_s": tr.duration,
        "apex_height_m": float(tr.p[:, 2].max()),
        "final_yaw_deg": float(math.degrees(tr.yaw()[-1])),
        "average_speed_mps": float(np.linalg.norm(horizontal) / tr.duration) if tr.duration > 0 else 0.0,
        "displacement_m": horizontal.tolist(),
        "mode_durations_s": tr.mode_durations().tolist(),
        "peak_force_n": float(np.linalg.norm(tr.foot_force, axis=2).max()),
    }


def write_outputs(result, cfg: DictConfig, out_dir: Path, recording_id: str | None = None) -> dict:
    tr = result.trajectory
    tr.save(out_dir / "trajectory.npz")
    checks = verify(tr) if cfg.output.verify else {}
    summary = {"maneuver": tr.meta["maneuver"], "parameters": tr.meta["parameters"],
               **result.stats(), "build_time_s": None, "outcomes": key_outcomes(tr),
               "independent_check_max_violation": max(checks.values()) if checks else None,
               "independent_checks": checks}
    if cfg.output.recording:
        from srbm.viz.rerun_trajectory import record_trajectory

        record_trajectory(tr, out_dir / "recording.rrd", recording_id=recording_id or str(uuid.uuid4()),
                          title=f"{tr.meta['maneuver']} {tr.meta['parameters']}")
    if cfg.output.plots:
        from srbm.viz.plots import plot_grf, plot_states

        plot_grf(tr, out_dir / "grf.png")
        plot_states(tr, out_dir / "states.png")
    return summary


def format_summary(summary: dict) -> str:
    o = summary["outcomes"]
    params = ", ".join(f"{k.split('.', 1)[-1]}={v:g}" for k, v in summary["parameters"].items())
    state = "converged" if summary["converged"] else f"NOT converged ({summary['status']})"
    lines = [f"{summary['maneuver']} ({params}): {state} in {summary['iterations']} iterations, "
             f"{summary['solve_time_s']:.2f} s (build {summary['build_time_s']:.2f} s), cost {summary['cost']:.4g}",
             f"  duration {o['duration_s']:.3f} s, apex {o['apex_height_m']:.3f} m, final yaw {o['final_yaw_deg']:.1f} deg, "
             f"average speed {o['average_speed_mps']:.2f} m/s, peak GRF {o['peak_force_n']:.0f} N",
             f"  largest constraint violation {summary['max_constraint_violation']:.1e}"
             + (f" (independent re-check {summary['independent_check_max_violation']:.1e})"
                if summary["independent_check_max_violation"] is not None else "")]
    return "\n".join(lines)


@TASKS.register("solve")
def solve_task(cfg: DictConfig, out_dir: Path) -> dict:
    problem = build_problem(cfg)
    result = problem.solve()
    summary = write_outputs(result, cfg, out_dir)
    summary["build_time_s"] = problem.build_time
    atomic_write_json(out_dir / "summary.json", summary)
    print(format_summary(summary))
    print(f"  wrote {out_dir}/{{trajectory.npz, summary.json" + (", recording.rrd" if cfg.output.recording else "")
          + (", grf.png, states.png" if cfg.output.plots else "") + "}")
    return summary
