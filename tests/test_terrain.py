"""Uneven ground (srbm.env.terrain): the heights the terrain event writes are where MuJoCo's own
ray casts find the floor, placed at each robot's start; bumps stay within their amplitude and off
the start; a flat height field walks like the plane."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch
from env_fixtures import SyntheticProvider, cassie_mjcf, compose

from srbm.env import make_env


def _env(terms=None, overrides=(), num_envs=2, seed=4):
    cfg = compose("reference", "none", list(overrides))
    randomization = {"name": "terrain", "terms": terms or {}}
    return make_env(cfg.env, cfg.reward, randomization, SyntheticProvider(), mjcf=cassie_mjcf(),
                    num_envs=num_envs, seed=seed)


def _floor_z(env, i, x, y):
    m, d = env.sim.models[i], env.sim.datas[i]
    geom = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(m, d, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
    assert geom[0] == env.layout.floor_geom
    return 2.0 - dist


def test_the_terrain_is_where_mujoco_finds_the_floor_from_each_robots_start():
    terms = {"terrain": {"func": "terrain", "params": {"amplitude": 0.05, "bump_size": 0.4, "flat": 0.5,
                                                       "step_height": 0.1, "step_at": 6.0}}}
    env = _env(terms, ["env.terrain.enabled=true"])
    env.reset()
    grid = env.terrain
    rng = np.random.default_rng(0)
    for i in range(env.num_envs):
        x0 = env.sim.datas[i].qpos[env.layout.pelvis_qpos_pos[0]]
        heights = grid.heights(env.sim.models[i])
        for _ in range(30):
            r, c = rng.integers(1, grid.nrow - 1), rng.integers(1, grid.ncol - 1)
            assert _floor_z(env, i, x0 + grid.x[c], grid.y[r]) == pytest.approx(heights[r, c], abs=1e-6)
        near = np.abs(grid.x) <= 0.5
        assert np.abs(heights[:, near]).max() < 1e-6                     # flat at the start
        before = (grid.x > 1.0) & (grid.x < 6.0)
        assert 0.03 < np.abs(heights[:, before]).max() <= 0.05 + 1e-9     # the bumps' amplitude
        after = grid.x >= 6.0
        assert heights[:, after].min() >= 0.1 - 0.05 - 1e-9 and heights[:, after].mean() == pytest.approx(0.1, abs=0.01)
    # each robot has its own draw
    assert not np.array_equal(grid.heights(env.sim.models[0]), grid.heights(env.sim.models[1]))


def test_a_flat_height_field_runs_like_the_plane():
    def heights(overrides):
        env = _env(None, overrides, num_envs=2)
        td = env.reset()
        out = []
        for _ in range(20):
            td["action"] = torch.zeros(2, 10)
            td = env.step(td)["next"]
            out.append(env.last_state.com[:, 2].copy())
        return np.array(out)
    plane, field = heights([]), heights(["env.terrain.enabled=true"])
    # the same fall of a zero action, until the robots hit the ground in chaotic ways
    assert np.abs(plane[:10] - field[:10]).max() < 3e-3
    assert plane[-1].max() < 0.4 and field[-1].max() < 0.4


def test_the_terrain_event_needs_the_height_field_and_room_for_its_heights():
    with pytest.raises(ValueError, match="env.terrain.enabled=true"):
        _env({"t": {"func": "terrain", "params": {"amplitude": 0.03}}})
    with pytest.raises(ValueError, match="outside env.terrain"):
        _env({"t": {"func": "terrain", "params": {"amplitude": 0.0, "step_height": 0.5, "step_at": 2.0}}},
             ["env.terrain.enabled=true"])


def test_the_robust_randomization_pushes_changes_speeds_and_shapes_the_ground():
    """conf/randomization/robust.yaml on a batch: within 10 s of steps, goals change, pushes land
    (within their force range) and every robot runs on its own bumps. A zero action falls within
    a second, so the events here start at once and come every 0.5 s."""
    fast = [f"randomization.terms.{t}.params.{k}={v}" for t in ("pushes", "speed_changes")
            for k, v in (("after", 0.0), ("mean_interval", 0.5))]
    cfg = compose("reference", "robust", ["env.terrain.enabled=true", *fast])
    env = make_env(cfg.env, cfg.reward, cfg.randomization, SyntheticProvider(), mjcf=cassie_mjcf(), num_envs=4, seed=1)
    td = env.reset()
    start = env.speed_goal
    forces, changed = [], np.zeros(4, bool)
    for _ in range(400):
        td["action"] = torch.zeros(4, 10)
        td = env.step(td)["next"]
        changed |= env.speed_goal != start
        forces += [np.linalg.norm(d.xfrc_applied[env.layout.pelvis_body, :2]) for d in env.sim.datas]
        done = td["done"].reshape(-1)
        if done.any():
            td = env.reset(td.set("_reset", done.reshape(-1, 1)))
            start = env.speed_goal
    forces = np.array(forces)
    assert changed.any() and (forces > 0).mean() > 0.005 and forces.max() <= 250 + 1e-9
    bumps = [np.abs(env.terrain.heights(m)).max() for m in env.sim.models]
    assert min(bumps) > 0.02 and max(bumps) <= 0.03 + 1e-6
