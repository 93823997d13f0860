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


def splice_jump(ref_at, t):
    """How much ``ref_at`` (times (1,) -> the env's reference outputs) jumps at episode time ``t``:
    CoM (m), velocity (m/s), orientation (rad), each foot (m) and gait phase."""
    import numpy as np

    from srbm import rotations as quat

    a, b = ref_at(np.array([t - 1e-7])), ref_at(np.array([t + 1e-7]))
    return {"p": np.abs(a["p"] - b["p"]).max(), "v": np.abs(a["v"] - b["v"]).max(),
            "q": float(quat.angle(a["q"], b["q"]).max()), "feet": np.abs(a["foot_pos"] - b["foot_pos"]).max(axis=-1)[0],
            "phase": abs((b["phase"] - a["phase"] + 0.5) % 1.0 - 0.5)[0]}
