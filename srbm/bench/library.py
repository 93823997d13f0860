"""Warm vs cold library sweep: `python -m srbm.bench.library [library=run_speeds] [solver=ipopt_fast] [...overrides]`.

Builds the sweep's problem once, then solves every entry twice in the same process: cold
(each from the maneuver's own initial guess) and warm (each from its converged neighbour,
retried cold on failure, as `task=library` does), each entry with the library's duration
schedule (`library.durations`) and the configured objective, as `task=library` does. Prints
total iterations, iterations per entry, solver time (the solves alone), wall time of both
and their ratios; writes outputs/bench/library_<name>.json (`bench.out=PATH` elsewhere).
:func:`sweep` is also what `python -m srbm.bench.solve --libraries` times per backend.
"""

from __future__ import annotations

import os
import sys
import time

from srbm.io import atomic_write_json


def library_problem(overrides: list[str]):
    """``(cfg, problem, param, values, durations)`` of a library config (solver objects built)."""
    from omegaconf import OmegaConf

    from srbm.config import compose
    from srbm.config import register_configs
    from srbm.library_build import sweep_values
    from srbm.tasks.maneuver_config import build_problem
    from srbm.to.problem import scheduled_durations

    register_configs()
    if not any(o.startswith("library=") for o in overrides):
        overrides = ["library=run_speeds", *overrides]
    cfg = compose(overrides)
    settings = OmegaConf.to_container(cfg.library, resolve=True)
    values = sweep_values(settings)
    problem = build_problem(cfg)
    problem.backend.prepare(False), problem.backend.prepare(True)  # solver objects outside the timings
    schedule = settings.get("durations")
    durations = [scheduled_durations(schedule, v) if schedule else None for v in values]
    return cfg, problem, cfg.library.parameter, values, durations


def sweep(problem, param: str, values, durations, warm_start: bool) -> dict:
    """Solve every entry in order, warm from the last converged one (retried cold) or all cold.

    An entry counts as converged when the solver converged and the independent check passes
    (:func:`srbm.to.verify.failures` is empty), as in a library build.
    """
    from srbm.to.verify import failures

    per_entry, fails, solve_s, t0, prev = [], [], 0.0, time.perf_counter(), None
    for v, bounds in zip(values, durations):
        r = problem.solve({param: v}, warm=prev if warm_start else None, durations=bounds)
        iters, solve_s = r.iterations, solve_s + r.solve_time
        if warm_start and not r.converged:
            r = problem.solve({param: v}, durations=bounds)
            iters, solve_s = iters + r.iterations, solve_s + r.solve_time
        per_entry.append(iters)
        if not r.converged or failures(r.trajectory):
            fails.append(v)
        else:
            prev = {"x": r.x, "lam_g": r.lam_g, "lam_x": r.lam_x}
    n = len(per_entry)
    return {"iterations": sum(per_entry), "iterations_per_entry": per_entry, "solve_s": solve_s,
            "wall_s": time.perf_counter() - t0, "failed": fails, "entries": n,
            "converged_fraction": (n - len(fails)) / n if n else 0.0}


def run(overrides: list[str]) -> dict:
    out = next((o.split("=", 1)[1] for o in overrides if o.startswith("bench.out=")), None)
    overrides = [o for o in overrides if not o.startswith("bench.out=")]
    cfg, problem, param, values, durations = library_problem(overrides)
    cold = sweep(problem, param, values, durations, False)
    warm = sweep(problem, param, values, durations, True)
    return {"library": cfg.library.name, "entries": len(values), "knots_per_mode": int(cfg.maneuver.knots),
            "solver": problem.solver_cfg, "objective": problem.objective,
            "schedule": cfg.library.get("durations") is not None, "out": out,
            "cold": cold, "warm": warm, "iteration_ratio": cold["iterations"] / max(warm["iterations"], 1),
            "time_ratio": cold["wall_s"] / warm["wall_s"]}


def main() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    res = run(sys.argv[1:])
    print(f"{res['library']}: {res['entries']} entries, N={res['knots_per_mode']}")
    for arm in ("cold", "warm"):
        r = res[arm]
        print(f"  {arm}: {r['iterations']:5d} iterations, solves {r['solve_s']:6.2f} s, wall {r['wall_s']:6.2f} s, "
              f"converged {r['converged_fraction']:.0%}, failed {r['failed']}")
        print(f"        per entry: {r['iterations_per_entry']}")
    print(f"  warm start: {res['iteration_ratio']:.1f}x fewer iterations, {res['time_ratio']:.1f}x less time")
    atomic_write_json(res.pop("out") or f"outputs/bench/library_{res['library']}.json", res)


if __name__ == "__main__":
    main()
