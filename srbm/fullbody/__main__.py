"""`python -m srbm.fullbody PATH [PATH ...] [--mjcf FILE]`: retarget and judge trajectories.

PATH is a trajectory ``.npz``, a job directory holding ``trajectory.npz``, or a library
directory (every converged entry, warm-started entry to entry). Prints one line per
trajectory (the verdict and the retargeting time) and, for several, the worst values and the
total time. Nothing is written.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from srbm.robot_model import DEFAULT_ROBOT, default_robot_model, load_model
from srbm.fullbody.config import RetargetConfig
from srbm.fullbody.feasibility import kinematics_verdict
from srbm.fullbody.retarget import Retargeter
from srbm.trajectory import Trajectory


def _trajectories(path: Path):
    if path.is_dir() and (path / "index.json").is_file():
        from srbm.library import Library

        lib = Library.load(path)
        for i in range(len(lib)):
            yield f"{path.name}[{lib.parameter}={lib.parameters[i]:g}]", lib.entry(i)
    elif path.is_dir():
        yield str(path), Trajectory.load(path / "trajectory.npz")
    else:
        yield str(path), Trajectory.load(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m srbm.fullbody", description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", type=Path)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, help="conf/robot/<name>.yaml (default: %(default)s)")
    parser.add_argument("--mjcf", default=None, help="the model file (default: the robot's environment variable, "
                                                     "../shared, or Menagerie)")
    args = parser.parse_args(argv)
    try:
        robot = default_robot_model(args.robot)
        model = load_model(args.mjcf, robot)
        retargeter = Retargeter(model, RetargetConfig(), robot=robot)
        rows, total = [], 0.0
        for path in args.paths:
            previous = None
            for name, tr in _trajectories(path):
                start = time.perf_counter()
                same = previous is not None and previous.qpos.shape[0] == tr.num_knots
                motion = retargeter.run(tr, initial_qpos=previous.qpos[0] if same else None)
                elapsed = time.perf_counter() - start
                total += elapsed
                previous = motion
                v = kinematics_verdict(motion, tr, model, robot=robot)
                rows.append(v)
                print(f"{name}: {'feasible' if v['feasible'] else 'NOT feasible'}  "
                      f"CoM {1e3 * v['max_com_error_m']:.3f} mm  foot {1e3 * v['max_foot_error_m']:.3f} mm  "
                      f"loops {1e3 * v['max_loop_error_m']:.4f} mm  joint margin {v['min_joint_margin_rad']:.4f} rad  "
                      f"torque {v['max_torque_ratio']:.3f}  {1e3 * elapsed:.0f} ms"
                      + (f"  -- {v['reason']}" if v["reason"] else ""))
    except (OSError, ValueError, KeyError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if len(rows) > 1:
        get = lambda key: np.array([r[key] for r in rows], dtype=float)  # noqa: E731
        print(f"{sum(r['feasible'] for r in rows)}/{len(rows)} feasible; worst: CoM {1e3 * get('max_com_error_m').max():.3f} mm, "
              f"foot {1e3 * get('max_foot_error_m').max():.3f} mm, loops {1e3 * get('max_loop_error_m').max():.4f} mm, "
              f"joint margin {get('min_joint_margin_rad').min():.4f} rad, torque {get('max_torque_ratio').max():.3f}; "
              f"retargeting {total:.2f} s ({1e3 * total / len(rows):.0f} ms per trajectory)")
    return 0 if all(r["feasible"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
