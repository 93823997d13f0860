"""What a speed step asks of the robot, drawn: the reference through a commanded step, ramped
through steady gaits (``env/command=ramp``) against spliced through the TO's speed change
(``env/command=speed_changes``). The command: srbm/bench/speed_step.py.

For each env, from its start (the step asked for ``at`` s in): the reference's forward CoM speed
and the speed the robot is told, the CoM height, and the forward distance from the CoM to the
stance foot (ahead of the CoM: braking). Only the references are advanced
(:meth:`srbm.env.locomotion_env.LocomotionEnv.preview_step`), no policy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MODES = {"ramp": "ramp of steady gaits (env/command=ramp)", "speed_changes": "TO speed change (env/command=speed_changes)"}


def reference_trace(env, goal: float, at: float, duration: float) -> dict[str, np.ndarray]:
    """Robot 0's reference over ``duration`` s, its goal stepped to ``goal`` at ``at`` s."""
    env.reset()
    out = {k: [] for k in ("t", "vx", "told", "z", "foot_dx")}
    while env.episode_time[0] < duration:
        if env.episode_time[0] <= at < env.episode_time[0] + env.policy_dt:
            env.commands.request(0, goal)
        env.preview_step()
        ref = env.reference_at()
        stance = np.flatnonzero(ref["contact"][0]) if "contact" in ref else np.array([])
        dx = ref["foot_pos"][0, stance, 0] - ref["p"][0, 0] if stance.size else np.array([np.nan])
        out["t"].append(float(env.episode_time[0]))
        out["vx"].append(float(ref["v"][0, 0]))
        out["told"].append(float(env.commanded_speed[0]))
        out["z"].append(float(ref["p"][0, 2]))
        out["foot_dx"].append(float(np.max(dx)))
    return {k: np.asarray(v) for k, v in out.items()}


def plot(traces: dict[str, dict[str, np.ndarray]], start: float, goal: float, at: float, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    colours = {"ramp": "tab:blue", "speed_changes": "tab:orange"}
    for mode, tr in traces.items():
        c = colours.get(mode)
        axes[0].plot(tr["t"], tr["vx"], color=c, label=f"reference, {MODES[mode]}")
        axes[0].plot(tr["t"], tr["told"], color=c, ls="--", lw=1, label=f"told command, {mode}")
        axes[1].plot(tr["t"], tr["z"], color=c)
        axes[2].plot(tr["t"], tr["foot_dx"], color=c)
    for ax in axes:
        ax.axvline(at, color="0.6", lw=0.8)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("forward speed [m/s]")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[1].set_ylabel("CoM height [m]")
    axes[2].set_ylabel("stance foot ahead of CoM [m]")
    axes[2].axhline(0.0, color="0.3", lw=0.8)
    axes[2].set_xlabel("episode time [s]")
    fig.suptitle(f"the reference through a commanded step {start:g} -> {goal:g} m/s at {at:g} s")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out
