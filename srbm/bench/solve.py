"""Solve-time benchmark: `python -m srbm.bench.solve [--repeats 7] [maneuver=...]`.

For each maneuver's default config the problem is compiled once, then solved cold (from the
maneuver's own initial guess) ``repeats`` times; prints median/min solve time, iterations and
build time, and writes ``outputs/bench/solve.json``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from srbm.io import atomic_write_json

DEFAULT_CASES = {
    "spin_jump": ["maneuver=spin_jump", "height=1.2"],
    "run": ["maneuver=run", "speed=2.0"],
    "turn": ["maneuver=turn", "speed=2.0"],
    "turn_then_turn": ["maneuver=turn_then_turn"],
}


def compose(overrides):
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from srbm.app import CONFIG_DIR

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


def bench_case(overrides, repeats: int) -> dict:
    from srbm.tasks.maneuver_config import build_problem

    cfg = compose(overrides)
    t0 = time.perf_counter()
    problem = build_problem(cfg)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    problem._solver(False)  # the solver object (SX expansion) once, outside the timings
    setup = time.perf_counter() - t0
    times, iters, converged = [], [], []
    for _ in range(repeats):
        r = problem.solve()
        times.append(r.solve_time)
        iters.append(r.iterations)
        converged.append(r.converged)
    return {"overrides": overrides, "knots_per_mode": int(cfg.maneuver.knots), "modes": len(problem.maneuver.modes),
            "variables": problem.nlp.num_vars, "build_s": build, "solver_setup_s": setup,
            "median_solve_s": statistics.median(times), "min_solve_s": min(times),
            "median_iterations": statistics.median(iters), "all_converged": all(converged)}


def main() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--only", nargs="*", default=list(DEFAULT_CASES))
    parser.add_argument("--out", default="outputs/bench/solve.json")
    args = parser.parse_args()
    from srbm.config import register_configs

    register_configs()
    results = {}
    print(f"{'maneuver':16s} {'N':>3s} {'vars':>5s} {'median s':>9s} {'min s':>7s} {'iters':>6s} {'build s':>8s} conv")
    for name in args.only:
        res = bench_case(DEFAULT_CASES[name], args.repeats)
        results[name] = res
        print(f"{name:16s} {res['knots_per_mode']:3d} {res['variables']:5d} {res['median_solve_s']:9.3f} "
              f"{res['min_solve_s']:7.3f} {res['median_iterations']:6.0f} {res['build_s'] + res['solver_setup_s']:8.2f} "
              f"{res['all_converged']}")
    atomic_write_json(args.out, {"repeats": args.repeats, "cpu_count": os.cpu_count(), "results": results})


if __name__ == "__main__":
    main()
