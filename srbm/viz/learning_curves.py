"""The paper's fig. 7: mean training episode length against environment steps, per arm
(``task=compare``, aggregated by :func:`srbm.rl.compare.aggregate`)."""

from __future__ import annotations

from pathlib import Path

COLORS = ("tab:blue", "tab:green", "tab:orange", "tab:red", "tab:purple", "tab:brown")


def plot_learning_curves(path: Path, curves, means, result, episode_steps: int,
                         title: str = "Mean training episode length (paper fig. 7)") -> None:
    """Left: the paper's view (0 to the 250-step maximum). Right: the same curves zoomed to their
    own range, so that arms far below the maximum can still be told apart. ``curves``: arm ->
    seed -> columns of its metrics.csv; ``means``: arm -> (env_steps, mean length over seeds);
    ``result``: the aggregate (its ``mean_curve_steps_to_stable`` per arm are marked; the
    baseline dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from srbm.viz.plots import save_figure

    fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.8), dpi=150)
    baseline = result.get("baseline")
    for ax in axes:
        for k, (reward, runs) in enumerate(curves.items()):
            color = COLORS[k % len(COLORS)]
            for c in runs.values():
                ax.plot(c["env_steps"], c["mean_episode_length"], color=color, alpha=0.3, linewidth=0.8)
            if reward in means:
                steps, mean = means[reward]
                label = reward.replace("_", "-")
                ax.plot(steps, mean, color=color, linewidth=2.0, linestyle="--" if reward == baseline else "-",
                        label=f"{label} (mean of {len(runs)})")
                stable = result["arms"][reward].get("mean_curve_steps_to_stable")
                if stable is not None:
                    ax.axvline(stable, color=color, linestyle=":", linewidth=1.2)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    full, zoom = axes
    full.axhline(episode_steps, color="0.4", linestyle="--", linewidth=1.0, label=f"maximum ({episode_steps})")
    full.set_ylim(0, episode_steps * 1.08)
    full.set_ylabel("mean episode length [steps]")
    full.set_title(title, fontsize=10)
    full.legend(loc="upper left", fontsize=8)
    zoom.set_title("the same, zoomed to the curves", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=150)
    plt.close(fig)
