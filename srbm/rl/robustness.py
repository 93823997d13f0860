"""A policy under disturbances: scenarios (declared event terms) crossed with commanded speeds.

    python -m srbm task=robustness checkpoint=policies/run_reference.pt env/sim=paper

A scenario (``conf/robustness/default.yaml``) is event terms of :mod:`srbm.env.randomization`
added to the run's ``randomization`` group (a term of the same name replaces the group's) and a
``grid`` of their params, ``{term: {param: [values]}}``; every combination of the grid is one
variant. Each variant x speed runs ``episodes`` randomized episodes
(:func:`srbm.rl.eval_episodes.evaluate_episodes`: the training start states, the policy's
deterministic action, every robot's first episode, cut at ``steps``). A row gives the survival
fraction (episodes that last all ``steps``), the mean episode length, the mean |v̄x - v_cmd|
and the termination reasons. :func:`plot` draws survival against each scenario's first grid
param, one line per combination of the others, pooled over the speeds.
"""

from __future__ import annotations

import copy
import itertools
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from srbm.errors import ConfigError


def variants(scenarios: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every scenario's grid expanded: ``{"scenario", "label", "values", "terms"}`` each, in order."""
    out = []
    for name, spec in dict(scenarios or {}).items():
        spec = dict(spec or {})
        unknown = set(spec) - {"terms", "grid"}
        if unknown:
            raise ConfigError(f"robustness.scenarios.{name}: unknown key {sorted(unknown)[0]!r} (terms, grid)")
        terms = copy.deepcopy(dict(spec.get("terms") or {}))
        axes = []
        for term, params in dict(spec.get("grid") or {}).items():
            if term not in terms:
                raise ConfigError(f"robustness.scenarios.{name}.grid.{term}: no term {term!r} in its terms "
                                  f"({', '.join(terms) or 'none'})")
            for param, values in dict(params or {}).items():
                values = list(values) if isinstance(values, (list, tuple)) else [values]
                if not values:
                    raise ConfigError(f"robustness.scenarios.{name}.grid.{term}.{param} is empty")
                axes.append((term, param, values))
        for combo in itertools.product(*[a[2] for a in axes]) if axes else [()]:
            t = copy.deepcopy(terms)
            values = {}
            for (term, param, _), value in zip(axes, combo):
                t[term].setdefault("params", {})[param] = value
                values[f"{term}.{param}"] = value
            label = name + "".join(f" {k.split('.', 1)[1]}={_short(v)}" for k, v in values.items())
            out.append({"scenario": name, "label": label, "values": values, "terms": t})
    return out


def _short(value: Any) -> str:
    if isinstance(value, (list, tuple)) and len(value) == 2 and value[0] == value[1]:
        return f"{value[0]:g}"
    return f"{value:g}" if isinstance(value, float) else str(value)


def scenario_randomization(base: Mapping[str, Any] | None, variant: Mapping[str, Any]) -> dict[str, Any]:
    """The run's randomization group with the variant's terms added (same name: replaced)."""
    out = copy.deepcopy(dict(base or {}))
    out["terms"] = {**dict(out.get("terms") or {}), **copy.deepcopy(dict(variant["terms"]))}
    out["name"] = f"{out.get('name', 'none')}+{variant['label']}"
    return out


def check_variants(base: Mapping[str, Any] | None, found: list[dict[str, Any]]) -> None:
    """Every variant's terms build (known funcs, params that fit their signatures): one line each."""
    from srbm.checks import check_randomization
    from srbm.env.randomization import RandomizationManager

    for v in found:
        rand = scenario_randomization(base, v)
        try:
            check_randomization(rand)
            RandomizationManager(rand)
        except (TypeError, KeyError, ValueError) as exc:
            message = exc.args[0] if exc.args else str(exc)
            raise ConfigError(f"robustness scenario {v['label']!r}: {message}") from None


def run(models, make_factory, found: list[dict[str, Any]], speeds, episodes: int, steps: int, seed: int,
        progress: bool = True) -> list[dict[str, Any]]:
    """One row per variant x speed; ``make_factory(randomization, speed)`` gives the env factory."""
    from tqdm import tqdm

    from srbm.rl.eval_episodes import evaluate_episodes

    rows = []
    cells = [(v, float(s)) for v in found for s in speeds]
    for v, speed in tqdm(cells, desc="robustness", unit="cell", disable=not progress):
        result = evaluate_episodes(models, make_factory(v, speed), speed, int(episodes), int(steps), seed=int(seed))
        rows.append({"scenario": v["scenario"], "variant": v["label"], "values": v["values"], "speed": speed,
                     **{k: result[k] for k in ("episodes", "steps", "survived_fraction", "mean_episode_length",
                                               "speed_error", "termination_reasons")}})
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table (one line per variant, one column per speed: survival, then
    the mean |v̄x - v_cmd| of all episodes)."""
    speeds = sorted({r["speed"] for r in rows})
    head = "| scenario | " + " | ".join(f"{s:g} m/s" for s in speeds) + " | all speeds |"
    lines = [head, "| --- |" + " --- |" * (len(speeds) + 1)]
    for label in dict.fromkeys(r["variant"] for r in rows):
        mine = {r["speed"]: r for r in rows if r["variant"] == label}
        cells = [f"{mine[s]['survived_fraction']:.0%} ({mine[s]['speed_error']:.2f})" if s in mine else "" for s in speeds]
        pooled = np.mean([mine[s]["survived_fraction"] for s in mine])
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {pooled:.0%} |")
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], path: Path) -> Path | None:
    """Survival against each gridded scenario's first param (pooled over speeds), one panel per
    scenario, one line per combination of its other params."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from srbm.viz.plots import save_figure

    scenarios = [s for s in dict.fromkeys(r["scenario"] for r in rows) if any(r["values"] for r in rows
                                                                            if r["scenario"] == s)]
    if not scenarios:
        return None
    fig, axes = plt.subplots(1, len(scenarios), figsize=(5 * len(scenarios), 3.8), squeeze=False)
    for ax, name in zip(axes[0], scenarios):
        mine = [r for r in rows if r["scenario"] == name]
        keys = list(mine[0]["values"])
        x_key, others = keys[0], keys[1:]
        groups: dict[tuple, dict[float, list[float]]] = {}
        for r in mine:
            x = r["values"][x_key]
            x = float(x[0]) if isinstance(x, (list, tuple)) else float(x)
            group = tuple(_short(r["values"][k]) for k in others)
            groups.setdefault(group, {}).setdefault(x, []).append(r["survived_fraction"])
        for group, points in groups.items():
            xs = sorted(points)
            label = ", ".join(f"{k.split('.', 1)[1]}={g}" for k, g in zip(others, group)) or "all"
            ax.plot(xs, [100 * np.mean(points[x]) for x in xs], "-o", ms=4, label=label)
        ax.set_xlabel(x_key.split(".", 1)[1])
        ax.set_ylabel("episodes survived (%), all speeds")
        ax.set_ylim(-5, 105)
        ax.set_title(name)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)       # atomic
    plt.close(fig)
    return path
