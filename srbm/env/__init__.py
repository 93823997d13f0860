"""The Cassie RL environment (paper section V): builders, term registries and schemas.

``make_env(env_cfg, reward_cfg, randomization_cfg, provider, mjcf=None, num_envs=1, seed=0,
device="cpu", termination_cfg=None)`` builds the environment named by ``env_cfg.backend`` (``mujoco``: CPU MuJoCo,
batched in one process; ``jiminy``: the same environment on Jiminy's Cassie, ``env/sim=jiminy``,
:mod:`srbm.env.jiminy_sim`; a GPU backend registers itself in :data:`ENV_BACKENDS`).

A *reference provider* is any object with ``.speed_range -> (lo, hi)`` and
``.reference(speed) -> srbm.looped_reference.LoopedReference``.
"""

from __future__ import annotations

from typing import Any, Callable

from srbm.registry import Registry

ENV_BACKENDS: Registry[Callable[..., Any]] = Registry("environment backend")


@ENV_BACKENDS.register("mujoco")
def _mujoco_backend(env_cfg, reward_cfg, randomization_cfg, provider, **kwargs):
    from srbm.env.locomotion_env import LocomotionEnv
    return LocomotionEnv(env_cfg, reward_cfg, randomization_cfg, provider, **kwargs)


@ENV_BACKENDS.register("jiminy")
def _jiminy_backend(env_cfg, reward_cfg, randomization_cfg, provider, **kwargs):
    from srbm.env.jiminy_sim import JiminyLocomotionEnv   # imports jiminy_py only when it is built
    return JiminyLocomotionEnv(env_cfg, reward_cfg, randomization_cfg, provider, **kwargs)


def make_env(env_cfg, reward_cfg, randomization_cfg, provider, mjcf=None, num_envs: int = 1,
             seed: int = 0, device="cpu", termination_cfg=None):
    """The environment for these configs (a TorchRL ``EnvBase`` of batch size ``[num_envs]``);
    ``termination_cfg`` None: ``conf/termination/roadrunner.yaml``."""
    backend = "mujoco"
    if env_cfg is not None and hasattr(env_cfg, "get"):
        backend = env_cfg.get("backend", backend) or backend
    elif env_cfg is not None and hasattr(env_cfg, "backend"):
        backend = env_cfg.backend
    return ENV_BACKENDS.get(str(backend))(env_cfg, reward_cfg, randomization_cfg, provider, mjcf=mjcf,
                                          num_envs=num_envs, seed=seed, device=device,
                                          termination_cfg=termination_cfg)


__all__ = ["ENV_BACKENDS", "make_env"]
