"""`task=solve`: one maneuver -> trajectory.npz, summary.json, recording.rrd, plots."""

from __future__ import annotations

import math
import uuid
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from srbm.errors import Infeasible, NotConverged
from srbm.io import atomic_write_json
from srbm.tasks import TASKS
from srbm.tasks.fullbody import FullBodyStep
from srbm.tasks.joins import maneuver_join, running_joins
from srbm.tasks.maneuver_config import build_problem
from srbm.to.verify import verify, worst_violation

CHECK_TOLERANCE = 1e-6   # the independent re-check's largest violation a success may have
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


def finite_or_none(tree):
    """A copy of a summary with NaN/inf replaced by None (JSON has no NaN; the reason says why)."""
    if isinstance(tree, dict):
        return {k: finite_or_none(v) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [finite_or_none(v) for v in tree]
    if isinstance(tree, float) and not math.isfinite(tree):
        return None
    return tree


def failure_reason(result, checks: dict[str, float]) -> str | None:
    """Why a solve is not a success, in one line, or None when it is one."""
    if not np.all(np.isfinite(result.x)):
        return f"the solution holds NaN/inf (IPOPT status {result.status})"
    if not result.converged:
        return (f"IPOPT status {result.status} after {result.iterations} iterations, "
                f"largest constraint violation {result.max_violation:.1e}")
    worst = worst_violation(checks) if checks else 0.0
    if not worst <= CHECK_TOLERANCE:
        name = max(checks, key=lambda k: checks[k] if math.isfinite(checks[k]) else math.inf)
        return f"the independent re-check fails: {name} violated by {worst:.1e} (tolerance {CHECK_TOLERANCE:g})"
    return None


def write_outputs(result, cfg: DictConfig, out_dir: Path, checks: dict[str, float],
                  recording_id: str | None = None, robot=None) -> dict:
    tr = result.trajectory
    tr.save(out_dir / "trajectory.npz")
    summary = {"maneuver": tr.meta["maneuver"], "parameters": tr.meta["parameters"],
               **result.stats(), "build_time_s": None, "outcomes": key_outcomes(tr),
               "independent_check_max_violation": worst_violation(checks) if checks else None,
               "independent_checks": checks, "written": ["trajectory.npz", "summary.json"]}
    if tr.meta.get("constraints_off"):
        summary["constraints_off"] = list(tr.meta["constraints_off"])
    if cfg.output.recording:
        from srbm.viz.rerun_trajectory import record_trajectory

        if record_trajectory(tr, out_dir / "recording.rrd", recording_id=recording_id or str(uuid.uuid4()),
                             title=f"{tr.meta['maneuver']} {tr.meta['parameters']}", robot=robot) is not None:
            summary["written"].append("recording.rrd")
    if cfg.output.plots:
        from srbm.viz.plots import plot_grf, plot_states

        plot_grf(tr, out_dir / "grf.png")
        plot_states(tr, out_dir / "states.png")
        summary["written"] += ["grf.png", "states.png"]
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
    if summary.get("constraints_off"):
        lines.append(f"  off (the robot has no `limits:` for them): {', '.join(summary['constraints_off'])}")
    kin = summary.get("kinematics")
    if kin:
        lines.append(f"  {summary.get('robot') or 'full body'}: {'feasible' if kin['feasible'] else 'NOT feasible: ' + kin['reason']}; CoM within "
                     f"{kin['max_com_error_m'] * 1e3:.2f} mm, stance feet {kin['max_foot_error_m'] * 1e3:.2f} mm, "
                     f"loops {kin['max_loop_error_m'] * 1e3:.3f} mm, joint margin {kin['min_joint_margin_rad']:.3f} rad, "
                     f"motor torque {kin['max_torque_ratio']:.0%} of its limit")
    return "\n".join(lines)


@TASKS.register("solve")
def solve_task(cfg: DictConfig, out_dir: Path) -> dict:
    problem = build_problem(cfg)
    step = FullBodyStep(cfg)   # the model first: a missing one must not cost a finished solve
    joins = running_joins(cfg)   # a joined turn or speed change: the running states it starts and ends in
    join = maneuver_join(joins, cfg) if joins is not None else None
    result = problem.solve(join.parameters() if join is not None else None)
    checks = verify(result.trajectory) if cfg.output.verify else {}
    reason = failure_reason(result, checks)
    if reason:
        summary = finite_or_none({"maneuver": problem.name, "parameters": result.trajectory.meta["parameters"],
                                  **result.stats(), "converged": False, "reason": reason,
                                  "build_time_s": problem.build_time, "independent_checks": checks,
                                  "written": ["summary.json"]})
        atomic_write_json(out_dir / "summary.json", summary)
        if result.status == "Infeasible_Problem_Detected":  # the constraints (the workspace terms too) admit nothing
            raise Infeasible(f"{problem.name}: no trajectory satisfies the constraints, the robot's workspace terms "
                             f"included (IPOPT: {result.status}); summary in {out_dir}/summary.json")
        raise NotConverged(f"{problem.name}: {reason}; no trajectory written (summary in {out_dir}/summary.json)")
    result.trajectory, kinematics = step.apply(result.trajectory, initial_qpos=join.qpos if join is not None else None)
    summary = write_outputs(result, cfg, out_dir, checks, robot=step.model if step.enabled else False)
    summary["build_time_s"] = problem.build_time
    summary["kinematics"] = kinematics
    summary["robot"] = step.robot.name if step.enabled else None
    atomic_write_json(out_dir / "summary.json", summary)
    print(format_summary(summary))
    print(f"  wrote {out_dir}/{{{', '.join(summary['written'])}}}")
    if kinematics is not None and not kinematics["feasible"]:
        raise Infeasible(f"{problem.name}: {step.robot.name} cannot follow it: {kinematics['reason']} "
                         f"(files written to {out_dir})")
    return summary
