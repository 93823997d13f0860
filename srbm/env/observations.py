"""The observation as declared terms: ``env.observation.terms`` maps a block name to ``{func,
params, noise, clip}``, concatenated in the declared order.

A term function ``f(env, state, **params) -> (N, k)`` reads the batched :class:`~srbm.env.sim.StepState`
and the environment's layout (its robot's motors, passive joints, feet); it is registered with
its width ``k(robot, **params)`` for a :class:`~srbm.robot_model.RobotModel`, so the layout is
known from the config alone (specs, ONNX metadata, config checks), and a robot with other motor
counts needs no edit. The environment checks each width against the term's output once. ``noise`` adds zero-mean Gaussian noise of that standard
deviation to the block (each robot's generator; ``env.observation.noise`` does the same by block
name, for scenarios), ``clip`` bounds it to [-clip, clip].

``conf/env/observation/paper.yaml`` is the paper's layout of the published policies (44 numbers
for Cassie; ``tests/test_observations.py`` pins its order); an env config without terms (one
saved before the observation was declared) gets it. ``paper_path.yaml`` adds the robot's place
relative to its reference path (:mod:`srbm.env.path`): its lateral offset and heading error (47
numbers for Cassie), which a policy of the paper's layout is widened onto by ``train.init_from``
(:mod:`srbm.rl.widen`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import functools
from pathlib import Path

import numpy as np

from srbm import rotations as quat
from srbm.env.manager import TermManager, plain
from srbm.env.path import commanded_heading, heading_error, lateral_offset
from srbm.registry import Registry

OBSERVATIONS: Registry[Callable[..., np.ndarray]] = Registry("observation term")
WIDTHS: dict[str, Callable[..., int]] = {}    # term func name -> width(robot, **params)
OBSERVATION_CONF = Path(__file__).resolve().parents[2] / "conf" / "env" / "observation"
PAPER_LAYOUT = "paper"


@functools.lru_cache(maxsize=4)
def _declared_terms(name: str) -> dict[str, Any]:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(OBSERVATION_CONF / f"{name}.yaml").terms, resolve=True)


def declared_terms(name: str = PAPER_LAYOUT) -> dict[str, Any]:
    """The terms of ``conf/env/observation/<name>.yaml`` (a copy)."""
    import copy

    return copy.deepcopy(_declared_terms(name))


def observation(name: str, width: Callable[..., int] | int):
    """Register an observation term ``name`` of ``width`` numbers (an int, or ``width(robot,
    **params)``)."""
    def decorator(func):
        OBSERVATIONS.register(name)(func)
        WIDTHS[name] = width if callable(width) else (lambda robot, **params: int(width))
        return func
    return decorator


@observation("base_orientation", 4)
def base_orientation(env, state, frame: str = "heading") -> np.ndarray:
    """The base body's quaternion w x y z. ``frame: heading`` (default): in the heading frame, the
    world turned by the reference's heading (:mod:`srbm.env.turns`; w >= 0 kept), which is the
    world frame until a robot's first turn (the paper's layout, unchanged there) and gives the
    same numbers for the same motion in the new heading after one; ``world``: the world frame."""
    if frame not in ("heading", "world"):
        raise ValueError(f"base_orientation frame must be heading or world, not {frame!r}")
    if frame == "world" or state.heading is None or not np.any(state.heading):
        return state.pelvis_quat
    return quat.canonical(quat.mul(quat.from_yaw(-np.asarray(state.heading, float)), state.pelvis_quat))


@observation("base_angular_velocity", 3)
def base_angular_velocity(env, state) -> np.ndarray:
    """The base's angular velocity, base frame (rad/s)."""
    return state.pelvis_angvel


@observation("foot_position", lambda robot, foot=0: 3)
def foot_position(env, state, foot: int = 0) -> np.ndarray:
    """Foot point ``foot`` (0 left, 1 right) minus the base origin, base frame (m): the paper's
    "estimated foot position"."""
    rel = state.foot_pos[:, foot] - state.pelvis_pos
    return np.einsum("nji,nj->ni", state.pelvis_rot, rel)


@observation("motor_position", lambda robot: len(robot.motors))
def motor_position(env, state) -> np.ndarray:
    """The motors' joint positions (rad), in the robot description's motor order."""
    return state.qpos[:, env.layout.motor_qpos]


@observation("motor_velocity", lambda robot: len(robot.motors))
def motor_velocity(env, state) -> np.ndarray:
    return state.qvel[:, env.layout.motor_dof]


@observation("passive_joint_position", lambda robot: len(robot.passive_joints))
def passive_joint_position(env, state) -> np.ndarray:
    """The observed unactuated joints' positions (robot.model.passive_joints)."""
    return state.qpos[:, env.layout.passive_qpos]


@observation("passive_joint_velocity", lambda robot: len(robot.passive_joints))
def passive_joint_velocity(env, state) -> np.ndarray:
    return state.qvel[:, env.layout.passive_dof]


@observation("commanded_speed", 1)
def commanded_speed(env, state) -> np.ndarray:
    return state.speed[:, None]


@observation("clock", 2)
def clock(env, state) -> np.ndarray:
    """sin and cos of 2 pi times the looped reference's phase in [0, 1)."""
    phase = state.ref["phase"]
    return np.stack([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], axis=1)


@observation("path_lateral_offset", 1)
def path_lateral_offset(env, state) -> np.ndarray:
    """The CoM's offset from the reference path, across the path's heading, left positive (m;
    :mod:`srbm.env.path`)."""
    return lateral_offset(state)[:, None]


@observation("path_heading_error", 2)
def path_heading_error(env, state) -> np.ndarray:
    """sin and cos of the pelvis heading minus the path's (the error in rad, left positive): as
    the clock, a pair that is continuous over the whole circle, so that the same term serves an
    error of 90 or 180 degrees (a turn command) without a jump at +-pi; sin is the angle itself
    for the small errors of straight running."""
    error = heading_error(state)
    return np.stack([np.sin(error), np.cos(error)], axis=1)


@observation("heading_command", 2)
def heading_command(env, state) -> np.ndarray:
    """sin and cos of the commanded heading minus the pelvis heading (rad, left positive): the
    target of the last requested turn from its request on (0 error in straight running)."""
    error = commanded_heading(state) - quat.yaw(state.pelvis_quat)
    return np.stack([np.sin(error), np.cos(error)], axis=1)


@observation("turn_progress", 1)
def turn_progress(env, state) -> np.ndarray:
    """The turn reference's own clock: 0 -> 1 over a turn, 0 outside turns (srbm.env.turns)."""
    progress = state.ref.get("turn_progress")
    return np.zeros((state.com.shape[0], 1)) if progress is None else np.asarray(progress, float)[:, None]


@dataclass(frozen=True)
class ObservationTerm:
    name: str
    func: Callable[..., np.ndarray]
    params: dict[str, Any]
    width: int
    noise: float
    clip: float | None


TERM_KEYS = ("func", "params", "noise", "clip")


class ObservationManager:
    """The declared terms (params checked against their functions), their places in the
    observation (:attr:`slices`, from the registered widths) and the assembly."""

    def __init__(self, terms_cfg: Mapping[str, Any] | None, robot, block_noise: Mapping[str, float] | None = None) -> None:
        terms_cfg = plain(terms_cfg) if terms_cfg else declared_terms(PAPER_LAYOUT)
        for name, item in terms_cfg.items():
            unknown = set(item or {}) - set(TERM_KEYS)
            if unknown:
                raise ValueError(f"env.observation.terms.{name}.{sorted(unknown)[0]}: no such setting "
                                 f"({', '.join(TERM_KEYS)})")
        built = TermManager({"terms": terms_cfg}, OBSERVATIONS, kind="observation term", leading=("env", "state"),
                            robot=robot)
        self.terms: list[ObservationTerm] = []
        self.slices: dict[str, slice] = {}
        start = 0
        for term in built.terms:
            item = terms_cfg[term.name]
            width = int(WIDTHS[str(item["func"])](robot, **term.params))
            clip = item.get("clip")
            self.terms.append(ObservationTerm(term.name, term.func, term.params, width,
                                              float(item.get("noise") or 0.0), None if clip is None else float(clip)))
            self.slices[term.name] = slice(start, start + width)
            start += width
        self.size = start
        self.names = [t.name for t in self.terms]
        unknown = [k for k in (block_noise or {}) if k not in self.slices]
        if unknown:
            raise ValueError(f"env.observation.noise.{unknown[0]}: no such observation block ({', '.join(self.names)})")
        self._noise = [(self.slices[t.name], t.noise) for t in self.terms if t.noise > 0] + \
                      [(self.slices[k], float(std)) for k, std in (block_noise or {}).items() if float(std) > 0]
        self._clip = [(self.slices[t.name], t.clip) for t in self.terms if t.clip is not None]

    @property
    def layout(self) -> tuple[tuple[str, int], ...]:
        """``(name, width)`` of each block, in order."""
        return tuple((t.name, t.width) for t in self.terms)

    def check(self, env, state) -> None:
        """Each term's output against its registered width (once, on a start state)."""
        for t in self.terms:
            got = np.asarray(t.func(env, state, **t.params)).reshape(env.num_envs, -1).shape[1]
            if got != t.width:
                raise ValueError(f"observation term {t.name!r} gives {got} numbers, its registered width is {t.width}")

    def compute(self, env, state, rngs) -> np.ndarray:
        n = env.num_envs
        obs = np.concatenate([np.asarray(t.func(env, state, **t.params), float).reshape(n, -1)
                              for t in self.terms], axis=1)
        for block, std in self._noise:          # sensor noise, from each robot's generator
            width = block.stop - block.start
            obs[:, block] += std * np.stack([rng.standard_normal(width) for rng in rngs])
        for block, bound in self._clip:
            obs[:, block] = np.clip(obs[:, block], -bound, bound)
        return np.where(np.isfinite(obs), obs, 0.0).astype(np.float32)
