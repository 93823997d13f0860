"""What the RL work reads: the composed config as plain data, built once at the edge.

``srbm.tasks`` turns the Hydra config into an :class:`RLRun` (one conversion,
:func:`srbm.tasks.rl_config.rl_run`); everything in :mod:`srbm.rl` and :mod:`srbm.env` below it
takes these plain dicts and the :class:`~srbm.rl.schema.TrainConfig` dataclass, never a
``DictConfig``. A test builds one directly with :meth:`RLRun.from_plain`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from srbm.rl.schema import TrainConfig, from_plain


@dataclass(frozen=True)
class RLRun:
    config: dict[str, Any]                # the whole composed config (checkpoints save it; a resume compares it)
    train: TrainConfig
    env: dict[str, Any]
    reward: dict[str, Any] | None
    randomization: dict[str, Any] | None
    termination: dict[str, Any] | None    # None: srbm.env.terminations' default
    seed: int = 0
    mjcf: str | None = None               # robot.mjcf (None: the default model search)
    resume: str | None = None             # train.resume, else the top-level resume
    init_from: str | None = None          # train.init_from: networks to start from (srbm.rl.resume)

    @classmethod
    def from_plain(cls, config: Mapping[str, Any]) -> "RLRun":
        """From the plain composed config (``OmegaConf.to_container(cfg, resolve=True)``)."""
        config = dict(config)
        train = from_plain(TrainConfig, config.get("train") or {})
        robot = config.get("robot") or {}
        mjcf = robot.get("mjcf")
        return cls(config=config, train=train, env=dict(config.get("env") or {}),
                   reward=config.get("reward"), randomization=config.get("randomization"),
                   termination=config.get("termination"), seed=int(config.get("seed") or 0),
                   mjcf=None if mjcf is None else str(mjcf),
                   resume=train.resume or config.get("resume") or None,
                   init_from=train.init_from or None)
