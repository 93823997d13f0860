"""Solve-time benchmark: `python -m srbm.bench.solve [--repeats 7] [--backends ipopt,ipopt_fast] [override ...]`.

For each maneuver's default config (``--only`` picks some; extra Hydra overrides such as
``maneuver.knots=10`` apply to all) and each backend (``solver=<backend>``, conf/solver/),
the problem is compiled once, then solved cold (from the maneuver's own initial guess)
``repeats`` times, the backends alternating so that they share the machine's load. Every
solution is re-checked by the independent check (:func:`srbm.to.verify.verify`). Prints
median/min solve time, iterations, cost and the ratio to the first backend, and writes
``{"results": [{maneuver, backend, median_solve_s, iterations, cost, converged, ...}], ...}``
to ``--json`` (default ``outputs/bench/solve.json``; ``--out`` is the same flag).

``--variants`` also solves non-default heights, yaws, speeds and turn angles (:data:`VARIANTS`)
once per backend (``variants: [{maneuver, case, backend, converged, cost, ...}]``);
``--libraries run_speeds,turn_speeds,spin_heights`` builds each library's sweep in memory per
backend as ``task=library`` does (warm from the neighbour, retried cold) and times its solves
(``libraries: [{library, backend, entries, converged_fraction, solve_s, wall_s, ...}]``; the
median of up to 3 rounds, backends alternating).
``done_when`` rates the last backend against the first by issue #13's criteria.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

from srbm.io import atomic_write_json

DEFAULT_CASES = {
    "spin_jump": ["maneuver=spin_jump", "height=1.2"],
    "run": ["maneuver=run", "speed=2.0"],
    "turn": ["maneuver=turn", "speed=2.0"],
    "turn_then_turn": ["maneuver=turn_then_turn"],
}

# non-default parameters that must converge with every backend (issue #13)
VARIANTS = {
    "spin_jump": [["height=1.0"], ["height=1.4"], ["yaw=-45"], ["yaw=90"]],
    "run": [["speed=0.5"], ["speed=3.0"]],
    "turn": [["angle=45"], ["angle=-90"], ["speed=1.0"]],
}
LIBRARIES = ("run_speeds", "turn_speeds", "spin_heights")

# issue #13, "Done when": median solve time limits (s) of the new backend, and the others
TARGETS = {"spin_jump": 0.1, "run": 0.05, "turn_then_turn": 0.15}
MIN_SPEEDUP = {"spin_jump": 4.0}
COST_RTOL, CHECK_TOL, LIBRARY_SOLVE_S = 1e-4, 1e-6, {"run_speeds": 0.5}


def compose(overrides):
    from srbm.config import compose as compose_config

    return compose_config(overrides)


def build_case(overrides, backend: str) -> dict:
    """Compile one case for one backend; the solver objects are created outside the timings."""
    from srbm.tasks.maneuver_config import build_problem

    cfg = compose(list(overrides) + [f"solver={backend}"])
    t0 = time.perf_counter()
    problem = build_problem(cfg)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    problem.backend.prepare(False)
    return {"problem": problem, "cfg": cfg, "build_s": build, "solver_setup_s": time.perf_counter() - t0,
            "times": [], "iterations": [], "converged": [], "costs": [], "checks": []}


def solve_once(case: dict) -> None:
    from srbm.to.verify import verify, worst_violation

    r = case["problem"].solve()
    case["times"].append(r.solve_time)
    case["iterations"].append(r.iterations)
    check = worst_violation(verify(r.trajectory))
    case["checks"].append(check)
    case["converged"].append(bool(r.converged and check <= 1e-6))
    case["costs"].append(r.cost)


def summarise(name: str, backend: str, case: dict) -> dict:
    problem, cfg = case["problem"], case["cfg"]
    return {"maneuver": name, "backend": backend, "median_solve_s": statistics.median(case["times"]),
            "min_solve_s": min(case["times"]), "iterations": statistics.median(case["iterations"]),
            "cost": case["costs"][-1], "converged": all(case["converged"]),
            "max_check_violation": max(case["checks"]), "knots_per_mode": int(cfg.maneuver.knots),
            "modes": len(problem.maneuver.modes), "variables": problem.nlp.num_vars,
            "build_s": case["build_s"], "solver_setup_s": case["solver_setup_s"], "solve_times_s": case["times"]}


def solve_variants(backends, overrides) -> list[dict]:
    from srbm.to.verify import verify, worst_violation

    out = []
    for name, cases in VARIANTS.items():
        for case in cases:
            ref = None
            for b in backends:
                c = build_case(DEFAULT_CASES[name] + case + list(overrides), b)
                r = c["problem"].solve()
                check = worst_violation(verify(r.trajectory))
                ref = r.cost if ref is None else ref
                row = {"maneuver": name, "case": " ".join(case), "backend": b, "converged": bool(r.converged and check <= CHECK_TOL),
                       "cost": r.cost, "cost_rel_diff_vs_" + backends[0]: abs(r.cost - ref) / abs(ref),
                       "iterations": r.iterations, "solve_s": r.solve_time, "max_check_violation": check}
                out.append(row)
                print(f"{name:16s} {row['case']:12s} {b:10s} {r.solve_time:7.3f} s {r.iterations:4d} it cost {r.cost:13.6g} "
                      f"(rel {row['cost_rel_diff_vs_' + backends[0]]:.1e}) check {check:.1e} {row['converged']}", flush=True)
    return out


def time_libraries(names, backends, overrides, rounds: int = 3) -> list[dict]:
    """Each library swept ``rounds`` times per backend, the backends alternating per round;
    the median round's solver time (the solves alone) and wall time; converged over all rounds."""
    from srbm.bench.library import library_problem, sweep

    out = []
    for lib in names:
        built = {b: library_problem([f"library={lib}", f"solver={b}", *overrides]) for b in backends}
        runs = {b: [] for b in backends}
        for _ in range(max(1, rounds)):
            for b in backends:
                _, problem, param, values, durations = built[b]
                runs[b].append(sweep(problem, param, values, durations, warm_start=True))
        for b in backends:
            res = runs[b]
            row = {"library": lib, "backend": b, "entries": res[0]["entries"], "rounds": len(res),
                   "converged_fraction": min(r["converged_fraction"] for r in res),
                   "solve_s": statistics.median(r["solve_s"] for r in res),
                   "wall_s": statistics.median(r["wall_s"] for r in res),
                   "solve_s_rounds": [r["solve_s"] for r in res], "iterations": res[0]["iterations"],
                   "failed": sorted({v for r in res for v in r["failed"]})}
            out.append(row)
            print(f"library {lib:13s} {b:10s} {row['entries']:3d} entries, converged {row['converged_fraction']:6.1%}, "
                  f"solves {row['solve_s']:6.2f} s, wall {row['wall_s']:6.2f} s, {row['iterations']} iterations", flush=True)
    return out


def done_when(results, variants, libraries, backends) -> dict:
    """Issue #13's criteria for the last backend against the first (None: not measured in this run)."""
    new, ref = backends[-1], backends[0]
    by = {(r["maneuver"], r["backend"]): r for r in results}
    out = {"backend": new, "reference": ref}
    for m, limit in TARGETS.items():
        r = by.get((m, new))
        out[f"{m}_median_le_{limit}s"] = None if r is None else bool(r["median_solve_s"] <= limit)
    for m, k in MIN_SPEEDUP.items():
        r = by.get((m, new))
        out[f"{m}_speedup_ge_{k}x"] = None if r is None or new == ref else bool(r["speedup_vs_" + ref] >= k)
    rows = [r for r in results if r["backend"] == new]
    out["costs_within_1e-4"] = all(r["cost_rel_diff_vs_" + ref] <= COST_RTOL for r in rows) if rows else None
    out["checks_le_1e-6"] = all(r["max_check_violation"] <= CHECK_TOL and r["converged"] for r in results) if results else None
    out["variants_converge_all_backends"] = all(v["converged"] for v in variants) if variants else None
    libs = [r for r in libraries if r["backend"] == new]
    out["libraries_100pct"] = all(r["converged_fraction"] == 1.0 for r in libs) if libs else None
    for lib, limit in LIBRARY_SOLVE_S.items():
        r = next((r for r in libs if r["library"] == lib), None)
        out[f"{lib}_solves_le_{limit}s"] = None if r is None else bool(r["solve_s"] <= limit)
    return out


def main(argv=None) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--only", nargs="*", default=list(DEFAULT_CASES), choices=list(DEFAULT_CASES))
    parser.add_argument("--backends", default="ipopt",
                        help="comma-separated solver configs (conf/solver/): ipopt,fatrop; the first is the reference")
    parser.add_argument("--json", "--out", dest="json", default="outputs/bench/solve.json")
    parser.add_argument("--variants", action="store_true", help="also solve non-default parameters once per backend")
    parser.add_argument("--libraries", default="",
                        help=f"comma-separated libraries to sweep per backend ({','.join(LIBRARIES)}; 'all')")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for every case, e.g. maneuver.knots=10")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    libraries = list(LIBRARIES) if args.libraries.strip() == "all" else \
        [x.strip() for x in args.libraries.split(",") if x.strip()]
    unknown = sorted(set(libraries) - set(LIBRARIES))
    if unknown:
        parser.error(f"--libraries: unknown {unknown}; known: {', '.join(LIBRARIES)}")
    if not backends:
        parser.error("--backends names no solver config")
    from srbm.app import CONFIG_DIR

    known = sorted(f.stem for f in (Path(CONFIG_DIR) / "solver").glob("*.yaml"))
    missing = [b for b in backends if b not in known]
    if missing:
        parser.error(f"--backends: no solver config {missing} in conf/solver/; known: {', '.join(known)}")
    from srbm.config import register_configs

    register_configs()
    load_before = os.getloadavg()
    results = []
    print(f"{'maneuver':16s} {'backend':10s} {'N':>3s} {'vars':>5s} {'median s':>9s} {'min s':>7s} {'iters':>6s} "
          f"{'cost':>13s} {'vs ' + backends[0]:>10s} {'build s':>8s} conv")
    for name in args.only:
        cases = {b: build_case(DEFAULT_CASES[name] + args.overrides, b) for b in backends}
        for _ in range(args.repeats):
            for b in backends:
                solve_once(cases[b])
        ref = None
        for b in backends:
            res = summarise(name, b, cases[b])
            if ref is None:
                ref = res
            res["speedup_vs_" + backends[0]] = ref["median_solve_s"] / res["median_solve_s"]
            res["cost_rel_diff_vs_" + backends[0]] = abs(res["cost"] - ref["cost"]) / abs(ref["cost"])
            results.append(res)
            print(f"{name:16s} {b:10s} {res['knots_per_mode']:3d} {res['variables']:5d} {res['median_solve_s']:9.3f} "
                  f"{res['min_solve_s']:7.3f} {res['iterations']:6.0f} {res['cost']:13.6g} "
                  f"{res['speedup_vs_' + backends[0]]:9.2f}x {res['build_s'] + res['solver_setup_s']:8.2f} "
                  f"{res['converged']}", flush=True)
    variants = solve_variants(backends, args.overrides) if args.variants else []
    libs = time_libraries(libraries, backends, args.overrides, rounds=min(args.repeats, 3)) if libraries else []
    verdict = done_when(results, variants, libs, backends)
    load_after = os.getloadavg()
    print("done when (" + verdict["backend"] + " vs " + verdict["reference"] + "): " +
          ", ".join(f"{k} {v}" for k, v in verdict.items() if k not in ("backend", "reference")))
    print(f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} (1 min)")
    atomic_write_json(args.json, {"repeats": args.repeats, "backends": backends, "cpu_count": os.cpu_count(),
                                  "overrides": args.overrides, "load_average_before": list(load_before),
                                  "load_average_after": list(load_after), "results": results,
                                  "variants": variants, "libraries": libs, "done_when": verdict})


if __name__ == "__main__":
    main()
