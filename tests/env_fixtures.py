"""Shared helpers for the environment tests: a synthetic running reference provider, configs."""

from __future__ import annotations

import os
from pathlib import Path

from srbm.bench.synthetic_reference import INERTIA, MASS, SyntheticProvider, running_trajectory  # noqa: F401

REPO = Path(__file__).resolve().parents[1]
CONF = REPO / "conf"


def cassie_mjcf() -> Path:
    env = os.environ.get("SRBM_CASSIE_MJCF")
    return Path(env) if env else Path(__file__).parents[1].parent / "shared/models/cassie/cassie.xml"


# what an env on the synthetic reference needs (it has no full-body states): episodes start
# standing. A test on a library passes env.init.mode=reference
SYNTHETIC = ("env.init.mode=standing",)


def compose(reward: str = "reference", randomization: str = "none", overrides=()):
    """env / reward / randomization configs composed by Hydra from conf/ (``srbm.config.compose``),
    with the robot they run (its description and PD loop fill the env's)."""
    from srbm.config import compose as compose_config

    return compose_config(["+robot=cassie", "+env=cassie", f"+reward={reward}", f"+randomization={randomization}",
                           *SYNTHETIC, *overrides], config_name=None)
