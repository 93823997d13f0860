"""Which side pushes a policy survives, by where in its gait the push finds it.

    python -m srbm.bench.push_timing policies/run_robust.pt --speed 0.5 --direction 90 --episodes 20 \
        --out push.json --plot push.png [OVERRIDE ...]

``--episodes`` randomized episodes (the paper's randomization, random gait phase at the start, the
policy's deterministic actions, as ``task=robustness`` runs them) with one push on the pelvis:
``--force`` N for ``--duration`` s from ``--time`` s, towards ``--direction`` degrees (world frame,
as the robustness table's: 90 pushes to the robot's left, from its right). For each episode:

* the foot in stance when the push begins (the one loaded above ``--min-force`` N; "both" or
  "flight" otherwise) and whether it is the foot on the side the push goes towards (the *outer*
  foot: a push to the left finds the left foot planted, and the next step must cross or wait) or
  the other (*inner*: the swing foot can step out towards the push);
* the time from the push to the next touch-down, and which foot makes it;
* the CoM's largest speed along the push's direction within 0.2 s of its start (what the push
  gave it, before a fall's own speed), and whether the episode survives.

Printed and written: survival per stance foot, and per time to the next touch-down. A policy whose
falls gather where the next step is late or must cross is held back by its gait's timing, not by
its balance.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

PUSH_WINDOW = 0.2   # s after the push's start over which the CoM speed it gave is read


def stance_at(loaded: np.ndarray) -> str:
    """``left``, ``right``, ``both`` or ``flight`` from a (2,) loaded mask (left, right)."""
    left, right = bool(loaded[0]), bool(loaded[1])
    return "both" if left and right else "left" if left else "right" if right else "flight"


def next_touchdown(loaded: np.ndarray, start: int) -> tuple[int, int] | None:
    """The first step at or after ``start`` where a foot unloaded at the step before becomes
    loaded: (step, foot), or None. ``loaded`` is (T, 2)."""
    for k in range(max(int(start), 1), len(loaded)):
        new = loaded[k] & ~loaded[k - 1]
        if new.any():
            return k, int(np.flatnonzero(new)[0])
    return None


def episode_outcome(time: np.ndarray, loaded: np.ndarray, com_vel: np.ndarray, length: int, steps: int,
                    push_time: float, direction_deg: float) -> dict:
    """One episode's record (see the module docstring) from its per-step time (T,), loaded feet
    (T, 2), CoM velocity (T, 3) and length."""
    n = int(length)
    at = int(np.searchsorted(time[:n], push_time - 1e-9))
    if at >= n:
        return {"pushed": False, "survived": n >= steps}
    towards = np.array([math.cos(math.radians(direction_deg)), math.sin(math.radians(direction_deg))])
    # the side the push goes towards: left (+y) for 90°, right for 270° (the robot runs along +x)
    outer = 0 if towards[1] > 0 else 1
    stance = stance_at(loaded[at])
    side = ("outer" if stance == ("left", "right")[outer] else "inner") if stance in ("left", "right") else stance
    nxt = next_touchdown(loaded[:n], at + 1)
    return {"pushed": True, "survived": n >= steps, "stance": stance, "side": side,
            "next_touchdown_s": None if nxt is None else float(time[nxt[0]] - time[at]),
            "next_foot": None if nxt is None else ("left", "right")[nxt[1]],
            "push_speed": float((com_vel[at:n, :2][time[at:n] < time[at] + PUSH_WINDOW] @ towards).max())}


def measure(checkpoint: str, speed: float, direction: float, force: float, duration: float, push_time: float,
            episodes: int, steps: int, seed: int, min_force: float, overrides: list[str]) -> dict:
    """Every episode's record (see the module docstring)."""
    from srbm.bench.policy_episodes import PolicyEpisodes

    policy = PolicyEpisodes(checkpoint, overrides)
    push = {"push": {"func": "push", "mode": "interval",
                     "params": {"force": float(force), "direction_deg": float(direction), "duration": float(duration),
                                "time": float(push_time)}}}
    trace = {"time": [], "loaded": [], "com_vel": []}

    def sample(base, alive: np.ndarray) -> None:
        s = base.last_state
        trace["time"].append(base.episode_time.copy())
        trace["loaded"].append(s.foot_grf[..., 2] > float(min_force))
        trace["com_vel"].append(s.com_vel.copy())

    first = policy.run_episodes(speed, episodes, steps, seed, sample, extra_terms=push, label="push_timing")
    time = np.stack(trace["time"], axis=1)           # (N, T)
    loaded = np.stack(trace["loaded"], axis=1)       # (N, T, 2)
    vel = np.stack(trace["com_vel"], axis=1)         # (N, T, 3)
    rows = [episode_outcome(time[i], loaded[i], vel[i], first.lengths[i], int(steps), push_time, direction)
            | {"end": first.reasons[i]} for i in range(int(episodes))]
    return {"checkpoint": str(checkpoint), "env_steps": policy.env_steps, "speed": float(speed),
            "direction_deg": float(direction), "force": float(force), "duration": float(duration),
            "time": float(push_time), "seed": int(seed), "steps": int(steps), "episodes": rows}


def _share(rows: list[dict]) -> str:
    return f"{sum(r['survived'] for r in rows)}/{len(rows)}" if rows else "-"


def table(result: dict, bins=(0.1, 0.2, 0.3)) -> str:
    rows = [r for r in result["episodes"] if r["pushed"]]
    lines = [f"{result['force']:g} N for {result['duration']:g} s towards {result['direction_deg']:g}° at "
             f"{result['time']:g} s, {result['speed']:g} m/s: {_share(rows)} survive",
             "by the foot in stance at the push (outer: on the side the push goes towards):"]
    for side in ("inner", "outer", "both", "flight"):
        group = [r for r in rows if r["side"] == side]
        if group:
            lines.append(f"  {side:>6}: {_share(group):>6} survive")
    lines.append("by the time from the push to the next touch-down:")
    edges = (0.0, *bins, math.inf)
    for lo, hi in zip(edges[:-1], edges[1:]):
        group = [r for r in rows if r["next_touchdown_s"] is not None and lo <= r["next_touchdown_s"] < hi]
        if group:
            label = f"{lo:.2f}-{hi:.2f} s" if math.isfinite(hi) else f">= {lo:.2f} s"
            lines.append(f"  {label:>12}: {_share(group):>6} survive")
    none = [r for r in rows if r["next_touchdown_s"] is None]
    if none:
        lines.append(f"  {'no step':>12}: {_share(none):>6} survive")
    return "\n".join(lines)


def plot(result: dict, path: Path) -> Path:
    """Each episode a point: the time from the push to the next touch-down, one row per stance
    foot at the push, filled if it survived."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in result["episodes"] if r["pushed"] and r["next_touchdown_s"] is not None]
    sides = [s for s in ("inner", "outer", "both", "flight") if any(r["side"] == s for r in rows)]
    rng = np.random.default_rng(0)
    fig, ax = plt.subplots(figsize=(6.0, 1.0 + 0.8 * len(sides)))
    for y, side in enumerate(sides):
        group = [r for r in rows if r["side"] == side]
        x = np.array([r["next_touchdown_s"] for r in group])
        ok = np.array([r["survived"] for r in group], bool)
        jitter = y + rng.uniform(-0.22, 0.22, len(group))
        ax.scatter(x[ok], jitter[ok], s=34, color="tab:green", label="survived" if y == 0 else None)
        ax.scatter(x[~ok], jitter[~ok], s=34, facecolors="none", edgecolors="tab:red", label="fell" if y == 0 else None)
    ax.set_ylim(-0.5, len(sides) - 0.5)
    ax.set_yticks(range(len(sides)))
    ax.set_yticklabels([f"{s} ({_share([r for r in rows if r['side'] == s])})" for s in sides])
    ax.set_ylabel("stance foot at the push")
    ax.set_xlabel("time from the push to the next touch-down (s)")
    ax.set_title(f"{result['force']:g} N for {result['duration']:g} s towards {result['direction_deg']:g}° at "
                 f"{result['speed']:g} m/s ({Path(result['checkpoint']).name})\n"
                 "outer: the stance foot on the side the push goes towards", fontsize=8)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    from srbm.bench.policy_episodes import add_arguments, check_arguments, run_main

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap, episodes=20)
    ap.add_argument("--speed", type=float, default=0.5, help="commanded speed, m/s")
    ap.add_argument("--direction", type=float, default=90.0, help="degrees, world frame (90: towards the left)")
    ap.add_argument("--force", type=float, default=200.0, help="N")
    ap.add_argument("--duration", type=float, default=0.1, help="s")
    ap.add_argument("--time", type=float, default=2.0, help="s into the episode")
    a = ap.parse_args(argv)
    check_arguments(ap, a)
    if a.force <= 0 or a.duration <= 0 or a.time <= 0:
        ap.error("--force, --duration and --time must be > 0")
    return run_main(ap, a, lambda: measure(a.checkpoint, a.speed, a.direction, a.force, a.duration, a.time,
                                           a.episodes, a.steps, a.seed, a.min_force, a.overrides),
                    lambda m: m, table, plot, "push_timing")


if __name__ == "__main__":
    raise SystemExit(main())
