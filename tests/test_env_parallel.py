"""The environment under ParallelEnv (spawned workers) and in a TorchRL Collector."""

from __future__ import annotations

import functools

import torch
from torchrl.envs import ParallelEnv
from torchrl.envs.utils import check_env_specs

from env_fixtures import SyntheticProvider, cassie_mjcf, compose
from srbm.env import make_env

MJCF = cassie_mjcf()


def _factory(num_envs: int = 2):
    cfg = compose("reference", "paper")
    return functools.partial(make_env, cfg.env, cfg.reward, cfg.randomization, SyntheticProvider(), mjcf=str(MJCF),
                             num_envs=num_envs, seed=0)


def test_parallel_env_and_collector():
    from torchrl.collectors import Collector

    penv = ParallelEnv(2, _factory(2))
    try:
        check_env_specs(penv, seed=0)
        assert penv.batch_size == (2, 2)
        collector = Collector(penv, policy=None, frames_per_batch=40, total_frames=80)
        batches = list(collector)
        collector.shutdown()
    finally:
        if not penv.is_closed:
            penv.close()
        torch.set_num_threads(1)
    assert len(batches) == 2
    for batch in batches:
        assert batch.numel() == 40
        assert torch.isfinite(batch["next", "reward"]).all()
        assert set(batch["next", "reward_terms"].keys()) >= {"velocity_x", "clock", "foot_height"}
    # the workers were seeded differently: their robots do not draw the same commands
    first = batches[0]["observation"][..., 41]
    assert not torch.allclose(first[0], first[1])
