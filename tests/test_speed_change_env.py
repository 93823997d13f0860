"""Speed steps through the TO's joined speed changes (srbm/env/speed_changes.py): the reference
spliced running -> speed change -> running at the end speed, continuous at both splices, the told
command following the change, and what a changing robot refuses.

The references: the session's running library (0.5-2.0 m/s) and the speed changes into 1.0 and
2.0 m/s built on it (conftest.py, ``reference_library``, ``speed_change_libraries``). Tolerances as
tests/test_turn_env.py's: the splices within 1e-5 (m, m/s) of continuous, the feet and the
orientation within 1e-5 of the running reference's own jump at the same phase of its loop.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import cassie_xml
from env_fixtures import compose as env_compose
from env_fixtures import splice_jump
from torchrl.envs.utils import check_env_specs

from srbm.env import make_env
from srbm.errors import ConfigError
from srbm.library import Library

TOL = 1e-5
STEP = {"step": {"func": "speed_step", "mode": "interval", "params": {"time": 0.5, "to": 1.0}}}


@pytest.fixture(scope="module")
def running(reference_library):
    return Library.load(reference_library)


def _env(running, transitions, terms=None, speed=2.0, num_envs=1, overrides=()):
    cfg = env_compose("reference", "none", ["env/observation=paper_turn", "env.pd.centre=reference",
                                            f"env.command.speed={speed}", "env.init.random_phase=false", *overrides])
    cfg.env.command.transitions = list(transitions)
    return make_env(cfg.env, cfg.reward, {"name": "steps", "terms": terms or {}}, running, mjcf=cassie_xml(),
                    num_envs=num_envs, seed=1)


def _run(env, steps, reset=True):
    told, times = [], []
    sl = env.obs_slices["commanded_speed"]
    if reset:
        env.reset()
    for _ in range(steps):
        out = env.step_arrays(np.zeros((1, 10)))
        told.append(float(out["observation"][0, sl][0]))
        times.append(float(env.episode_time[0]))
    return np.array(told), np.array(times)


def test_a_speed_step_splices_the_speed_change_in_continuously(running, speed_change_libraries):
    env = _env(running, speed_change_libraries, STEP)
    told, times = _run(env, 21)                       # the step is asked for at 0.5 s
    log = env.speed_change_log[0]
    assert len(log) == 1 and log[0]["from"] == 2.0 and log[0]["to"] == 1.0, log
    start, end = log[0]["start"], log[0]["end"]
    run2 = env.references()[0]
    assert run2.period == pytest.approx(running.reference(2.0).period)
    # it starts at the first left touch-down (running phase 0) after the request
    assert 0.5 <= start < 0.5 + run2.period + 1e-9
    assert ((env._t0[0] + start) / run2.period) % 1.0 == pytest.approx(0.0, abs=1e-6) or \
        ((env._t0[0] + start) / run2.period) % 1.0 == pytest.approx(1.0, abs=1e-6)
    # the 4 stances of the blended library entry
    change = Library.load(speed_change_libraries[0]).interpolate(2.0)
    assert end - start == pytest.approx(change.duration, abs=1e-9)
    # continuous at both splices: CoM and velocity exactly, feet and orientation as running's own seam
    seam = splice_jump(lambda t: {k: np.atleast_1d(v)[None] if np.ndim(v) < 2 else v[None]
                            for k, v in run2.at(float(t[0])).items()}, run2.period)
    for when in (start, end):
        jump = splice_jump(env.reference_at, when)
        assert jump["p"] < TOL and jump["v"] < TOL and jump["phase"] < TOL, (when, jump)
        assert jump["q"] < seam["q"] + TOL and np.all(jump["feet"] < seam["feet"] + TOL), (when, jump, seam)
    # the told command: 2.0 until the change starts, linear to 1.0 over it, then 1.0
    more, more_times = _run(env, 80, reset=False)
    told, times = np.concatenate([told, more]), np.concatenate([times, more_times])
    before, after = told[times <= start], told[times >= end]
    inside = (times > start) & (times < end)
    assert np.all(before == 2.0) and np.all(after == pytest.approx(1.0)) and inside.sum() > 10
    np.testing.assert_allclose(told[inside], 2.0 - (times[inside] - start) / (end - start), atol=1e-6)
    # afterwards: the 1.0 m/s running reference, its velocity at this phase
    ref = env.references()[0]
    assert ref.period == pytest.approx(running.reference(1.0).period)
    np.testing.assert_allclose(env.reference_at()["v"][0], ref.at(env._t0[0] + env.episode_time[0])["v"], atol=1e-12)
    assert not env._changing[0] and env.commands.speed[0] == 1.0


def test_the_reference_brakes_over_the_change_not_over_a_ramp(running, speed_change_libraries):
    """The change's own velocity, not a ramp of steady gaits: its first stance brakes (the SRBM
    solution's), and the reference's mean forward speed over the change lies between the two."""
    env = _env(running, speed_change_libraries, STEP)
    _run(env, 1)
    env.commands.request(0, 1.0)
    assert env.request_speed_change(0)
    start, end = env.speed_change_log[0][-1]["start"], env.speed_change_log[0][-1]["end"]
    t = np.linspace(start + 1e-6, end - 1e-6, 200)
    vx = np.array([env.reference_at(np.array([x]))["v"][0, 0] for x in t])
    assert vx[0] == pytest.approx(running.reference(2.0).at(env._t0[0] + start)["v"][0], abs=1e-3)
    assert 1.0 < vx.mean() < 2.0 and vx[-1] == pytest.approx(running.reference(1.0).at(0.0)["v"][0], abs=1e-3)


def test_a_small_step_is_ramped_and_a_changing_robot_takes_no_turn(running, speed_change_libraries):
    small = {"step": {"func": "speed_step", "mode": "interval", "params": {"time": 0.5, "to": 1.9}}}
    env = _env(running, speed_change_libraries, small)
    told, _ = _run(env, 40)
    assert env.speed_change_log[0] == [] and told[-1] == pytest.approx(1.9)
    env = _env(running, speed_change_libraries, STEP, overrides=["env.turns.reference=heading"])
    _run(env, 21)                                      # the change is scheduled at 0.5 s
    assert env._changing[0]
    assert env.request_turn(0, 90.0) == "changing speed"
    _run(env, 60, reset=False)
    assert not env._changing[0] and env.request_turn(0, 90.0) is None


def test_an_env_with_speed_changes_passes_check_env_specs(running, speed_change_libraries):
    terms = {"changes": {"func": "speed_changes", "mode": "interval", "params": {"mean_interval": 0.5, "after": 0.1}}}
    env = _env(running, speed_change_libraries, terms, num_envs=2)
    check_env_specs(env)
    td = env.reset()
    for _ in range(60):
        td["action"] = torch.zeros(2, 10)
        td = env.step(td)["next"]
    assert all(np.isfinite(env.reference_at()["p"]).ravel())


def test_bad_transition_libraries_are_config_errors(running, reference_library, tmp_path):
    with pytest.raises(ConfigError, match="env.command.transitions: .* is not a library"):
        _env(running, [str(tmp_path)])
    with pytest.raises(ConfigError, match="not joined speed changes"):
        _env(running, [str(reference_library)])
    with pytest.raises(ConfigError, match="transition_min"):
        _env(running, [], overrides=["env.command.transition_min=0"])


def test_a_preview_moves_the_references_as_the_simulated_steps_do(running, speed_change_libraries):
    """LocomotionEnv.preview_step (srbm/bench/speed_step.py's) advances the command stream and
    the references alone: the same references as simulated steps under the same request."""
    stepped, previewed = _env(running, speed_change_libraries, STEP), _env(running, speed_change_libraries)
    stepped.reset()
    previewed.reset()
    for k in range(70):
        if k == 20:                               # STEP's time, 0.5 s (the event fires a rounding earlier)
            previewed.commands.request(0, 1.0)
        stepped.step_arrays(np.zeros((1, 10)))
        previewed.preview_step()
        a, b = stepped.reference_at(), previewed.reference_at()
        np.testing.assert_allclose(a["p"], b["p"], atol=1e-12)
        assert float(stepped._speed[0]) == float(previewed._speed[0])
    schedule = [{k: v for k, v in e.items() if k != "requested"} for e in previewed.speed_change_log[0]]
    assert schedule and schedule == [{k: v for k, v in e.items() if k != "requested"} for e in stepped.speed_change_log[0]]


def test_the_speed_step_plot_draws_both_command_modes(running, speed_change_libraries, tmp_path):
    from srbm.viz.speed_step_plot import plot, reference_trace

    traces = {"ramp": reference_trace(_env(running, []), 1.0, 0.5, 2.5),
              "speed_changes": reference_trace(_env(running, speed_change_libraries), 1.0, 0.5, 2.5)}
    for mode, tr in traces.items():
        assert tr["told"][0] == 2.0 and tr["told"][-1] == pytest.approx(1.0), mode
        assert abs(tr["vx"][-20:].mean() - 1.0) < 0.1, mode
    # the speed change lands a braking foot further ahead of the CoM than the ramp's steady steps
    assert traces["speed_changes"]["foot_dx"].max() > traces["ramp"]["foot_dx"].max() + 0.05
    out = plot(traces, 2.0, 1.0, 0.5, tmp_path / "step.png")
    assert out.is_file() and out.stat().st_size > 10_000


def test_a_change_never_overshoots_the_goal(running, speed_change_libraries):
    """Ends at 1.0 and 2.0 m/s: from 2.0 no end speed lies on the way to a goal of 1.3, so it is
    ramped (the nearest end, 1.0, would overshoot it); a goal of 0.9 takes the change to 1.0."""
    from srbm.env.speed_changes import SpeedChangeLibraries

    libs = SpeedChangeLibraries(speed_change_libraries)
    assert libs.end_speeds == [1.0, 2.0]
    assert libs.toward(2.0, 1.3) is None and libs.toward(2.0, 0.9) == 1.0 and libs.toward(1.0, 2.4) == 2.0
    assert libs.toward(1.5, 1.2) is None and libs.toward(1.5, 1.0) == 1.0
    env = _env(running, speed_change_libraries)
    _run(env, 1)
    env.commands.request(0, 1.3)
    assert not env.request_speed_change(0)
    env.commands.request(0, 0.9)
    assert env.request_speed_change(0) and env.speed_change_log[0][-1]["to"] == 1.0
