"""Where the feasible set ends: `python -m srbm.bench.feasible_set [--out docs/torque_aware_to]`.

Each request (a spin jump of given height and yaw, a 90° turn at a given speed) is solved cold
under each constraint arm -- ``torque_aware`` (the default set, with ``motor_torque`` and
``stance_yaw``) and ``today`` (both dropped: the TO before issue 26) -- then retargeted to Cassie and judged by the
full-body verdict, as ``python -m srbm maneuver=...`` does. Its outcome is one of

* ``feasible``: converged and the verdict accepts it;
* ``refused_by_verdict``: converged, but Cassie cannot follow it (the verdict's reason);
* ``infeasible``: IPOPT proves the constraints admit nothing (refused up front);
* ``not_converged``: IPOPT stopped otherwise (the ``--max-iter`` limit, 500 by default, or a
  restoration failure).

Writes ``feasible_set.json`` (every row: outcome, reason, iterations, solve and build time, the
verdict's ``max_torque_ratio``), ``feasible_set.md`` (the tables) and ``feasible_set.png``
(outcome maps, one panel per arm) into ``--out``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from srbm.io import atomic_write_json, atomic_write_text

# per arm: the overrides of every request ("any") and of one maneuver's (the spin jump's constraint
# set brings stance_yaw, conf/maneuver/spin_jump.yaml)
ARMS = {"today": {"any": ["~constraints.motor_torque"], "spin_jump": ["~constraints.stance_yaw"]},
        "torque_aware": {}}


def arm_overrides(arm: dict, maneuver: str) -> list[str]:
    """The overrides an arm (a value of :data:`ARMS`) asks of a request for ``maneuver``."""
    return list(arm.get("any", [])) + list(arm.get(maneuver, []))
HEIGHTS = (1.0, 1.1, 1.2, 1.3, 1.4)
YAWS = (90, 180, 270, 360)
TURN_SPEEDS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.25, 3.5)
OUTCOMES = ("feasible", "refused_by_verdict", "infeasible", "not_converged")


def requests(heights=HEIGHTS, yaws=YAWS, speeds=TURN_SPEEDS) -> list[dict]:
    out = [{"maneuver": "spin_jump", "height": h, "yaw": y,
            "overrides": ["maneuver=spin_jump", f"height={h}", f"yaw={y}"]} for y in yaws for h in heights]
    out += [{"maneuver": "turn", "speed": s, "overrides": ["maneuver=turn", f"speed={s}"]} for s in speeds]
    return out


_FULLBODY: dict = {}


def _fullbody_step(cfg):
    """One full-body step (model and IK problem) per model file for the whole sweep, each request
    retargeted from the standing pose as a lone ``python -m srbm maneuver=...`` is."""
    from srbm.tasks.fullbody import FullBodyStep

    key = cfg.robot.get("mjcf")
    if key not in _FULLBODY:
        _FULLBODY[key] = FullBodyStep(cfg)
    step = _FULLBODY[key]
    step.last_qpos = None
    return step


def solve_request(overrides: list[str]) -> dict:
    """One cold solve, retargeting and verdict; the row's outcome and numbers."""
    from srbm.config import compose
    from srbm.tasks.maneuver_config import build_problem
    from srbm.to.verify import verify, worst_violation

    cfg = compose(overrides)
    t0 = time.perf_counter()
    problem = build_problem(cfg)
    build = time.perf_counter() - t0
    result = problem.solve()
    row = {"status": result.status, "iterations": int(result.iterations), "solve_s": round(result.solve_time, 3),
           "build_s": round(build, 3), "max_torque_ratio": None, "reason": None}
    if not result.converged:
        row["outcome"] = "infeasible" if result.status == "Infeasible_Problem_Detected" else "not_converged"
        row["reason"] = result.status
        return row
    row["check_violation"] = worst_violation(verify(result.trajectory))
    _, verdict = _fullbody_step(cfg).apply(result.trajectory)
    row["max_torque_ratio"] = round(float(verdict["max_torque_ratio"]), 4)
    row["outcome"] = "feasible" if verdict["feasible"] else "refused_by_verdict"
    row["reason"] = verdict["reason"]
    return row


def run(arms=ARMS, reqs=None, max_iter: int = 500, log=print) -> list[dict]:
    rows = []
    reqs = reqs if reqs is not None else requests()
    for i, req in enumerate(reqs):
        for arm, extra in arms.items():   # arms alternate per request: they share the machine's load
            row = {"arm": arm, **{k: v for k, v in req.items() if k != "overrides"},
                   **solve_request(req["overrides"] + arm_overrides(extra, req["maneuver"])
                                   + [f"solver.ipopt.max_iter={max_iter}"])}
            rows.append(row)
            log(f"[{i + 1}/{len(reqs)}] {arm:12s} {' '.join(req['overrides']):38s} {row['outcome']:18s} "
                f"iters {row['iterations']:4d} solve {row['solve_s']:7.2f} s  torque {row['max_torque_ratio']}  "
                f"{row['reason'] or ''}", flush=True)
    return rows


SYMBOL = {"feasible": "✓", "refused_by_verdict": "✗ verdict", "infeasible": "∅ infeasible", "not_converged": "… no conv."}


def _cell(row: dict) -> str:
    ratio = f" {row['max_torque_ratio']:.2f}" if row["max_torque_ratio"] is not None else ""
    return SYMBOL[row["outcome"]] + ratio


def tables(rows: list[dict]) -> str:
    lines = []
    for arm in dict.fromkeys(r["arm"] for r in rows):
        spins = [r for r in rows if r["arm"] == arm and r["maneuver"] == "spin_jump"]
        heights = sorted({r["height"] for r in spins})
        lines += [f"**{arm}**: spin jumps (cell: outcome, the verdict's largest motor torque ratio)", "",
                  "| yaw \\ height | " + " | ".join(f"{h:g} m" for h in heights) + " |",
                  "| --- |" + " --- |" * len(heights)]
        for yaw in sorted({r["yaw"] for r in spins}):
            cells = {r["height"]: _cell(r) for r in spins if r["yaw"] == yaw}
            lines.append(f"| {yaw}° | " + " | ".join(cells.get(h, "") for h in heights) + " |")
        turns = [r for r in rows if r["arm"] == arm and r["maneuver"] == "turn"]
        if turns:
            lines += ["", "| turn at speed | " + " | ".join(f"{r['speed']:g} m/s" for r in turns) + " |",
                      "| --- |" + " --- |" * len(turns),
                      "| outcome | " + " | ".join(_cell(r) for r in turns) + " |"]
        counts = {o: sum(r["outcome"] == o for r in rows if r["arm"] == arm) for o in OUTCOMES}
        lines += ["", ", ".join(f"{o}: {n}" for o, n in counts.items()), ""]
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    from srbm.viz.plots import save_figure

    colours = ["#2a9d3f", "#d1495b", "#6c757d", "#f4a259"]
    arms = list(dict.fromkeys(r["arm"] for r in rows))
    fig, axes = plt.subplots(1, len(arms), figsize=(5.2 * len(arms), 4.4), squeeze=False)
    for ax, arm in zip(axes[0], arms):
        spins = [r for r in rows if r["arm"] == arm and r["maneuver"] == "spin_jump"]
        heights, yaws = sorted({r["height"] for r in spins}), sorted({r["yaw"] for r in spins})
        grid = [[OUTCOMES.index(next(r["outcome"] for r in spins if r["height"] == h and r["yaw"] == y))
                 for h in heights] for y in yaws]
        ax.imshow(grid, cmap=ListedColormap(colours), vmin=-0.5, vmax=3.5, origin="lower", aspect="auto")
        for i, y in enumerate(yaws):
            for j, h in enumerate(heights):
                r = next(r for r in spins if r["height"] == h and r["yaw"] == y)
                if r["max_torque_ratio"] is not None:
                    ax.text(j, i, f"{r['max_torque_ratio']:.2f}", ha="center", va="center", fontsize=8, color="white")
        ax.set_xticks(range(len(heights)), [f"{h:g}" for h in heights])
        ax.set_yticks(range(len(yaws)), [f"{y}°" for y in yaws])
        ax.set_xlabel("spin jump apex height (m)")
        ax.set_ylabel("yaw")
        ax.set_title(f"{arm} (numbers: verdict's max torque ratio)", fontsize=10)
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in colours]
    fig.legend(handles, [o.replace("_", " ") for o in OUTCOMES], loc="lower center", ncol=4, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m srbm.bench.feasible_set", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="outputs/bench/feasible_set")
    ap.add_argument("--heights", type=float, nargs="*", default=list(HEIGHTS))
    ap.add_argument("--yaws", type=int, nargs="*", default=list(YAWS))
    ap.add_argument("--speeds", type=float, nargs="*", default=list(TURN_SPEEDS))
    ap.add_argument("--arms", nargs="*", default=list(ARMS), choices=list(ARMS))
    ap.add_argument("--max-iter", type=int, default=500, help="IPOPT iterations before a request counts as not converged")
    args = ap.parse_args(argv)
    out = Path(args.out)
    rows = run({a: ARMS[a] for a in args.arms}, requests(args.heights, args.yaws, args.speeds), args.max_iter)
    atomic_write_json(out / "feasible_set.json", {"command": "python -m srbm.bench.feasible_set", "max_iter": args.max_iter,
                                                  "rows": rows})
    atomic_write_text(out / "feasible_set.md", tables(rows) + "\n")
    plot(rows, out / "feasible_set.png")
    print(tables(rows))
    print(f"wrote {out}/feasible_set.{{json,md,png}}")


if __name__ == "__main__":
    main()
