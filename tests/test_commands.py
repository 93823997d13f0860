"""Commanded speeds that change mid-episode (srbm.env.commands): the goal is reached at the
stated rate, the robot is told the reference's speed, and the reference switches with its gait
phase and its CoM path kept (re-checked here against the library's own references)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import cassie_xml
from env_fixtures import compose as env_compose

from srbm import Library
from srbm.env import make_env
from srbm.env.commands import SpeedCommands


def test_the_commanded_speed_reaches_its_goal_at_the_rate_and_rounds_to_the_quantum():
    c = SpeedCommands(2, rate=2.0, quantum=0.1, speed_range=(0.5, 3.0))
    c.reset(0, 3.0)
    c.reset(1, 1.234)
    c.request(0, 0.2)                      # clipped to the range
    assert c.goal[0] == 0.5 and list(c.moving) == [True, False]
    c.advance(np.array([0.25, 0.25]))
    assert c.speed[0] == pytest.approx(2.5) and c.speed[1] == 1.234
    assert c.reference_speed(0) == pytest.approx(2.5) and c.reference_speed(1) == 1.234   # settled: exact
    c.advance(np.array([0.03, 0.03]))      # 2.44 -> the 0.1 grid
    assert c.reference_speed(0) == pytest.approx(2.4)
    c.advance(np.array([10.0, 10.0]))
    assert c.speed[0] == 0.5 and not c.moving.any()
    c.request(1, 2.234, ramp=2.0)          # a ramp slower than the rate: 0.5 m/s²
    c.advance(np.array([1.0, 1.0]))
    assert c.speed[1] == pytest.approx(1.734)
    with pytest.raises(ValueError, match="rate"):
        SpeedCommands(1, rate=0.0, quantum=0.1, speed_range=(0, 1))


@pytest.fixture(scope="module")
def library(reference_library):
    return Library.load(reference_library)


def _env(library, terms, speed, centre="reference"):
    cfg = env_compose("reference", "none", [f"env.pd.centre={centre}", "env.init.mode=reference",
                                             f"env.command.speed={speed}", "env.init.random_phase=false"])
    randomization = {"name": "steps", "terms": terms}
    return make_env(cfg.env, cfg.reward, randomization, library, mjcf=cassie_xml(), num_envs=1, seed=3)


def test_a_speed_step_moves_the_command_and_the_reference_continuously(library):
    """2.0 -> 0.5 m/s at 0.5 s: the observed command falls at 2 m/s² (0.1 m/s grid) to 0.5; the
    reference's phase advances at 1/period of the reference in use, never jumping; its CoM moves
    by at most a step of the faster run; at the end it is the 0.5 m/s library entry's."""
    env = _env(library, {"step": {"func": "speed_step", "mode": "interval", "params": {"time": 0.5, "to": 0.5}}}, 2.0)
    td = env.reset()
    sl = env.obs_slices["commanded_speed"]
    told, goal, p, phase, periods = [], [], [], [], []
    for _ in range(80):                     # 2 s
        td["action"] = torch.zeros(1, 10)
        td = env.step(td)["next"]
        told.append(float(td["observation"][0, sl]))
        goal.append(float(env.speed_goal[0]))
        ref = env.reference_at()
        p.append(ref["p"][0].copy())
        phase.append(float(ref["phase"][0]))
        periods.append(env.references()[0].period)
    told, p, phase, periods = np.array(told), np.array(p), np.array(phase), np.array(periods)
    dt = env.policy_dt
    assert told[:19].tolist() == [2.0] * 19 and goal[-1] == 0.5 and told[-1] == pytest.approx(0.5)
    # 2 m/s² on the 0.1 grid: 0.75 s from 2.0 to 0.5, each step at most 0.05 m/s (+ rounding)
    falling = np.flatnonzero((told < 2.0) & (told > 0.5))
    assert np.all(np.diff(told) <= 1e-12) and np.abs(np.diff(told)).max() <= 0.1 + 1e-6
    assert (falling[-1] - falling[0] + 2) * dt == pytest.approx(0.75, abs=2 * dt)
    # the phase advances by dt / period of the reference in use at every step (no jump)
    step = (np.diff(phase) % 1.0)
    np.testing.assert_allclose(step, dt / periods[1:], rtol=0.0, atol=1e-9)
    # the CoM path: steps no longer than the fast run's per-step travel plus the sway
    assert np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).max() < 2.0 * dt + 0.02
    assert np.all(np.diff(p[:, 0]) > 0)
    # at the end: the 0.5 m/s entry's reference, its velocity at this phase
    end = env.references()[0]
    assert end.period == pytest.approx(library.reference(0.5).period)
    np.testing.assert_allclose(env.reference_at()["v"][0], end.at(env._t0[0] + env.episode_time[0])["v"], atol=1e-12)


def test_an_interval_term_cannot_be_given_the_env_context_as_a_param():
    from srbm.env.randomization import RandomizationManager

    with pytest.raises(TypeError, match="'t' is given by the env"):
        RandomizationManager({"terms": {"s": {"func": "speed_step", "mode": "interval", "params": {"t": 1.0}}}})


def test_training_schedules_draw_goals_inside_the_range_at_the_stated_mean_interval():
    from types import SimpleNamespace

    c = SpeedCommands(1, rate=2.0, quantum=0.1, speed_range=(0.5, 3.0))
    c.reset(0, 1.0)
    from srbm.env.commands import speed_changes

    sim = SimpleNamespace(substeps=[50], base=SimpleNamespace(opt=SimpleNamespace(timestep=0.0005)))
    rng = np.random.default_rng(0)
    goals, t = [], 0.0
    for _ in range(40_000):                  # 1000 s of 25 ms steps
        before = c.goal[0]
        speed_changes(sim, 0, rng, t=t, commands=c, mean_interval=4.0, after=0.0)
        if c.goal[0] != before:
            goals.append(c.goal[0])
        t += 0.025
    assert 200 < len(goals) < 300            # 250 expected
    assert min(goals) >= 0.5 and max(goals) <= 3.0
