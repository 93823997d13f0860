"""Termination terms by name and the manager that applies them (``conf/termination/*.yaml``).

A termination config is a dict of declared terms ``{func, params}`` (the machinery of
:mod:`srbm.env.manager`; a ``weight`` is accepted and ignored, except that a term of weight 0
is switched off). Each function takes the batched :class:`~srbm.env.sim.StepState` after the
step (with ``state.reward`` and ``state.diverged`` set) and returns a bool per robot: True where
the episode ends. The episode's reason is the first term, in declaration order, that fires;
``"termination_reason"`` holds its index in :attr:`TerminationManager.reasons` (0: ``none``).

* ``diverged``        the simulation blew up (required: a diverged robot is parked in the
  nominal pose and must not go on)
* ``fall_contact``    a geom of one of ``bodies`` touches the floor
* ``pelvis_height``   pelvis origin below ``min_height`` (m)
* ``tilt``            pelvis z axis more than ``max_angle`` (rad) from vertical
* ``reward_below``    this step's reward (normalised, in [0, 1]) below ``threshold``, after
  ``grace_steps`` steps of the episode
* ``com_distance``    robot CoM farther than ``max_distance`` (m) from the reference CoM, over
  ``axes``
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from srbm.env.manager import TermManager, plain
from srbm.env.sim import StepState
from srbm.registry import Registry

TERMINATION_TERMS: Registry[Callable[..., np.ndarray]] = Registry("termination term")
AXES = {"x": 0, "y": 1, "z": 2}


@TERMINATION_TERMS.register("diverged")
def diverged(state: StepState) -> np.ndarray:
    return np.asarray(state.diverged, bool)


@TERMINATION_TERMS.register("fall_contact")
def fall_contact(state: StepState, bodies: list[str] = ()) -> np.ndarray:
    try:
        ids = [state.body_id[b] for b in bodies]
    except KeyError as exc:
        raise KeyError(f"fall_contact: the model has no body {exc.args[0]!r}") from None
    if not ids:
        return np.zeros(state.floor_contact.shape[0], bool)
    return state.floor_contact[:, ids].any(axis=1)


@TERMINATION_TERMS.register("pelvis_height")
def pelvis_height(state: StepState, min_height: float = 0.4) -> np.ndarray:
    return state.pelvis_pos[:, 2] < float(min_height)


@TERMINATION_TERMS.register("tilt")
def tilt(state: StepState, max_angle: float = 0.8) -> np.ndarray:
    return np.arccos(np.clip(state.pelvis_rot[:, 2, 2], -1.0, 1.0)) > float(max_angle)


@TERMINATION_TERMS.register("reward_below")
def reward_below(state: StepState, threshold: float = 0.4, grace_steps: int = 0) -> np.ndarray:
    low = np.asarray(state.reward, float) < float(threshold)
    if grace_steps > 0:
        low &= np.asarray(state.steps) > int(grace_steps)
    return low


@TERMINATION_TERMS.register("com_distance")
def com_distance(state: StepState, max_distance: float = 0.5, axes: list[str] = ("x", "y", "z")) -> np.ndarray:
    idx = [AXES[a] for a in axes]
    return np.linalg.norm(state.com[:, idx] - state.ref["p"][:, idx], axis=1) > float(max_distance)


class TerminationManager(TermManager):
    """The declared termination terms; :meth:`compute` gives each robot's reason code."""

    def __init__(self, cfg: Mapping[str, Any], robot=None) -> None:
        super().__init__(plain(cfg or {}), TERMINATION_TERMS, kind="termination term", skip_zero_weight=True,
                         robot=robot)
        if not any(t.func is diverged for t in self.terms):
            raise ValueError("the termination config needs a term of func 'diverged' "
                             "(a diverged simulation must end its episode)")
        self.reasons: tuple[str, ...] = ("none", *self.names)

    def compute(self, state: StepState) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(reason code (N,) int64: 0 none, k the k-th term, the first that fires; each term's flags)."""
        n = state.qpos.shape[0]
        code = np.zeros(n, np.int64)
        flags = {}
        for k, term in enumerate(self.terms, start=1):
            fired = np.asarray(term(state), bool).reshape(n)
            flags[term.name] = fired
            code = np.where((code == 0) & fired, k, code)
        return code, flags


DEFAULT = "roadrunner"   # conf/config.yaml's default termination option


def default_config(name: str = DEFAULT) -> dict[str, Any]:
    """``conf/termination/<name>.yaml`` as a plain dict (for callers without a termination group)."""
    from pathlib import Path

    from omegaconf import OmegaConf

    from srbm.env.schema import TerminationConfig

    path = Path(__file__).resolve().parents[2] / "conf" / "termination" / f"{name}.yaml"
    cfg = OmegaConf.load(path)
    cfg.pop("defaults", None)
    # on its schema, as Hydra composes it (a YAML states only what differs from the schema)
    return OmegaConf.to_container(OmegaConf.merge(OmegaConf.structured(TerminationConfig), cfg), resolve=True)
