"""What a resumed training must share with its checkpoint, and the check of it.

The budget, collector sizes, learning rates, evaluation and logging may change between a run and
its resume; the keys of :data:`RESUME_MUST_MATCH` (dotted paths into the composed config, plain)
may not, nor the networks (``train.model``) or the reward terms. ``train.init_from`` is the
looser start of a *new* run from a checkpoint's networks (:func:`load_initial`), also onto an
observation with more blocks (:mod:`srbm.rl.widen`).
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

from srbm.env.schema import EnvConfig
from srbm.errors import ConfigError, FileProblem
from srbm.rl.checkpoint import load_checkpoint, resolve_checkpoint
from srbm.rl.widen import Widening, observation_widening

RESUME_MUST_MATCH = ("seed", "env", "randomization", "reward", "termination", "reference.library",
                     "train.ablate_terms")
# what a policy's actions mean and whose observation it is: a fine-tuning run (train.init_from)
# keeps them; its observation blocks may grow (srbm.rl.widen)
POLICY_INTERFACE = ("env.robot.name", "env.robot.motors", "env.pd")


def resume_mismatches(saved: dict[str, Any], current: dict[str, Any],
                      keys: tuple[str, ...] = RESUME_MUST_MATCH) -> list[str]:
    """``key (checkpoint A, now B)`` for every one of ``keys`` whose values differ."""
    def get(tree, dotted):
        for part in dotted.split("."):
            if not isinstance(tree, dict) or part not in tree:
                return None
            tree = tree[part]
        return tree

    saved, current = _with_env_defaults(saved), with_declared_defaults(current)
    out = []
    for key in keys:
        a, b = get(saved, key), get(current, key)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            out.append(f"{key}." + ", ".join(sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))))
        else:
            out.append(f"{key} (checkpoint {a!r}, now {b!r})")
    return out


def _with_env_defaults(saved: dict[str, Any]) -> dict[str, Any]:
    """``saved`` with the env settings it predates filled in at their schema defaults (what the
    run that wrote it used), so a setting added since does not make an old checkpoint differ."""
    env = saved.get("env")
    if not isinstance(env, dict):
        return saved

    return with_declared_defaults({**saved, "env": _fill_fields(EnvConfig(), env)})


def _fill_fields(default: Any, given: Any) -> Any:
    """``given`` (a plain mapping of the dataclass ``default``'s kind) with the fields it lacks at
    ``default``'s values, nested dataclass fields filled likewise; a mapping-valued *setting*
    (e.g. ``env.turns.libraries``) is a value: the saved one is kept whole, never merged."""
    if not (dataclasses.is_dataclass(default) and isinstance(given, dict)):
        return given
    out = dict(given)
    for f in dataclasses.fields(default):
        value = getattr(default, f.name)
        if f.name in out:
            out[f.name] = _fill_fields(value, out[f.name])
        else:
            out[f.name] = dataclasses.asdict(value) if dataclasses.is_dataclass(value) else copy.deepcopy(value)
    return out


def with_declared_defaults(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` with what the environment takes when a setting is absent written out: for
    ``env.robot`` None the description the env would run (the robot ``env.name`` names, else the
    default's), the paper's observation for empty ``env.observation.terms`` (checkpoints from
    before robots and observations were declared, or a config composed without them: what such a
    run used), the robot's own noisy joints where ``env.init.noisy_joints`` is None, and None for
    an ``env.observation.foot_point`` that is the robot's own (checkpoints from before the
    description held them name both). ``env.robot`` is written on today's schema without
    :data:`srbm.robot_model.READ_THROUGH_ENV`."""
    env = config.get("env")
    if not isinstance(env, dict):
        return config
    env = dict(env)
    from srbm.robot_model import READ_THROUGH_ENV, env_robot_model

    robot = env_robot_model(env.get("robot"), env.get("name"))
    env["robot"] = {k: v for k, v in robot.to_plain().items() if k not in READ_THROUGH_ENV}
    init = env.get("init")
    if isinstance(init, dict) and init.get("noisy_joints") is None:
        env["init"] = {**init, "noisy_joints": list(robot.init_noise_joints)}
    observation = env.get("observation")
    if isinstance(observation, dict):
        observation = dict(observation)
        if not observation.get("terms"):
            from srbm.env.observations import PAPER_LAYOUT, declared_terms

            observation["terms"] = declared_terms(PAPER_LAYOUT)
        if observation.get("foot_point") is not None and _is_own_foot_point(observation["foot_point"], robot):
            observation["foot_point"] = None
        env["observation"] = observation
    return _with_robot_parts({**config, "env": env})


def _is_own_foot_point(point, robot) -> bool:
    """Whether ``point`` is the robot's own foot point (its foot sites' offset, what None means)."""
    from srbm.env.robot import described_foot_point

    try:
        return [float(v) for v in point] == described_foot_point(robot)
    except (KeyError, ValueError, FileProblem):   # a description its model does not fit: no own point
        return False


TERM_GROUPS = ("reward", "termination", "randomization")   # the groups whose term params may name robot parts


def _with_robot_parts(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` with every term param that names a robot part (``robot.fall_bodies``) replaced by
    the part in ``env.robot``, as the env builds it: a checkpoint saved with the lists (before
    the terms named parts) and a config that names them compare equal when they mean the same."""
    from srbm.env.manager import robot_part

    robot = (config.get("env") or {}).get("robot")
    out = dict(config)
    for group in TERM_GROUPS:
        cfg = config.get(group)
        if not isinstance(cfg, dict) or not isinstance(cfg.get("terms"), dict):
            continue
        terms = {}
        for name, term in cfg["terms"].items():
            if isinstance(term, dict) and isinstance(term.get("params"), dict):
                params = {k: robot_part(v, robot, f"{group}.terms.{name}.params.{k}") for k, v in term["params"].items()}
                term = {**term, "params": params}
            terms[name] = term
        out[group] = {**cfg, "terms": terms}
    return out


def _load_with_networks(path: str | Path, model_config: dict[str, Any], prefix: str = "") -> tuple[Path, dict[str, Any]]:
    """``(file, state)`` of the checkpoint at ``path`` (a file or a run directory) whose networks
    are ``model_config``'s (else a config error, ``prefix`` before its message)."""
    file = resolve_checkpoint(path)
    state = load_checkpoint(file)
    if state.get("model_config") != model_config:
        raise ConfigError(f"{prefix}train.model differs from the checkpoint's ({file}): {state.get('model_config')}")
    return file, state


def load_resumable(path: str | Path, model_config: dict[str, Any], term_names: list[str],
                   config: dict[str, Any]) -> tuple[Path, dict[str, Any]]:
    """``(file, state)`` of the checkpoint at ``path`` (a file or a run directory), once it is
    known to fit this run: same networks, same reward terms, same RESUME_MUST_MATCH settings."""
    file, state = _load_with_networks(path, model_config)
    if state.get("reward_terms") != term_names:
        raise ConfigError(f"the reward terms differ from the checkpoint's ({file}): {state.get('reward_terms')}")
    differ = resume_mismatches(state.get("config") or {}, config)
    if differ:
        raise ConfigError(f"resuming {file} needs the run's own settings; these differ: {'; '.join(differ)}. "
                          "Pass the checkpoint's values, or start a new run")
    return file, state


def load_initial(path: str | Path, model_config: dict[str, Any], obs_dim: int,
                 config: dict[str, Any]) -> tuple[Path, dict[str, Any], Widening]:
    """``(file, state, widening)`` of the checkpoint or published policy at ``path`` whose
    networks start a fine-tuning run (``train.init_from``): the networks must fit
    (``train.model``), its actions mean the same (:data:`POLICY_INTERFACE`: the robot, ``env.pd``'s
    gains, scale and centre), and its observation blocks are all in this env's
    (:func:`srbm.rl.widen.observation_widening`: where they sit now, and which blocks are new); the
    reward, commands, randomization and terminations may differ from its own."""
    file, state = _load_with_networks(path, model_config, prefix="train.init_from: ")
    saved = state.get("config") or {}
    differ = resume_mismatches(saved, config, keys=POLICY_INTERFACE)
    if differ:
        raise ConfigError(f"train.init_from: the policy's inputs or actions meant another env ({'; '.join(differ)}); "
                          f"pass the checkpoint's values ({file})")
    widening = observation_widening(_with_env_defaults(saved)["env"], with_declared_defaults(config)["env"])
    saved_obs = state.get("obs_dim")
    old_size = sum(width for _, width in widening.old)
    if saved_obs is not None and int(saved_obs) != old_size:
        raise FileProblem(f"{file}: its policy observes {saved_obs} values, its observation blocks make {old_size}")
    if widening.size != int(obs_dim):
        raise ConfigError(f"train.init_from: this environment observes {obs_dim} values, its config's blocks make "
                          f"{widening.size}")
    return file, state, widening
