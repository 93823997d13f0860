"""How much friction a policy's running asks of the floor, against what its reference asks.

    python -m srbm.bench.friction_demand policies/run_robust.pt --speeds 1.0,2.0,3.0 --friction 1.0 \
        --out demand.json --plot demand.png [OVERRIDE ...]

For each speed, ``--episodes`` randomized episodes (the paper's randomization, the floor's
friction fixed at ``--friction``; the policy's deterministic actions, as ``task=robustness``
runs them) and, over every policy step where a foot carries more than ``--min-force`` N, the
ratio |F_xy| / F_z of the floor's net force on that foot (the friction coefficient the step
needs). The same ratio is read from the reference's SRBM foot forces at the same steps, where
the reference's foot is in stance. Printed and written: the ratio's median, 95th and 99th
percentiles and largest value, and the share of stance samples at or above ``--floor`` (default
0.25, the robustness table's low-friction floor; run at that friction, the share whose foot is
at the cone, i.e. slides). The robot's samples are also split into each stance's first (the
touch-down, within one policy step of it) and the rest, to tell impacts from the stance's own
push. If the robot asks for much more than its reference at ample friction, the low-friction
falls come from the robot, not from the reference; if the two match, a reference solved with a
tighter friction cone (``constraints.friction_cone.mu``) is the remedy. OVERRIDEs are the app's
(``env/sim=paper`` is the default here).

The forces are the floor's net contact force on each foot at the end of each policy step (one
MuJoCo step's, not an average over the step), so the statistics sample the stance phases.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

STATS = ("median", "p95", "p99", "max", "above_floor")
# the samples: every loaded stance foot of the robot, split into each stance's first sample (the
# touch-down, within one policy step of it) and the rest, and the reference's stance feet
WHO = ("robot", "robot_touchdown", "robot_later", "reference")
# a sample counts as at or above the floor from this share of it: at the floor's own friction the
# ratio saturates there (the foot slides), within MuJoCo's solver tolerance
SATURATED = 0.98


def ratio_stats(ratios: np.ndarray, floor: float) -> dict[str, float]:
    """The summary of one set of |F_xy| / F_z samples (NaN where there are none)."""
    r = np.asarray(ratios, dtype=float)
    if r.size == 0:
        return {k: float("nan") for k in STATS} | {"samples": 0}
    return {"median": float(np.median(r)), "p95": float(np.percentile(r, 95)), "p99": float(np.percentile(r, 99)),
            "max": float(r.max()), "above_floor": float((r >= SATURATED * floor).mean()), "samples": int(r.size)}


def stance_ratios(force: np.ndarray, stance: np.ndarray, min_force: float) -> np.ndarray:
    """|F_xy| / F_z of the feet of ``force`` (..., 3) in ``stance`` (the same leading shape, bool)
    carrying more than ``min_force`` N upwards."""
    from srbm.env.rewards import foot_friction_ratio

    ratio, loaded = foot_friction_ratio(force, min_force)
    return ratio[np.asarray(stance, dtype=bool) & loaded]


def measure(checkpoint: str, speeds: list[float], friction: float, episodes: int, steps: int, seed: int,
            min_force: float, overrides: list[str]) -> dict:
    """Every speed's robot and reference samples (see the module docstring)."""
    from srbm.bench.policy_episodes import PolicyEpisodes

    policy = PolicyEpisodes(checkpoint, [*overrides,
                                         f"randomization.terms.ground_friction.params.range=[{friction},{friction}]"])
    out = {"checkpoint": str(checkpoint), "env_steps": policy.env_steps, "friction": float(friction),
           "min_force": float(min_force), "episodes": int(episodes), "steps": int(steps), "speeds": {}}
    for speed in speeds:
        robot, touchdown, reference = [], [], []
        loaded_before = np.zeros((int(episodes), 2), dtype=bool)

        def sample(base, alive: np.ndarray) -> None:
            s = base.last_state
            loaded = s.foot_grf[..., 2] > float(min_force)
            first = loaded & ~loaded_before          # a stance's first sample: touched down in the last step
            loaded_before[:] = loaded
            grf = s.foot_grf[alive]
            robot.append(stance_ratios(grf, ~first[alive], min_force))
            touchdown.append(stance_ratios(grf, first[alive], min_force))
            ref_force = np.asarray(s.ref["foot_force"])[alive]
            ref_contact = np.asarray(s.ref["contact"])[alive] > 0.5
            reference.append(stance_ratios(ref_force, ref_contact, min_force))

        first = policy.run_episodes(speed, episodes, steps, seed, sample)
        out["speeds"][f"{speed:g}"] = {
            "robot": np.concatenate(robot + touchdown) if robot else np.zeros(0),
            "robot_touchdown": np.concatenate(touchdown) if touchdown else np.zeros(0),
            "robot_later": np.concatenate(robot) if robot else np.zeros(0),
            "reference": np.concatenate(reference) if reference else np.zeros(0),
            "survived": float(np.mean(first.lengths >= int(steps))),
        }
    return out


def summary(measured: dict, floor: float) -> dict:
    """``measured`` with each speed's samples replaced by their statistics (JSON-ready)."""
    out = {k: v for k, v in measured.items() if k != "speeds"} | {"floor": float(floor), "speeds": {}}
    for speed, cell in measured["speeds"].items():
        out["speeds"][speed] = {"survived": cell["survived"]} | {who: ratio_stats(cell[who], floor) for who in WHO}
    return out


def table(result: dict) -> str:
    lines = [f"friction demand |F_xy|/F_z at floor friction {result['friction']:g} "
             f"(stance samples above {result['min_force']:g} N; >floor: the share at or above {result['floor']:g})",
             f"{'speed':>6} {'survived':>9} {'':>16} {'median':>7} {'p95':>7} {'p99':>7} {'max':>7} {'>floor':>7}"]
    for speed, cell in result["speeds"].items():
        for who in WHO:
            s = cell[who]
            lead = f"{speed:>6} {cell['survived']:>9.0%}" if who == WHO[0] else " " * 16
            lines.append(f"{lead} {who.replace('_', ' '):>16} {s['median']:7.3f} {s['p95']:7.3f} {s['p99']:7.3f} {s['max']:7.3f} "
                         f"{s['above_floor']:7.1%}")
    return "\n".join(lines)


def plot(measured: dict, floor: float, path: Path) -> Path:
    """One panel per speed: the robot's and the reference's ratio distributions, the floor marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = measured["speeds"]
    fig, axes = plt.subplots(1, len(cells), figsize=(4.0 * len(cells), 3.2), sharey=True, squeeze=False)
    bins = np.linspace(0.0, 0.8, 41)
    for ax, (speed, cell) in zip(axes[0], cells.items()):
        total = max(cell["robot"].size, 1)
        for who, colour, label in (("reference", "0.45", "reference"), ("robot_later", "tab:blue", "robot, in stance"),
                                   ("robot_touchdown", "tab:orange", "robot, at touch-down")):
            r = np.clip(cell[who], 0.0, bins[-1])        # the last bin holds everything above it
            if r.size:
                share = 1.0 / (r.size if who == "reference" else total)
                ax.hist(r, bins=bins, weights=np.full(r.size, share), histtype="step", lw=1.8,
                        color=colour, label=f"{label} (p95 {np.percentile(cell[who], 95):.2f})")
        ax.axvline(floor, color="tab:red", ls="--", lw=1.2, label=f"floor μ = {floor:g}")
        ax.set_yscale("log")                             # the tails are the point
        ax.set_ylim(1e-3, 1.0)
        ax.set_title(f"{speed} m/s, survived {cell['survived']:.0%}")
        ax.set_xlabel("|F_xy| / F_z per stance foot (last bin: ≥ 0.8)")
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel("share of the stance samples")
    fig.suptitle(f"friction demand at floor friction {measured['friction']:g} ({Path(measured['checkpoint']).name})")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _speeds(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: comma-separated speeds in m/s") from None
    if not values:
        raise argparse.ArgumentTypeError("no speeds")
    return values


def main(argv=None) -> int:
    from srbm.bench.policy_episodes import add_arguments, check_arguments, run_main

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap, episodes=10)
    ap.add_argument("--speeds", type=_speeds, default=[1.0, 2.0, 3.0], help="commanded speeds, m/s")
    ap.add_argument("--friction", type=float, default=1.0, help="the floor's friction in every episode")
    ap.add_argument("--floor", type=float, default=0.25, help="the friction the shares above are counted against")
    a = ap.parse_args(argv)
    check_arguments(ap, a)
    if not a.friction > 0 or not a.floor > 0:
        ap.error("--friction and --floor must be > 0")
    return run_main(ap, a, lambda: measure(a.checkpoint, a.speeds, a.friction, a.episodes, a.steps, a.seed,
                                           a.min_force, a.overrides),
                    lambda m: summary(m, a.floor), table, lambda m, path: plot(m, a.floor, path), "friction_demand")


if __name__ == "__main__":
    raise SystemExit(main())
