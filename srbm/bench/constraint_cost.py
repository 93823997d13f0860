"""What a constraint term costs in solve time: `python -m srbm.bench.constraint_cost [--repeats 5]`.

For each of the paper's maneuvers (:data:`srbm.bench.solve.DEFAULT_CASES`) and each constraint
arm (:data:`srbm.bench.feasible_set.ARMS`: ``today`` without ``motor_torque`` and ``stance_yaw``, ``torque_aware``
the default set), the problem is built once, solved once to create the solver, then solved cold
``repeats`` times with the arms alternating, so that they share the machine's load. Prints and
writes (``--json``, default ``outputs/bench/constraint_cost.json``) per maneuver and arm: build
time, median solve time, iterations, convergence and the ratio to the first arm.
"""

from __future__ import annotations

import argparse
import statistics
import time

from srbm.io import atomic_write_json


def measure(cases: dict, arms: dict, repeats: int, log=print) -> list[dict]:
    from srbm.bench.feasible_set import arm_overrides
    from srbm.config import compose
    from srbm.tasks.maneuver_config import build_problem

    rows = []
    for name, overrides in cases.items():
        built = {}
        for arm, extra in arms.items():
            t0 = time.perf_counter()
            problem = build_problem(compose(list(overrides) + arm_overrides(extra, name)))
            built[arm] = {"problem": problem, "build_s": time.perf_counter() - t0, "times": [], "iterations": [],
                          "converged": []}
            problem.solve()
        for _ in range(repeats):
            for arm in arms:
                r = built[arm]["problem"].solve()
                built[arm]["times"].append(r.solve_time)
                built[arm]["iterations"].append(int(r.iterations))
                built[arm]["converged"].append(bool(r.converged))
        first = statistics.median(built[next(iter(arms))]["times"])
        for arm, b in built.items():
            median = statistics.median(b["times"])
            row = {"maneuver": name, "arm": arm, "build_s": round(b["build_s"], 3), "median_solve_s": round(median, 4),
                   "min_solve_s": round(min(b["times"]), 4), "iterations": statistics.median(b["iterations"]),
                   "converged": all(b["converged"]), "ratio_to_" + next(iter(arms)): round(median / first, 3)}
            rows.append(row)
            log(f"{name:15s} {arm:13s} build {row['build_s']:6.2f} s  solve {median:6.3f} s (min {row['min_solve_s']:.3f})  "
                f"iterations {row['iterations']:5.0f}  converged {row['converged']}  ratio {median / first:.2f}", flush=True)
    return rows


def main(argv=None) -> None:
    from srbm.bench.feasible_set import ARMS
    from srbm.bench.solve import DEFAULT_CASES

    ap = argparse.ArgumentParser(prog="python -m srbm.bench.constraint_cost", description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", nargs="*", default=list(DEFAULT_CASES), choices=list(DEFAULT_CASES))
    ap.add_argument("--json", default="outputs/bench/constraint_cost.json")
    args = ap.parse_args(argv)
    rows = measure({k: DEFAULT_CASES[k] for k in args.only}, ARMS, args.repeats)
    atomic_write_json(args.json, {"command": "python -m srbm.bench.constraint_cost", "repeats": args.repeats,
                                  "arms": ARMS, "rows": rows})
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
