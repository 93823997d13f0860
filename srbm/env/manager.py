"""Declared terms and the manager base shared by rewards, terminations and randomization
events (after mjlab's ``ManagerTermBaseCfg``).

A term is declared in a config as ``{func, weight?, mode?, params}``: ``func`` names a function
in the manager's registry, ``params`` are its keyword arguments (checked against the function's
signature when the manager is built, so a typo fails then, not mid-training), ``weight`` is the
term's coefficient where the manager uses one and ``mode`` says when an event term applies
(managers with ``modes``). A manager built with ``skip_zero_weight`` keeps a zero-weight term in
its declaration but never computes it (a reward term switched off by an ablation costs nothing).

A manager's ``leading`` names the positional arguments its functions take before ``params``:
``("state",)`` for rewards and terminations (the batched :class:`~srbm.env.sim.StepState`; one
value per robot back), ``("sim", "i", "rng")`` for events.

A param may name a part of the robot instead of listing it: the string ``robot.<field>`` or
``robot.<field>.<key>`` (``bodies: robot.fall_bodies``, ``joints: robot.joint_groups.hip_roll``)
is looked up in the robot description the manager is built with
(:meth:`srbm.robot_model.RobotModel.part`), so one reward or termination YAML serves every robot
and a term built for the H1 cannot get Cassie's bodies.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from srbm.registry import Registry


@dataclass
class Term:
    """One built term: its name in the config, the function, its weight and its params."""

    name: str
    func: Callable[..., Any]
    weight: float = 1.0
    params: dict[str, Any] = field(default_factory=dict)
    mode: str | None = None

    def __call__(self, *args) -> Any:
        return self.func(*args, **self.params)


class TermManager:
    """Builds the declared terms of ``cfg["terms"]`` from ``registry``, in declaration order.

    ``kind`` names the terms in error messages ("reward term", "termination term");
    ``skip_zero_weight`` drops terms of weight 0 from :attr:`terms` (they stay in
    :attr:`declared`); ``default_weight`` applies where a term has no ``weight``; ``leading``
    are the positional arguments before ``params``; with ``modes``, each term has a ``mode``
    among them (``default_mode`` where it has none).
    """

    def __init__(self, cfg: Mapping[str, Any] | None, registry: Registry, *, kind: str,
                 skip_zero_weight: bool = False, default_weight: float = 1.0,
                 leading: tuple[str, ...] = ("state",), modes: tuple[str, ...] | None = None,
                 default_mode: str | None = None, robot=None) -> None:
        cfg = plain(cfg or {})
        self.kind = kind
        self.declared: list[str] = []
        self.terms: list[Term] = []
        for name, spec in dict(cfg.get("terms", {}) or {}).items():
            if not isinstance(spec, Mapping) or "func" not in spec:
                raise ValueError(f"{kind} {name!r} needs a func (declared as {{func, params}})")
            self.declared.append(str(name))
            weight = float(spec.get("weight", default_weight) if spec.get("weight") is not None
                           else default_weight)
            if skip_zero_weight and weight == 0.0:
                continue
            mode = None
            if modes is not None:
                mode = str(spec.get("mode") or default_mode)
                if mode not in modes:
                    raise ValueError(f"{kind} {name!r}: mode must be one of {modes}, not {mode!r}")
            func = registry.get(str(spec["func"]))
            params = {key: robot_part(value, robot, f"{kind} {name!r} params.{key}")
                      for key, value in plain(spec.get("params", {}) or {}).items()}
            try:
                inspect.signature(func).bind(*([None] * len(leading)), **params)
            except TypeError as exc:
                raise TypeError(f"{kind} {name!r} ({spec['func']}): {exc}") from None
            self.terms.append(Term(str(name), func, weight, params, mode))

    @property
    def names(self) -> list[str]:
        """Names of the terms that are computed."""
        return [t.name for t in self.terms]


ROBOT_PART_PREFIX = "robot."


def robot_part(value: Any, robot, where: str) -> Any:
    """``value``, or the robot's part it names (``"robot.fall_bodies"``); ``robot`` None: the
    default robot's description."""
    if not (isinstance(value, str) and value.startswith(ROBOT_PART_PREFIX)):
        return value
    from srbm.errors import ConfigError
    from srbm.robot_model import RobotModel

    try:
        return RobotModel.from_plain(robot).part(value[len(ROBOT_PART_PREFIX):])
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def plain(params: Any) -> Any:
    """OmegaConf containers -> plain Python (lists and dicts)."""
    from omegaconf import DictConfig, ListConfig, OmegaConf

    if isinstance(params, (DictConfig, ListConfig)):
        return OmegaConf.to_container(params, resolve=True)
    if isinstance(params, Mapping):
        return {k: plain(v) for k, v in params.items()}
    if isinstance(params, tuple):
        return list(params)
    return params
