"""Randomization events on the term-manager base (srbm.env.manager): ``{func, mode, params}``,
params checked against the function's signature when the manager is built, each term applied
in its own mode only, draws from the robot's generator."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from srbm.env.manager import TermManager
from srbm.env.randomization import RandomizationManager


def _sim(n: int = 2, base_substeps: int = 50):
    return SimpleNamespace(substeps=[base_substeps] * n, base_substeps=base_substeps)


def test_events_share_the_term_manager_base():
    manager = RandomizationManager({"terms": {"rate": {"func": "policy_rate", "params": {"range": [0.9, 1.1]}}}})
    assert isinstance(manager, TermManager) and manager.names == ["rate"]
    assert manager.terms[0].mode == "reset"                              # the default mode
    assert manager.terms[0].params == {"range": [0.9, 1.1]}


def test_a_term_applies_in_its_own_mode_only_and_draws_from_the_robots_generator():
    manager = RandomizationManager({"terms": {
        "at_start": {"func": "policy_rate", "mode": "startup", "params": {"range": [0.5, 0.6]}}}})
    sim = _sim()
    manager.apply("reset", sim, 1, np.random.default_rng(3))
    assert sim.substeps == [50, 50]                                      # not its mode: untouched
    manager.apply("startup", sim, 1, np.random.default_rng(3))
    factor = np.random.default_rng(3).uniform(0.5, 0.6)                  # the same draw, by hand
    assert sim.substeps == [50, int(round(50 / factor))] and 83 <= sim.substeps[1] <= 100


def test_params_and_modes_are_checked_when_the_manager_is_built():
    with pytest.raises(TypeError, match="'rate' \\(policy_rate\\).*rnage"):
        RandomizationManager({"terms": {"rate": {"func": "policy_rate", "params": {"rnage": [0.9, 1.1]}}}})
    with pytest.raises(ValueError, match="mode must be one of"):
        RandomizationManager({"terms": {"rate": {"func": "policy_rate", "mode": "every_step"}}})
    with pytest.raises(KeyError, match="unknown randomization term 'policy_rat'"):
        RandomizationManager({"terms": {"rate": {"func": "policy_rat"}}})
    with pytest.raises(ValueError, match="needs a func"):
        RandomizationManager({"terms": {"rate": {"mode": "reset"}}})


def test_a_push_gives_the_robot_force_times_duration_of_momentum():
    """``push`` (mode interval) on robots in the air: the pushed robot's linear momentum gains
    force x duration in the push's direction over its unpushed twin (same seed, same actions;
    gravity and the internal PD torques are the same on both), also with a step length that does
    not divide the window (47 substeps instead of 20, as the policy-rate randomization draws)."""
    import mujoco

    from env_fixtures import SyntheticProvider, cassie_mjcf, compose
    from srbm.env import make_env

    force, duration, direction = 150.0, 0.1, 30.0
    push = {"push": {"func": "push", "mode": "interval",
                     "params": {"force": force, "direction_deg": direction, "duration": duration, "time": 0.05}}}
    cfg = compose("reference", "none", ["env.init.random_phase=false"])
    envs = {}
    for name, terms in (("pushed", push), ("free", {})):
        env = make_env(cfg.env, cfg.reward, {"name": name, "terms": terms}, SyntheticProvider(), mjcf=cassie_mjcf(),
                       num_envs=2, seed=0)
        env.reset_arrays()
        env.sim.substeps[1] = 47
        for i, d in enumerate(env.sim.datas):
            d.qpos[2] += 3.0                                  # 3 m up: no contact for the whole test
            mujoco.mj_forward(env.sim.models[i], d)
        envs[name] = env
    mass = float(envs["free"].sim.models[0].body_subtreemass[envs["free"].layout.pelvis_body])
    momentum = {}
    for name, env in envs.items():
        start = env.sim.read().com_vel.copy()
        for _ in range(12):           # 0.3 s at 20 substeps: the window and after (a done flag ends nothing here)
            assert not env.step_arrays(np.zeros((2, 10)))["diverged"].any()
        assert not env.sim.read().floor_contact.any()
        momentum[name] = mass * (env.sim.read().com_vel - start)
    gained = momentum["pushed"] - momentum["free"]
    angle = np.radians(direction)
    expected = force * duration * np.array([np.cos(angle), np.sin(angle), 0.0])
    # MuJoCo integrates in joint coordinates, where the bodies' Cartesian momentum is conserved only
    # to the timestep's order (measured: up to 7e-4 of the impulse at 1.25 ms); a push applied once per
    # step instead of on whole steps, or to one step too many, would be off by 25 %
    np.testing.assert_allclose(gained, np.broadcast_to(expected, gained.shape), rtol=0, atol=2e-3 * force * duration)
    assert np.all(np.abs(momentum["free"][:, :2]) < 1e-3)      # no horizontal force on the twin


def _push_sim():
    """A stand-in sim for the push terms: one robot, 25 ms steps, the pelvis as body 1."""
    return SimpleNamespace(substeps=[50], base=SimpleNamespace(opt=SimpleNamespace(timestep=0.0005)),
                           datas=[SimpleNamespace(xfrc_applied=np.zeros((2, 6)))], layout=SimpleNamespace(pelvis_body=1))


def test_random_pushes_come_at_the_stated_rate_with_their_drawn_impulse():
    """``random_pushes`` on a stand-in sim: about one push per mean_interval after ``after``,
    one at a time, each held for its drawn duration: the wrench integrates to force x duration,
    the force within its range; a new episode (t back to 0) drops a push in progress."""
    from srbm.env.randomization import random_pushes

    sim = _push_sim()
    rng = np.random.default_rng(1)
    step, impulses, current, t = 0.025, [], None, 0.0
    for _ in range(40_000):                                   # 1000 s
        random_pushes(sim, 0, rng, t=t, force=[50, 250], duration=[0.05, 0.2], mean_interval=4.0, after=1.0)
        push = sim._random_pushes[0]
        f = sim.datas[0].xfrc_applied[1, :2].copy()
        if push is not None and push is not current:
            current = push
            impulses.append([np.hypot(push[2], push[3]), push[1] - push[0], 0.0])
        if push is not None:
            impulses[-1][2] += np.linalg.norm(f) * step
        else:
            assert not f.any()
        t += step
    impulses = np.array(impulses)
    assert 180 < len(impulses) < 280                          # (1000 s minus the pushes) / 4 s
    assert impulses[:, 0].min() >= 50 and impulses[:, 0].max() <= 250
    np.testing.assert_allclose(impulses[:-1, 2], impulses[:-1, 0] * impulses[:-1, 1], rtol=1e-9)   # the last may run on
    random_pushes(sim, 0, rng, t=0.0, mean_interval=1e9)      # a new episode: nothing left over
    assert sim._random_pushes[0] is None and not sim.datas[0].xfrc_applied.any()


def _gait_state(t: float, period: float = 0.8, heading: float = 0.7):
    """A hand-made reference gait at ``t``: the left foot swings over the first half of each
    period, the right over the second, a stance of both never; heading ``heading``."""
    phase = (t / period) % 1.0
    left_swing = phase < 0.5
    progress = (phase % 0.5) / 0.5
    contact = np.array([[not left_swing, left_swing]])
    swing = np.array([[progress if left_swing else 0.0, 0.0 if left_swing else progress]])
    return SimpleNamespace(ref={"contact": contact, "swing_progress": swing, "heading": np.array([heading])})


def test_swing_pushes_start_late_in_a_swing_towards_the_swinging_foot():
    """``swing_pushes`` on a stand-in sim and a hand-made gait: every push starts while a foot is
    in the second half of its swing, goes towards that foot's side of the heading within the
    spread, integrates to force x duration; about one per mean_interval plus the wait for a late
    swing; nothing before ``after``, and nothing without a state."""
    from srbm.env.randomization import swing_pushes

    sim = _push_sim()
    rng = np.random.default_rng(2)
    step, heading, pushes, current, t = 0.025, 0.7, [], None, 0.0
    for _ in range(40_000):                                   # 1000 s
        state = _gait_state(t, heading=heading)
        swing_pushes(sim, 0, rng, t=t, state=state, force=[150, 250], duration=[0.05, 0.15], mean_interval=4.0,
                     after=1.0, swing_progress=[0.5, 1.0], spread_deg=20.0)
        push = sim._swing_pushes[0][1]
        f = sim.datas[0].xfrc_applied[1, :2].copy()
        if push is not None and push is not current:
            current = push
            foot = 0 if not state.ref["contact"][0, 0] else 1
            pushes.append([t, foot, state.ref["swing_progress"][0, foot], np.arctan2(push[3], push[2]),
                           np.hypot(push[2], push[3]), push[1] - push[0], 0.0])
        if push is not None:
            pushes[-1][6] += np.linalg.norm(f) * step
        else:
            assert not f.any()
        t += step
    pushes = np.array(pushes)
    assert pushes[:, 0].min() >= 1.0
    assert np.all(pushes[:, 2] >= 0.5) and np.all(pushes[:, 2] <= 1.0)
    side = np.where(pushes[:, 1] == 0, 1.0, -1.0)             # the left foot: towards the heading's left
    off = (pushes[:, 3] - (heading + side * np.pi / 2) + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(off).max() <= np.radians(20.0) + 1e-9 and np.abs(off).max() > np.radians(15.0)
    assert 0.3 < np.mean(pushes[:, 1] == 0) < 0.7             # both feet
    # an armed push waits 0.2 s on average (a late half-swing every 0.4 s) and lasts 0.1 s
    assert 180 < len(pushes) < 260
    np.testing.assert_allclose(pushes[:-1, 6], pushes[:-1, 4] * pushes[:-1, 5], rtol=1e-9)
    swing_pushes(sim, 0, rng, t=0.0, state=None, mean_interval=1e-9)   # a new episode, no state yet
    assert sim._swing_pushes[0][1] is None and not sim.datas[0].xfrc_applied.any()


def test_swing_pushes_read_the_envs_reference():
    """In the env (``randomization=robust_swing`` with a push armed at every step): a push comes,
    and at its first step the reference has the foot on the push's side late in its swing."""
    from env_fixtures import SyntheticProvider, cassie_mjcf, compose
    from srbm.env import make_env

    cfg = compose("reference", "robust_swing", ["randomization.terms.swing_pushes.params.mean_interval=0.001",
                                                "randomization.terms.swing_pushes.params.after=0.1",
                                                "~randomization.terms.pushes", "~randomization.terms.speed_changes",
                                                "~randomization.terms.terrain"])
    env = make_env(cfg.env, cfg.reward, cfg.randomization, SyntheticProvider(), mjcf=cassie_mjcf(), num_envs=1, seed=0)
    env.reset_arrays()
    pelvis = env.layout.pelvis_body
    found = []
    for _ in range(40):
        ref = env.last_state.ref
        contact, progress = ref["contact"][0].copy(), ref["swing_progress"][0].copy()
        env.step_arrays(np.zeros((1, env.num_motors)))
        f = env.sim.datas[0].xfrc_applied[pelvis, :2].copy()
        if np.any(f) and not found:
            found = [contact, progress, f]
    assert found, "no push in 1 s with one armed at every step"
    contact, progress, f = found
    foot = int(np.flatnonzero(~contact.astype(bool))[0])
    assert 0.5 <= progress[foot] <= 1.0
    lateral = -np.sin(ref["heading"][0]) * f[0] + np.cos(ref["heading"][0]) * f[1]
    assert np.sign(lateral) == (1.0 if foot == 0 else -1.0)
