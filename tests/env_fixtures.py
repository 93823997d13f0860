"""Shared helpers for the environment tests: a synthetic running reference provider, configs."""

from __future__ import annotations

import os
from pathlib import Path

from srbm.env.synthetic import INERTIA, MASS, SyntheticProvider, running_trajectory  # noqa: F401

REPO = Path(__file__).resolve().parents[1]
CONF = REPO / "conf"


def cassie_mjcf() -> Path:
    env = os.environ.get("SRBM_CASSIE_MJCF")
    return Path(env) if env else Path(__file__).parents[1].parent / "shared/models/cassie/cassie.xml"


def compose(reward: str = "reference", randomization: str = "none", overrides=()):
    """env / reward / randomization configs composed by Hydra from conf/ (schemas registered)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra

    from srbm.env.schema import register_env_schemas

    register_env_schemas(ConfigStore.instance())
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            cfg = hydra_compose(config_name=None, overrides=[
                "+env=cassie", f"+reward={reward}", f"+randomization={randomization}", *overrides])
    finally:
        GlobalHydra.instance().clear()
    return cfg
