"""What a speed step asks of the robot: the reference through it under each command mode, drawn
by srbm/viz/speed_step_plot.py (no policy, the references alone).

    python -m srbm.bench.speed_step --start 3.0 --goal 0.5 --out speed_step.png

The running library and the speed-change libraries are the configs' (outputs/libraries/; the
running one is built if missing, the speed changes by
`python -m srbm -m library=speed_changes end_speed=0.5,1.0,1.5,2.0,2.5,3.0`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from srbm.viz.speed_step_plot import MODES, plot, reference_trace


def trace(mode: str, start: float, goal: float, at: float, duration: float):
    """The reference under ``env/command=<mode>`` from ``start`` m/s, stepped to ``goal`` at ``at`` s."""
    from srbm.config import compose
    from srbm.env import make_env
    from srbm.tasks.rl_config import rl_provider, rl_run

    cfg = compose([f"env/command={mode}", f"env.command.speed={start}", "env.init.random_phase=false",
                   "randomization=none"])
    run = rl_run(cfg)
    env = make_env(run.env, run.reward, run.randomization, rl_provider(cfg, run), mjcf=run.mjcf, num_envs=1,
                   seed=0, termination_cfg=run.termination)
    try:
        return reference_trace(env, goal, at, duration)
    finally:
        env.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", type=float, default=3.0, help="commanded speed before the step (m/s)")
    ap.add_argument("--goal", type=float, default=0.5, help="commanded speed after it (m/s)")
    ap.add_argument("--at", type=float, default=0.5, help="when the step is asked for (s)")
    ap.add_argument("--duration", type=float, default=3.0, help="how long to follow it (s)")
    ap.add_argument("--out", type=Path, default=Path("speed_step.png"))
    a = ap.parse_args(argv)
    from srbm.errors import ConfigError

    try:
        traces = {mode: trace(mode, a.start, a.goal, a.at, a.duration) for mode in MODES}
    except ConfigError as exc:
        ap.exit(2, f"speed_step: {exc}\n")
    print(plot(traces, a.start, a.goal, a.at, a.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
