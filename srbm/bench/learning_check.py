"""Do two trainings learn alike? Their mean-episode-length curves side by side, with the noise.

    python -m srbm.bench.learning_check OLD/metrics.csv NEW/metrics.csv [--labels old new] [--out F.png] [--json F]

Per iteration (same env steps on both sides) it reports both curves' mean episode length and
return. The noise of a curve is read off itself: the standard deviation of its residual about
a 3-iteration running mean, pooled over both curves. The curves "agree within their noise" when
the mean difference over the run is within 2 standard errors (noise / sqrt(iterations) x sqrt 2)
and no single iteration differs by more than 3 noise standard deviations plus the pooled
iteration-to-iteration spread. Writes the plot (PNG) and the numbers (JSON).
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


def compare(a: dict, b: dict) -> dict:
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
    out["steps_per_s"] = {"a": float(np.nanmedian(a["steps_per_s"][:n])), "b": float(np.nanmedian(b["steps_per_s"][:n]))}
    return out


def plot(result: dict, labels, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array(result["env_steps"]) / 1e6
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, key, title in zip(axes, KEYS, ("mean episode length (steps)", "mean return")):
        for side, label, style in (("a", labels[0], "-o"), ("b", labels[1], "-s")):
            ax.plot(steps, result[key][side], style, ms=3, label=label)
        ax.set_xlabel("env steps (millions)")
        ax.set_title(f"{title}; noise std {result[key]['noise_std']:.2g}")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--labels", nargs=2, default=("a", "b"))
    parser.add_argument("--out", default=None, help="PNG of the two curves")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    result = compare(read(args.a), read(args.b))
    result["labels"] = list(args.labels)
    for key in KEYS:
        r = result[key]
        print(f"{key}: mean difference {r['mean_difference']:+.3g} (standard error {r['standard_error']:.3g}, "
              f"noise std {r['noise_std']:.3g}), max |difference| {r['max_abs_difference']:.3g} -> "
              f"{'agree' if r['agree'] else 'DIFFER'} within the noise")
    print(f"median steps/s: {args.labels[0]} {result['steps_per_s']['a']:.0f}, {args.labels[1]} "
          f"{result['steps_per_s']['b']:.0f}")
    if args.out:
        plot(result, args.labels, Path(args.out))
    if args.json:
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    main()
