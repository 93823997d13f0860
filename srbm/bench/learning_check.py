"""Do two trainings learn alike? Their mean-episode-length curves side by side, with the noise.

    python -m srbm.bench.learning_check OLD/metrics.csv NEW/metrics.csv [--labels old new] [--out F.png] [--json F]
        [--replicate R1/metrics.csv R2/metrics.csv ...]

Per iteration (same env steps on both sides) it reports both curves' mean episode length and
return, and two noise estimates with a verdict under each:

* **jitter** (always): the standard deviation of each curve's residual about its 3-iteration
  running mean, pooled over both curves. "Agree" when the mean difference over the run is within
  2 standard errors (jitter x sqrt(2 / iterations)). This counts the iteration-to-iteration
  noise only: a learning curve also wanders (a run that is ahead stays ahead for a while), so it
  understates how far two runs of one code drift apart.
* **replicates** (``--replicate A B``, repeatable): pairs of runs of *one* code that share a
  checkpoint and then went on independently (e.g. the same run resumed twice from it). The
  spread is the root mean square of their differences over the iterations after the fork (the
  first iteration where they differ), pooled over the pairs: how far the same code's curve
  lands from itself. "Agree" when the two codes' curves differ by no more than the same code
  does: the root mean square of their difference at most 2 x the replicate spread (one pair of
  runs against a few pairs: under the same algorithm the ratio of the two is near 1, with a wide
  scatter) and no iteration's difference beyond 4 x the spread. On random-walk curves forked like
  the runs they judge, with 3 replicate pairs, this calls the same algorithm "different" 5 % of
  the time; it is a loose check: an offset of 2 x the spread is caught only a third of the time
  (one pair of runs cannot do better; more seeds can).

Writes the plot (PNG) and the numbers (JSON).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from srbm.io import atomic_write_json

KEYS = ("mean_episode_length", "mean_return")


def read(path: str | Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = {"env_steps": np.array([float(r["env_steps"]) for r in rows])}
    for key in (*KEYS, "steps_per_s", "wall_time_s"):
        out[key] = np.array([float(r[key]) if r.get(key) not in (None, "") else math.nan for r in rows])
    return out


def noise(curve: np.ndarray) -> float:
    if curve.size < 4:
        return math.nan
    kernel = np.ones(3) / 3
    smooth = np.convolve(curve, kernel, mode="valid")
    return float(np.std(curve[1:-1] - smooth))


def replicate_differences(pairs: list[tuple[dict, dict]], key: str) -> np.ndarray:
    """The differences of each replicate pair at ``key`` after its fork, all pairs together."""
    out = []
    for x, y in pairs:
        n = min(len(x[key]), len(y[key]))
        if n == 0 or not np.allclose(x["env_steps"][:n], y["env_steps"][:n]):
            raise SystemExit("a replicate pair must log the same env steps per iteration")
        diff = y[key][:n] - x[key][:n]
        forked = np.flatnonzero(diff != 0)
        if forked.size:
            out.append(diff[forked[0]:])
    return np.concatenate(out) if out else np.zeros(0)


def compare(a: dict, b: dict, replicates: list[tuple[dict, dict]] = ()) -> dict:
    n = min(len(a["env_steps"]), len(b["env_steps"]))
    if n == 0 or not np.allclose(a["env_steps"][:n], b["env_steps"][:n]):
        raise SystemExit("the two runs must log the same env steps per iteration")
    out = {"iterations": n, "env_steps": a["env_steps"][:n].tolist()}
    for key in KEYS:
        x, y = a[key][:n], b[key][:n]
        sigma = float(np.sqrt(np.nanmean([noise(x) ** 2, noise(y) ** 2])))
        diff = y - x
        mean_diff = float(np.nanmean(diff))
        se = sigma * math.sqrt(2.0 / n)
        out[key] = {"a": x.tolist(), "b": y.tolist(), "noise_std": sigma, "mean_difference": mean_diff,
                    "standard_error": se, "max_abs_difference": float(np.nanmax(np.abs(diff))),
                    "agree": bool(abs(mean_diff) <= 2 * se + 1e-12)}
        rep = replicate_differences(list(replicates), key)
        if rep.size:
            spread = float(np.sqrt(np.nanmean(rep ** 2)))
            rms = float(np.sqrt(np.nanmean(diff ** 2)))
            out[key]["replicates"] = {
                "pairs": len(replicates), "differences": rep.tolist(), "spread": spread,
                "rms_difference": rms, "max_abs_replicate_difference": float(np.nanmax(np.abs(rep))),
                "agree": bool(rms <= 2 * spread and float(np.nanmax(np.abs(diff))) <= 4 * spread)}
    out["steps_per_s"] = {"a": float(np.nanmedian(a["steps_per_s"][:n])), "b": float(np.nanmedian(b["steps_per_s"][:n]))}
    return out


def plot(result: dict, labels, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from srbm.viz.plots import save_figure

    steps = np.array(result["env_steps"]) / 1e6
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    for ax, key, title in zip(axes, KEYS, ("mean episode length (steps)", "mean return")):
        for side, label, style in (("a", labels[0], "-o"), ("b", labels[1], "-s")):
            ax.plot(steps, result[key][side], style, ms=3, label=label)
        ax.set_xlabel("env steps (millions)")
        rep = result[key].get("replicates")
        ax.set_title(f"{title}\njitter std {result[key]['noise_std']:.2g}"
                     + (f", replicate spread {rep['spread']:.2g}" if rep else ""), fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend()
    ax = axes[2]
    key = KEYS[0]
    diff = np.array(result[key]["b"]) - np.array(result[key]["a"])
    ax.axhline(0.0, color="k", lw=0.8)
    rep = result[key].get("replicates")
    if rep:
        for k, alpha in ((3, 0.12), (1, 0.25)):
            ax.axhspan(-k * rep["spread"], k * rep["spread"], color="tab:green", alpha=alpha, lw=0,
                       label=f"±{k}× same-code replicate spread")
    ax.plot(steps, diff, "-o", ms=3, color="tab:red", label=f"{labels[1]} − {labels[0]}")
    ax.set_xlabel("env steps (millions)")
    ax.set_title("difference of the mean episode length", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)       # atomic
    plt.close(fig)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--labels", nargs=2, default=("a", "b"))
    parser.add_argument("--out", default=None, help="PNG of the two curves")
    parser.add_argument("--json", default=None)
    parser.add_argument("--replicate", nargs=2, action="append", default=[], metavar=("A", "B"),
                        help="two metrics CSVs of one code forked from a shared checkpoint (repeatable)")
    args = parser.parse_args(argv)
    replicates = [(read(x), read(y)) for x, y in args.replicate]
    result = compare(read(args.a), read(args.b), replicates)
    result["labels"] = list(args.labels)
    result["replicate_files"] = [list(pair) for pair in args.replicate]
    for key in KEYS:
        r = result[key]
        print(f"{key}: mean difference {r['mean_difference']:+.3g} (standard error {r['standard_error']:.3g}, "
              f"jitter std {r['noise_std']:.3g}), max |difference| {r['max_abs_difference']:.3g} -> "
              f"{'agree' if r['agree'] else 'DIFFER'} within the jitter")
        rep = r.get("replicates")
        if rep:
            print(f"{key}: rms difference {rep['rms_difference']:.3g}, replicate spread {rep['spread']:.3g} "
                  f"({len(rep['differences'])} differences of {rep['pairs']} same-code pairs, max "
                  f"{rep['max_abs_replicate_difference']:.3g}) -> {'agree' if rep['agree'] else 'DIFFER'} "
                  "within the replicate spread")
    print(f"median steps/s: {args.labels[0]} {result['steps_per_s']['a']:.0f}, {args.labels[1]} "
          f"{result['steps_per_s']['b']:.0f}")
    if args.out:
        plot(result, args.labels, Path(args.out))
    if args.json:
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    main()
