"""Warm vs cold library sweep: `python -m srbm.bench.library [library=run_speeds] [...overrides]`.

Builds the sweep's problem once, then solves every entry twice in the same process: cold
(each from the maneuver's own initial guess) and warm (each from its converged neighbour,
retried cold on failure, as `task=library` does). Prints total iterations and wall time of
both and their ratios; writes outputs/bench/library_<name>.json.
"""

from __future__ import annotations

import os
import sys
import time

from srbm.io import atomic_write_json


def run(overrides: list[str]) -> dict:
    from srbm.bench.solve import compose
    from srbm.config import register_configs
    from srbm.tasks.library import sweep_values
    from srbm.tasks.maneuver_config import build_problem
    from srbm.to.verify import failures

    register_configs()
    if not any(o.startswith("library=") for o in overrides):
        overrides = ["library=run_speeds", *overrides]
    cfg = compose(overrides)
    values = sweep_values(cfg.library)
    param = cfg.library.parameter
    problem = build_problem(cfg)
    problem._solver(False), problem._solver(True)  # compile both solver objects outside the timings

    def sweep(warm_start: bool):
        iters, fails, t0, prev = 0, [], time.perf_counter(), None
        for v in values:
            r = problem.solve({param: v}, warm=prev if warm_start else None)
            iters += r.iterations
            if warm_start and not r.converged:
                r = problem.solve({param: v})
                iters += r.iterations
            if not r.converged or failures(r.trajectory):
                fails.append(v)
            else:
                prev = {"x": r.x, "lam_g": r.lam_g, "lam_x": r.lam_x}
        return {"iterations": iters, "wall_s": time.perf_counter() - t0, "failed": fails}

    cold = sweep(False)
    warm = sweep(True)
    return {"library": cfg.library.name, "entries": len(values), "knots_per_mode": int(cfg.maneuver.knots),
            "cold": cold, "warm": warm, "iteration_ratio": cold["iterations"] / max(warm["iterations"], 1),
            "time_ratio": cold["wall_s"] / warm["wall_s"]}


def main() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    res = run(sys.argv[1:])
    print(f"{res['library']}: {res['entries']} entries, N={res['knots_per_mode']}")
    for arm in ("cold", "warm"):
        r = res[arm]
        print(f"  {arm}: {r['iterations']:5d} iterations, {r['wall_s']:6.2f} s, failed {r['failed']}")
    print(f"  warm start: {res['iteration_ratio']:.1f}x fewer iterations, {res['time_ratio']:.1f}x less time")
    atomic_write_json(f"outputs/bench/library_{res['library']}.json", res)


if __name__ == "__main__":
    main()
