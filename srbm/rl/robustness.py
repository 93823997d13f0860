"""A policy under disturbances: scenarios (declared event terms) crossed with commanded speeds.

    python -m srbm task=robustness checkpoint=policies/run_reference.pt env/sim=paper

A scenario (``conf/robustness/default.yaml``) is event terms of :mod:`srbm.env.randomization`
added to the run's ``randomization`` group (a term of the same name replaces the group's), a
``grid`` of their params, ``{term: {param: [values]}}`` (every combination is one variant), and
optionally ``env`` (env settings of its own, e.g. ``{episode_steps: 1000}``), ``steps`` (its
episode length, else ``robustness.steps``) and ``speeds`` (the speeds it runs at, else
``robustness.speeds``: e.g. a step down only from the top speed). The grid's key ``env`` crosses env settings by their
dotted names instead, e.g. ``{env: {action_latency: [0.005, 0.01]}}``. Each variant x speed x seed runs ``episodes``
randomized episodes (:func:`srbm.rl.eval_episodes.evaluate_episodes`: the training start states,
the policy's deterministic action, every robot's first episode, cut at ``steps``; the seed draws
the randomization and the start states). A row gives the survival fraction (episodes that last
all ``steps``), the mean episode length, the mean |v̄x - v_goal|, the termination reasons, the
lateral offset from the reference path at the end and, where a term has a ``time`` (the
disturbance's: a push's start, a speed step's), the time to recover the commanded speed after
it. :func:`table` pools the seeds (mean, and the range over seeds where there are several);
:func:`plot` draws survival against each scenario's first grid param, one line per combination
of the others, pooled over the speeds.
"""

from __future__ import annotations

import copy
import itertools
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from srbm.env.schedule import disturbance_time, with_terms
from srbm.errors import ConfigError


def variants(scenarios: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every scenario's grid expanded: ``{"scenario", "label", "values", "terms"}`` each, in order."""
    out = []
    for name, spec in dict(scenarios or {}).items():
        spec = dict(spec or {})
        unknown = set(spec) - {"terms", "grid", "env", "steps", "speeds"}
        if unknown:
            raise ConfigError(f"robustness.scenarios.{name}: unknown key {sorted(unknown)[0]!r} "
                              "(terms, grid, env, steps, speeds)")
        own_speeds = spec.get("speeds")
        if own_speeds is not None:
            try:
                own_speeds = [float(x) for x in (own_speeds if isinstance(own_speeds, (list, tuple)) else [own_speeds])]
            except (TypeError, ValueError):
                raise ConfigError(f"robustness.scenarios.{name}.speeds={own_speeds!r}: speeds in m/s") from None
            if not own_speeds:
                raise ConfigError(f"robustness.scenarios.{name}.speeds is empty (leave it out for robustness.speeds)")
        terms = copy.deepcopy(dict(spec.get("terms") or {}))
        axes = []
        for term, params in dict(spec.get("grid") or {}).items():
            if term != "env" and term not in terms:
                raise ConfigError(f"robustness.scenarios.{name}.grid.{term}: no term {term!r} in its terms "
                                  f"({', '.join(terms) or 'none'})")
            for param, values in dict(params or {}).items():
                values = list(values) if isinstance(values, (list, tuple)) else [values]
                if not values:
                    raise ConfigError(f"robustness.scenarios.{name}.grid.{term}.{param} is empty")
                axes.append((term, param, values))
        for combo in itertools.product(*[a[2] for a in axes]) if axes else [()]:
            t = copy.deepcopy(terms)
            env = copy.deepcopy(dict(spec.get("env") or {}))
            values = {}
            for (term, param, _), value in zip(axes, combo):
                if term == "env":
                    _set_dotted(env, str(param), value)
                else:
                    t[term].setdefault("params", {})[param] = value
                values[f"{term}.{param}"] = value
            label = name + "".join(f" {k.rsplit('.', 1)[1]}={_short(v)}" for k, v in values.items())
            out.append({"scenario": name, "label": label, "values": values, "terms": t, "env": env,
                        "steps": spec.get("steps"), "speeds": own_speeds, "recover_after": disturbance_time(t)})
    return out


def _set_dotted(tree: dict[str, Any], dotted: str, value: Any) -> None:
    *parents, leaf = dotted.split(".")
    for key in parents:
        tree = tree.setdefault(key, {})
    tree[leaf] = copy.deepcopy(value)


def _short(value: Any) -> str:
    if isinstance(value, (list, tuple)) and len(value) == 2 and value[0] == value[1]:
        return f"{value[0]:g}"
    return f"{value:g}" if isinstance(value, float) else str(value)


def scenario_randomization(base: Mapping[str, Any] | None, variant: Mapping[str, Any]) -> dict[str, Any]:
    """The run's randomization group with the variant's terms added (same name: replaced)."""
    return with_terms(base, variant["terms"], variant["label"])


def check_variants(base: Mapping[str, Any] | None, found: list[dict[str, Any]],
                   env: Mapping[str, Any] | None = None) -> None:
    """Every variant's terms build (known funcs, params that fit their signatures) and fit its env
    settings (``env``: the run's, under the variant's own): one line each."""
    from srbm.checks import check_event_scenario

    for v in found:
        check_event_scenario(f"robustness scenario {v['label']!r}", scenario_randomization(base, v), env, v["env"])


ROW_KEYS = ("episodes", "steps", "survived_fraction", "mean_episode_length", "speed_error", "termination_reasons",
            "max_lateral_offset_end", "recovered_fraction", "mean_recovery_time", "max_recovery_time", "recovery_times",
            "turns")


def run(models, make_factory, found: list[dict[str, Any]], speeds, episodes: int, steps: int, seeds,
        progress: bool = True) -> list[dict[str, Any]]:
    """One row per variant x speed (its own ``speeds`` where it has them) x seed;
    ``make_factory(variant, speed)`` gives the env factory."""
    from tqdm import tqdm

    from srbm.rl.eval_episodes import evaluate_episodes

    rows = []
    seeds = [int(seeds)] if isinstance(seeds, int) else [int(s) for s in seeds]
    cells = [(v, float(s), seed) for v in found for s in (v.get("speeds") or speeds) for seed in seeds]
    for v, speed, seed in tqdm(cells, desc="robustness", unit="cell", disable=not progress):
        n_steps = int(v.get("steps") or steps)
        result = evaluate_episodes(models, make_factory(v, speed), speed, int(episodes), n_steps, seed=seed,
                                   recover_after=v.get("recover_after"))
        rows.append({"scenario": v["scenario"], "variant": v["label"], "values": v["values"], "speed": speed,
                     "seed": seed, **{k: result.get(k) for k in ROW_KEYS}})
    return rows


def _cells(rows: list[dict[str, Any]]) -> dict[tuple[str, float], list[dict[str, Any]]]:
    """The rows of each (variant, speed), one per seed."""
    out: dict[tuple[str, float], list[dict[str, Any]]] = {}
    for r in rows:
        out.setdefault((r["variant"], r["speed"]), []).append(r)
    return out


def _survival(cell: list[dict[str, Any]]) -> str:
    values = [r["survived_fraction"] for r in cell]
    text = f"{np.mean(values):.0%}"
    if len(values) > 1:
        text += f" [{min(values):.0%}–{max(values):.0%}]"
    return text


def record(models, make_factory, found: list[dict[str, Any]], speed: float, steps: int, seed: int,
           out_dir: Path) -> dict[str, str]:
    """One episode of each variant at ``speed`` (a variant with its own speeds: the nearest of them)
    to ``out_dir/<variant>.rrd``
    (:func:`srbm.viz.robustness_recordings.record_scenario_rollout`); variant label -> file."""
    import re

    from srbm.rl.evaluate import rollout
    from srbm.viz.robustness_recordings import record_scenario_rollout

    out = {}
    for v in found:
        at = min(v.get("speeds") or [speed], key=lambda s: abs(s - speed))
        r = rollout(models, make_factory(v, at), at, int(v.get("steps") or steps), seed=seed)
        name = re.sub(r"[^A-Za-z0-9_.=-]+", "_", v["label"]).strip("_")
        path = record_scenario_rollout(r, Path(out_dir) / f"{name}.rrd", title=f"{v['label']} at {at:g} m/s")
        if path is not None:
            out[v["label"]] = str(path)
    return out


def _turn_cell(cell: list[dict[str, Any]]) -> str:
    found = [r["turns"] for r in cell if r.get("turns")]
    if not found:
        return ""
    text = f"{sum(f['succeeded'] for f in found)}/{sum(f['judged'] for f in found)}"
    deviations = [f["max_path_deviation"] for f in found if f.get("max_path_deviation") is not None]
    return text + (f" ({max(deviations):.2f} m)" if deviations else "")


def _turn_table(rows, labels, speeds, cells) -> list[str]:
    """The turn success of the variants that asked for turns (issue 24), as Markdown lines."""
    turning = [label for label in labels if any(r.get("turns") for r in rows if r["variant"] == label)]
    if not turning:
        return []
    head = ["", ("Turn success (issue 24; srbm/rl/eval_episodes.py): no fall, and 2 s after the turn the heading "
                 "within 10° of the target and the speed within 0.25 m/s: succeeded / judged episodes, and in "
                 "parentheses the CoM's largest distance from the reference path from the turn's start to its "
                 "judging, over the judged episodes."), "",
            "| scenario | " + " | ".join(f"{s:g} m/s" for s in speeds) + " |", "| --- |" + " --- |" * len(speeds)]
    return head + [f"| {label} | " + " | ".join(_turn_cell(cells.get((label, s), [])) for s in speeds) + " |"
                   for label in turning]


def table(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table: one line per variant, one column per speed with the survival
    (the mean over seeds, and the range over them in brackets where there are several) and the
    mean |v̄x - v_goal| in parentheses; then, for the variants with a disturbance time, the
    recovery times, and for all, the largest lateral offset at the end."""
    speeds = sorted({r["speed"] for r in rows})
    cells = _cells(rows)
    labels = list(dict.fromkeys(r["variant"] for r in rows))
    head = "| scenario | " + " | ".join(f"{s:g} m/s" for s in speeds) + " | all speeds |"
    lines = [head, "| --- |" + " --- |" * (len(speeds) + 1)]
    for label in labels:
        parts = []
        for s in speeds:
            cell = cells.get((label, s))
            parts.append(f"{_survival(cell)} ({np.mean([r['speed_error'] for r in cell]):.2f})" if cell else "")
        pooled = np.mean([r["survived_fraction"] for r in rows if r["variant"] == label])
        lines.append(f"| {label} | " + " | ".join(parts) + f" | {pooled:.0%} |")
    recover = [label for label in labels if any(r.get("recovery_times") is not None for r in rows
                                                if r["variant"] == label)]
    if recover:
        lines += ["", ("Recovery of the commanded speed after the disturbance (full episodes): the fraction "
                       "that recovered, mean / largest time (s)."), "",
                  "| scenario | " + " | ".join(f"{s:g} m/s" for s in speeds) + " |",
                  "| --- |" + " --- |" * len(speeds)]
        for label in recover:
            parts = []
            for s in speeds:
                times = [x for r in cells.get((label, s), []) for x in (r.get("recovery_times") or [])]
                known = [x for x in times if x is not None]
                parts.append(f"{len(known) / len(times):.0%}, {np.mean(known):.2f} / {max(known):.2f}"
                             if known else ("none" if times else ""))
            lines.append(f"| {label} | " + " | ".join(parts) + " |")
    lines += _turn_table(rows, labels, speeds, cells)
    lines += ["", "Largest lateral offset of the CoM from the reference path at the end of a full episode (m).", "",
              "| scenario | " + " | ".join(f"{s:g} m/s" for s in speeds) + " |", "| --- |" + " --- |" * len(speeds)]
    for label in labels:
        parts = []
        for s in speeds:
            ends = [r["max_lateral_offset_end"] for r in cells.get((label, s), []) if r.get("max_lateral_offset_end")
                    is not None]
            parts.append(f"{max(ends):.2f}" if ends else "")
        lines.append(f"| {label} | " + " | ".join(parts) + " |")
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


TURN_COLORS = {"success": "tab:green", "missed": "tab:orange", "terminated": "tab:red", "not_judged": "0.6"}


def plot_turn_paths(rows: list[dict[str, Any]], path: Path) -> Path | None:
    """Top view of every turn episode's CoM path against its reference path (issue 24, as the
    paper's fig. 4 for the turn library): one panel per speed, both directions in it, each
    episode shifted so that its reference path starts at the origin; coloured by outcome.
    None when no row asked for turns."""
    episodes: dict[float, list[dict[str, Any]]] = {}
    for r in rows:
        for v in ((r.get("turns") or {}).get("episodes") or []):
            if v.get("com_path"):
                episodes.setdefault(r["speed"], []).append(v)
    if not episodes:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from srbm.viz.plots import save_figure

    speeds = sorted(episodes)
    cols = min(3, len(speeds))
    rows_n = int(np.ceil(len(speeds) / cols))
    fig, axes = plt.subplots(rows_n, cols, figsize=(max(4.2 * cols, 9.0), 4.2 * rows_n + 0.8), squeeze=False)
    for ax, speed in zip(axes.flat, speeds):
        for v in episodes[speed]:
            ref, com = np.asarray(v["ref_path"], float), np.asarray(v["com_path"], float)
            origin = ref[0]
            ax.plot(*(ref - origin).T, color="k", linestyle="--", linewidth=1.0, alpha=0.6)
            ax.plot(*(com - origin).T, color=TURN_COLORS.get(v["outcome"], "0.4"), linewidth=1.2, alpha=0.8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{speed:g} m/s")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(speeds):]:
        ax.axis("off")
    handles = [Line2D([], [], color="k", linestyle="--", label="reference path")] + [
        Line2D([], [], color=c, label=k.replace("_", " ")) for k, c in TURN_COLORS.items()]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8)
    fig.suptitle("CoM paths through the turns against the reference (+90° up, -90° down)")
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    save_figure(fig, path, dpi=120)       # atomic
    plt.close(fig)
    return path
