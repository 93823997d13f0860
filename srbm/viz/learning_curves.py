"""The paper's fig. 7, with the evaluation criterion beside it (``task=compare``, aggregated by
:func:`srbm.rl.compare.aggregate`): mean training episode length against environment steps per
arm, and the periodic evaluation's pooled survival (``stability.csv``) against the same steps."""

from __future__ import annotations

from pathlib import Path

COLORS = ("tab:blue", "tab:green", "tab:orange", "tab:red", "tab:purple", "tab:brown")


def plot_learning_curves(path: Path, curves, means, result, episode_steps: int,
                         title: str = "Mean training episode length (paper fig. 7)",
                         paper_marks=()) -> None:
    """Left: the training curves, each seed thin and the mean over seeds bold (the baseline
    dashed), from 0 to the ``episode_steps`` maximum; each arm's steps to stable under the
    training-curve criterion dotted. Right: each evaluation's pooled survival, the criterion's
    survival dashed and each arm's steps to stable under it dotted. ``curves``: arm -> seed ->
    columns of its metrics.csv; ``means``: arm -> (env_steps, mean length over seeds);
    ``result``: the aggregate; ``paper_marks``: (label, env steps) pairs drawn grey on both, e.g.
    the paper's reported steps to stable."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from srbm.viz.plots import save_figure

    fig, (train, evals) = plt.subplots(1, 2, figsize=(11.0, 4.0), dpi=150)
    baseline = result.get("baseline")
    for k, (arm, runs) in enumerate(curves.items()):
        color = COLORS[k % len(COLORS)]
        entry = result["arms"].get(arm, {})
        style = "--" if arm == baseline else "-"
        label = arm.replace("_", "-")
        for c in runs.values():
            train.plot(c["env_steps"], c["mean_episode_length"], color=color, alpha=0.3, linewidth=0.8)
        if arm in means:
            steps, mean = means[arm]
            train.plot(steps, mean, color=color, linewidth=2.0, linestyle=style, label=f"{label} (mean of {len(runs)})")
            stable = entry.get("mean_curve_steps_to_stable")
            if stable is not None:
                train.axvline(stable, color=color, linestyle=":", linewidth=1.2)
                train.annotate(f"{stable / 1e6:.1f} M", (stable, 0.42 * episode_steps), color=color, fontsize=7,
                               rotation=90, ha="right", va="bottom")
        for seed, rows in entry.get("stability_evaluations", {}).items():
            if rows:
                steps, survival = zip(*rows)
                evals.plot(steps, survival, color=color, linestyle=style, marker="o", markersize=3, linewidth=1.2,
                           label=f"{label} seed {seed}")
            stable = entry.get("steps_to_stable_eval", {}).get(seed)
            if stable is not None:
                evals.axvline(stable, color=color, linestyle=":", linewidth=1.2)
                evals.annotate(f"{stable / 1e6:.1f} M", (stable, 0.42), color=color, fontsize=7, rotation=90,
                               ha="right", va="bottom")
    crit = result.get("stability_criterion", {})
    if crit:
        evals.axhline(float(crit["survival"]), color="0.4", linestyle="--", linewidth=1.0,
                      label=f"stable: {crit['consecutive']} in a row >= {float(crit['survival']):.2f}")
    for ax in (train, evals):
        for k, (label, steps) in enumerate(paper_marks):
            ax.axvline(float(steps), color="0.55", linestyle="-.", linewidth=1.0,
                       label=", ".join(m[0] for m in paper_marks) if k == 0 else None)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    train.axhline(episode_steps, color="0.4", linestyle="--", linewidth=1.0, label=f"maximum ({episode_steps})")
    if result.get("threshold") is not None:
        train.axhline(float(result["threshold"]), color="0.4", linestyle=":", linewidth=1.0,
                      label=f"stable: {result['consecutive']} in a row >= {float(result['threshold']):.0f}")
    train.set_ylim(0, episode_steps * 1.08)
    train.set_ylabel("mean episode length [steps]")
    train.set_title(title, fontsize=10)
    train.legend(loc="lower right", fontsize=7)
    evals.set_ylim(0, 1.05)
    evals.set_ylabel("evaluation survival (pooled)")
    evals.set_title("periodic evaluation on the training sim (stability.csv)", fontsize=10)
    evals.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=150)
    plt.close(fig)
