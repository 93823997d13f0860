"""Config-time value checks: every numeric field with a physical meaning, one line per problem.

Hydra's schemas already refuse a misspelt key or a wrong type; these rules refuse values that
compose fine but mean nothing physically (μ ≤ 0, a NaN speed, zero steps, a randomisation
range of [nan, nan] or one that scales a mass to 0). Each rule is data: a field name (or a
name suffix) and a predicate with the words of its message, so the table reads like the
paper's parameter tables and a new field gets its rule in one line.

The checks run at the edge, in ``srbm.tasks``, before anything is built; a failure is a
:class:`~srbm.errors.ConfigError` (exit code 2) naming the key and the value.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from srbm.errors import ConfigError

Rule = tuple[Callable[[Any], bool], str]


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(v) -> bool:
    return _num(v) and math.isfinite(v)


def positive() -> Rule:
    return (lambda v: _finite(v) and v > 0), "must be a finite number > 0"


def non_negative() -> Rule:
    return (lambda v: _finite(v) and v >= 0), "must be a finite number >= 0"


def finite() -> Rule:
    return _finite, "must be a finite number"


def integer_at_least(n: int, at_most: int | None = None) -> Rule:
    if at_most is None:
        return (lambda v: _finite(v) and float(v).is_integer() and v >= n), f"must be a whole number >= {n}"
    return ((lambda v: _finite(v) and float(v).is_integer() and n <= v <= at_most),
            f"must be a whole number in [{n}, {at_most}]")


def within(lo: float, hi: float, *, open_lo: bool = False) -> Rule:
    left = "(" if open_lo else "["
    return ((lambda v: _finite(v) and (v > lo if open_lo else v >= lo) and v <= hi),
            f"must lie in {left}{lo:g}, {hi:g}]")


def optional(rule: Rule) -> Rule:
    check, words = rule
    return (lambda v: v is None or check(v)), f"{words} (or null)"


def interval(lo_positive: bool = True) -> Rule:
    """``[lo, hi]`` with both finite, lo <= hi, and lo > 0 (durations, scale factors, frictions)."""
    def check(v) -> bool:
        if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(_finite(x) for x in v):
            return False
        return v[0] <= v[1] and (v[0] > 0 if lo_positive else True)
    return check, "must be [low, high] with finite low <= high" + (" and low > 0" if lo_positive else "")


def numbers(rule: Rule, *, non_empty: bool = True) -> Rule:
    """A list whose every item passes ``rule`` (and that holds at least one, with ``non_empty``)."""
    check, words = rule
    return ((lambda v: isinstance(v, (list, tuple)) and (len(v) > 0 or not non_empty) and all(check(x) for x in v)),
            f"must be a {'non-empty ' if non_empty else ''}list, each item of which {words}")


def names(*, non_empty: bool = True) -> Rule:
    return ((lambda v: isinstance(v, (list, tuple)) and (len(v) > 0 or not non_empty)
             and all(isinstance(x, str) and x for x in v)),
            f"must be a {'non-empty ' if non_empty else ''}list of names")


def arms() -> Rule:
    """A non-empty mapping of names to lists of Hydra overrides (``key=value``)."""
    def check(v) -> bool:
        return (isinstance(v, Mapping) and len(v) > 0 and all(
            isinstance(items, (list, tuple)) and all(isinstance(o, str) and "=" in o for o in items)
            for items in v.values()))
    return check, "must name at least one arm, each a list of key=value overrides"


def finite_vector() -> Rule:
    return (lambda v: isinstance(v, (list, tuple)) and all(_finite(x) for x in v)), "must hold finite numbers"


def positive_definite_3x3() -> Rule:
    def check(v) -> bool:
        import numpy as np

        try:
            a = np.asarray(v, dtype=float).reshape(3, 3)
        except (TypeError, ValueError):
            return False
        return bool(np.all(np.isfinite(a)) and np.allclose(a, a.T) and np.all(np.linalg.eigvalsh(a) > 0))
    return check, "must be a symmetric positive-definite 3x3 matrix"


# ------------------------------------------------------------------------------ the tables
ROBOT: dict[str, Rule] = {
    "mass": positive(), "inertia": positive_definite_3x3(), "com_height": positive(),
    "gravity": positive(), "leg_length_max": positive(), "leg_cone_deg": within(0, 90, open_lo=True),
    "mu": positive(), "force_max": positive(), "yank_max": positive(), "omega_max": positive(),
    "delta_min": non_negative(),
}

# maneuver settings, by name; then by name suffix; any other number must at least be finite
MANEUVER: dict[str, Rule] = {
    # upper ends: beyond them the NLP no longer fits in memory (a typo, not a maneuver)
    "knots": integer_at_least(2, 200), "steps": integer_at_least(1, 64), "speed": finite(),
    "height": positive(), "stand_height": optional(positive()),
    "yaw": within(-720, 720), "angle": within(-720, 720), "displacement": finite_vector(),
}
MANEUVER_SUFFIX: dict[str, Rule] = {"_duration": interval(), "_tol_deg": within(0, 180, open_lo=True)}

CONSTRAINT_FIELDS: dict[str, Rule] = {
    "max": positive(), "min": optional(non_negative()), "mu": positive(), "scale": positive(),
    "max_angle_deg": within(0, 90, open_lo=True), "delta_min": non_negative(),
}
# terms without which the NLP has no meaning (not a modelling choice)
REQUIRED_CONSTRAINTS = {"mode_duration": "without it the phase durations are unbounded and a "
                                         "'converged' gait lasts a few milliseconds"}

ENV: dict[str, Rule] = {
    "sim.timestep": within(1e-5, 0.01), "sim.iterations": integer_at_least(1, 10_000),
    "rates.policy_hz": positive(), "init.reference_fraction": within(0, 1),
    "episode_steps": integer_at_least(1, 100_000),
    "clock_smoothing": non_negative(),
    "init.velocity_fraction": finite(), "init.velocity_noise": non_negative(),
    "init.angular_velocity_noise": non_negative(), "init.tilt_noise": non_negative(),
    "init.yaw_noise": non_negative(), "init.joint_noise": non_negative(),
    "init.ground_clearance": non_negative(),
    "command.speed": optional(finite()), "command.speed_range": optional(interval(lo_positive=False)),
    "command.focus_range": optional(interval(lo_positive=False)), "command.focus_fraction": within(0, 1),
    # null: the robot description's (robot.model.pd)
    "pd.kp": optional(numbers(non_negative())), "pd.kd": optional(numbers(non_negative())),
    "pd.action_scale": optional(numbers(positive())),
}


# ------------------------------------------------------------------------------ helpers
def _get(tree: Mapping, dotted: str):
    for part in dotted.split("."):
        if not isinstance(tree, Mapping) or part not in tree:
            return _ABSENT
        tree = tree[part]
    return tree


_ABSENT = object()


def _check(where: str, value, rule: Rule) -> None:
    test, words = rule
    if not test(value):
        raise ConfigError(f"{where}={value!r} {words}")


def check_fields(prefix: str, tree: Mapping, rules: Mapping[str, Rule]) -> None:
    for key, rule in rules.items():
        value = _get(tree, key)
        if value is not _ABSENT:
            _check(f"{prefix}.{key}" if prefix else key, value, rule)


def _numbers_finite(prefix: str, tree) -> None:
    if isinstance(tree, Mapping):
        for k, v in tree.items():
            _numbers_finite(f"{prefix}.{k}", v)
    elif isinstance(tree, (list, tuple)):
        for i, v in enumerate(tree):
            _numbers_finite(f"{prefix}[{i}]", v)
    elif _num(tree) and not math.isfinite(tree):
        raise ConfigError(f"{prefix}={tree!r} must be a finite number")


# ------------------------------------------------------------------------------ entry points
def check_robot(robot: Mapping) -> None:
    check_fields("robot", robot, ROBOT)


def check_maneuver(knots, segments: list[Mapping], name: str = "maneuver") -> None:
    _check(f"{name}.knots", knots, MANEUVER["knots"])
    many = len(segments) > 1
    for i, seg in enumerate(segments):
        prefix = f"{name}.segments[{i}]" if many else name
        for key, value in seg.items():
            rule = MANEUVER.get(key) or next((r for s, r in MANEUVER_SUFFIX.items() if key.endswith(s)), None)
            if rule is not None:
                _check(f"{prefix}.{key}", value, rule)
            else:
                _numbers_finite(f"{prefix}.{key}", value)


def check_constraints(constraints: Mapping[str, Mapping]) -> None:
    names = {dict(spec).get("term", key) for key, spec in constraints.items()}
    for required, why in REQUIRED_CONSTRAINTS.items():
        if required not in names:
            raise ConfigError(f"constraints must include {required!r}: {why}")
    for key, spec in constraints.items():
        spec = dict(spec)
        check_fields(f"constraints.{key}", spec, CONSTRAINT_FIELDS)
        _numbers_finite(f"constraints.{key}", spec)
        lo, hi = spec.get("min"), spec.get("max")
        if _finite(lo) and _finite(hi) and lo >= hi:
            raise ConfigError(f"constraints.{key}: min={lo!r} must be below max={hi!r}")


MAX_LIBRARY_ENTRIES = 10_000


def check_sweep_values(parameter: str, values) -> None:
    if len(values) > MAX_LIBRARY_ENTRIES:
        raise ConfigError(f"library over {parameter} has {len(values)} entries (at most {MAX_LIBRARY_ENTRIES}); "
                          "check library.start, stop and step")
    for v in values:
        if not _finite(v):
            raise ConfigError(f"library.{parameter} value {v!r} must be a finite number")


def check_env(env: Mapping) -> None:
    check_fields("env", env, ENV)
    _numbers_finite("env", env)
    timestep, policy_hz = _get(env, "sim.timestep"), _get(env, "rates.policy_hz")
    if _finite(timestep) and _finite(policy_hz) and policy_hz * timestep > 1:
        raise ConfigError(f"env.rates.policy_hz={policy_hz!r} is faster than the physics (env.sim.timestep={timestep!r})")
    mode = _get(env, "init.mode")
    if mode is not _ABSENT and mode not in ("reference", "standing", "mixture"):
        raise ConfigError(f"env.init.mode={mode!r} must be reference, standing or mixture")
    centre = _get(env, "pd.centre")
    if centre is not _ABSENT:
        from srbm.env.actions import ACTION_CENTRES

        if centre not in ACTION_CENTRES:
            raise ConfigError(f"env.pd.centre={centre!r} must be one of {', '.join(sorted(ACTION_CENTRES))}")


def check_env_events(env: Mapping, randomization: Mapping | None) -> None:
    """The env settings of the robustness features (sensor noise, actuation delay, command rate,
    terrain) and the events that need them, as one-line errors."""
    noise = _get(env, "observation.noise")
    for name in noise if isinstance(noise, Mapping) else ():
        from srbm.env.observations import PAPER_LAYOUT, declared_terms

        terms = _get(env, "observation.terms")
        blocks = list(terms) if isinstance(terms, Mapping) and terms else list(declared_terms(PAPER_LAYOUT))
        if name not in blocks:
            raise ConfigError(f"env.observation.noise.{name}: no such observation block ({', '.join(blocks)})")
    latency, timestep, policy_hz = (_get(env, k) for k in ("action_latency", "sim.timestep", "rates.policy_hz"))
    if latency is not _ABSENT and _finite(latency) and _finite(timestep) and _finite(policy_hz):
        steps = latency / timestep
        if latency < 0 or abs(steps - round(steps)) > 1e-6 or latency * policy_hz >= 1:
            raise ConfigError(f"env.action_latency={latency!r} must be a whole number of physics steps "
                              f"(env.sim.timestep={timestep!r}) below one policy step")
    for key in ("command.rate", "command.quantum"):
        value = _get(env, key)
        if value is not _ABSENT and not (_finite(value) and value > 0):
            raise ConfigError(f"env.{key}={value!r} must be > 0")
    terrain = _get(env, "terrain.enabled")
    for name, term in dict((randomization or {}).get("terms", {}) or {}).items():
        if term.get("func") == "terrain" and terrain is not True:
            raise ConfigError(f"randomization.terms.{name} (terrain) shapes a height-field floor: "
                              "add env.terrain.enabled=true")


def check_randomization(randomization: Mapping | None) -> None:
    """Every event term draws a positive factor or friction from ``params.range``."""
    for name, term in dict((randomization or {}).get("terms", {}) or {}).items():
        params = dict(term.get("params") or {})
        if "range" in params:
            _check(f"randomization.terms.{name}.params.range", params["range"], interval(lo_positive=True))
        _numbers_finite(f"randomization.terms.{name}.params", params)


def check_reward(reward: Mapping | None) -> None:
    for name, term in dict((reward or {}).get("terms", {}) or {}).items():
        _check(f"reward.terms.{name}.weight", dict(term).get("weight", 0.0), finite())
        _numbers_finite(f"reward.terms.{name}.params", dict(term).get("params") or {})


def check_command_range(env: Mapping, library_range: tuple[float, float], library_name: str) -> None:
    """The commanded speeds must be ones the reference library can serve."""
    lo, hi = library_range
    speed = _get(env, "command.speed")
    if speed not in (None, _ABSENT) and not lo - 1e-9 <= speed <= hi + 1e-9:
        raise ConfigError(f"env.command.speed={speed!r} is outside the {library_name} library's range [{lo:g}, {hi:g}]")
    rng = _get(env, "command.speed_range")
    if rng not in (None, _ABSENT) and not (lo - 1e-9 <= rng[0] and rng[1] <= hi + 1e-9):
        raise ConfigError(f"env.command.speed_range={list(rng)!r} is wider than the {library_name} "
                          f"library's range [{lo:g}, {hi:g}]")
    focus = _get(env, "command.focus_range")
    if focus not in (None, _ABSENT):
        flo, fhi = (lo, hi) if rng in (None, _ABSENT) else (float(rng[0]), float(rng[1]))
        if not (flo - 1e-9 <= focus[0] and focus[1] <= fhi + 1e-9):
            raise ConfigError(f"env.command.focus_range={list(focus)!r} is outside the commanded speeds "
                              f"[{flo:g}, {fhi:g}] (env.command.speed_range, else the {library_name} library's)")


def check_eval_speeds(eval_cfg, library_range: tuple[float, float], library_name: str) -> None:
    """A training run's evaluation speeds (its final evaluation runs them all) must be ones the
    reference library can serve: checked before the run, not after it."""
    if int(_field(eval_cfg, "every")) < 0:
        return
    lo, hi = library_range
    bad = [float(s) for s in _field(eval_cfg, "speeds") if not lo - 1e-9 <= float(s) <= hi + 1e-9]
    if bad:
        raise ConfigError(f"train.eval.speeds has {bad[0]:g} m/s, outside the {library_name} library's range "
                          f"[{lo:g}, {hi:g}] m/s: pass train.eval.speeds=[...] within it")


def _field(cfg, name: str):
    return cfg.get(name) if isinstance(cfg, Mapping) else getattr(cfg, name)


# train.* (srbm/rl/schema.py TrainConfig); registry names are checked by check_train
_NETWORK = {"hidden_size": integer_at_least(1, 65_536), "num_layers": integer_at_least(1, 64),
            "cells": numbers(integer_at_least(1, 65_536), non_empty=False)}
TRAIN: dict[str, Rule] = {
    "total_frames": integer_at_least(1), "frames_per_iteration": integer_at_least(1),
    **{f"model.{net}.{k}": rule for net in ("actor", "critic") for k, rule in _NETWORK.items()},
    "model.obs_norm_clip": positive(), "model.std": positive(), "model.min_std": positive(),
    "loss.gamma": within(0, 1), "loss.lmbda": within(0, 1), "loss.clip_epsilon": positive(),
    "loss.entropy_coeff": non_negative(), "loss.critic_coeff": positive(),
    "optim.actor_lr": positive(), "optim.critic_lr": positive(), "optim.eps": positive(),
    "optim.max_grad_norm": optional(positive()),
    "sgd.epochs": integer_at_least(1), "sgd.batch_size": integer_at_least(1), "sgd.seq_len": integer_at_least(1),
    "sgd.target_kl": optional(positive()), "sgd.threads": integer_at_least(1, 1024),
    "sgd.group_size": integer_at_least(1),
    "collector.workers": optional(integer_at_least(1, 4096)), "collector.envs_per_worker": integer_at_least(1),
    "checkpoint_every": integer_at_least(1),
    "ablate_terms": names(non_empty=False),
    "eval.every": integer_at_least(-1), "eval.speeds": numbers(finite()), "eval.steps": integer_at_least(1),
    "eval.episodes": integer_at_least(1), "eval.side_offset": finite(),
    "stability.every_env_steps": integer_at_least(0), "stability.speeds": optional(numbers(finite())),
    "stability.count": integer_at_least(1), "stability.episodes": integer_at_least(1),
    "stability.steps": integer_at_least(1), "stability.survival": within(0, 1, open_lo=True),
    "stability.consecutive": integer_at_least(1),
    "compare.arms": arms(), "compare.seeds": numbers(integer_at_least(0)),
    "compare.stable.fraction": within(0, 1, open_lo=True), "compare.stable.consecutive": integer_at_least(1),
}
# fields of TrainConfig where any value of their type means something (the parity test reads this)
TRAIN_ANY_VALUE: dict[str, str] = {
    "name": "a label", "model.obs_norm": "on or off", "model.learn_std": "on or off",
    "loss.normalize_advantage": "on or off", "sgd.parallel_networks": "on or off",
    "progress": "on or off", "rerun": "on or off", "eval.randomize": "on or off", "eval.record": "on or off",
    "stability.at_start": "on or off", "collector.critic_in_collection": "on or off",
    "resume": "a path, checked when loaded (exit 5)", "init_from": "a path, checked when loaded (exit 5)",
    "compare.baseline": "the name of an arm (check_train)",
    "eval.commands": "a command schedule, checked by task=eval (srbm.env.schedule.schedule_terms: one line each)",
}
# string fields naming a registry entry: (field, module, registry attribute)
TRAIN_REGISTRIES = (
    ("model.actor.kind", "srbm.rl.models", "NETWORKS"), ("model.critic.kind", "srbm.rl.models", "NETWORKS"),
    ("model.actor.activation", "srbm.rl.models", "ACTIVATIONS"),
    ("model.critic.activation", "srbm.rl.models", "ACTIVATIONS"),
    ("model.distribution", "srbm.rl.models", "DISTRIBUTIONS"), ("loss.kind", "srbm.rl.loss", "LOSSES"),
    ("loss.loss_critic_type", "srbm.rl.loss", "VALUE_LOSSES"), ("sgd.minibatch", "srbm.rl.minibatch", "MINIBATCHES"),
    ("sgd.engine", "srbm.rl.ppo_update", "UPDATE_ENGINES"), ("collector.kind", "srbm.rl.collector", "COLLECTORS"),
)
# which update engine reads which collector's batches (srbm/rl/ppo_update.py)
TORCHRL_COLLECTORS = ("multi_sync", "single")


def check_train(train) -> None:
    """Every ``train`` value (a :class:`srbm.rl.schema.TrainConfig` or its plain dict), then the
    combinations of settings that cannot run."""
    import dataclasses
    import importlib

    tree = dataclasses.asdict(train) if dataclasses.is_dataclass(train) else dict(train)
    check_fields("train", tree, TRAIN)
    for field, module, attr in TRAIN_REGISTRIES:
        value = _get(tree, field)
        known = getattr(importlib.import_module(module), attr)
        if value is not _ABSENT and value not in known:
            raise ConfigError(f"train.{field}={value!r} must be one of {', '.join(sorted(known))}")
    sgd, collector = tree["sgd"], tree["collector"]
    if sgd["engine"] == "torchrl" and collector["kind"] not in TORCHRL_COLLECTORS:
        raise ConfigError(f"train.sgd.engine=torchrl reads every step's recurrent state, which only TorchRL's "
                          f"collectors keep: set train.collector.kind to one of {', '.join(TORCHRL_COLLECTORS)} "
                          f"(not {collector['kind']!r}) or train.sgd.engine=grouped")
    if sgd["minibatch"] == "chunks" and sgd["engine"] != "torchrl":
        raise ConfigError("train.sgd.minibatch=chunks needs train.sgd.engine=torchrl (and a TorchRL collector, "
                          "train.collector.kind=multi_sync); the grouped engine takes whole trajectories")
    compare = tree["compare"]
    if compare["arms"] and compare["baseline"] not in compare["arms"]:
        raise ConfigError(f"train.compare.baseline={compare['baseline']!r} must be one of the arms "
                          f"({', '.join(compare['arms'])})")
    if tree["model"]["min_std"] > tree["model"]["std"]:
        raise ConfigError(f"train.model.min_std={tree['model']['min_std']!r} is above train.model.std="
                          f"{tree['model']['std']!r}: the std would never be the one asked for")


def check_event_scenario(label: str, randomization: Mapping, env: Mapping | None, own_env: Mapping | None) -> None:
    """A randomization group with added event terms (a robustness scenario, an evaluation's
    command schedule) builds (known funcs, params that fit their signatures) and fits the env
    settings (``env``, under ``own_env``): a ConfigError of one line, ``label: why``, otherwise."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from srbm.env.randomization import RandomizationManager
    from srbm.env.schema import EnvConfig
    from srbm.robot_model import env_robot_model

    try:
        check_randomization(randomization)
        RandomizationManager(randomization, env_robot_model((env or {}).get("robot"), (env or {}).get("name")))
        OmegaConf.merge(OmegaConf.structured(EnvConfig), dict(own_env or {}))
        check_env_events(OmegaConf.to_container(OmegaConf.merge(dict(env or {}), dict(own_env or {}))), randomization)
    except (TypeError, KeyError, ValueError, OmegaConfBaseException) as exc:
        message = str(exc).splitlines()[0] if isinstance(exc, OmegaConfBaseException) else (
            exc.args[0] if exc.args else str(exc))
        raise ConfigError(f"{label}: {message}") from None
