"""Turn commands in the environment (issue 24, srbm/env/turns.py): the reference spliced running ->
joined turn -> running in the new heading, the heading frame of the observation and the rewards.

The references: the session's running library and the joined turn libraries built on it at 1.5
and 2.0 m/s (conftest.py, ``reference_library``, ``turn_libraries``).

Tolerances: the splices are within 1e-5 (m, m/s, rad) of continuous, or within 1e-5 of the
running reference's own jump at the same phase of its loop (its swing foot's stored point and its
loop closure in orientation, 4e-3 rad, jump there too).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from conftest import REPO, cassie_xml, run_cli
from env_fixtures import compose as env_compose
from env_fixtures import splice_jump

from srbm import rotations as quat
from srbm.env import make_env
from srbm.errors import ConfigError
from srbm.library import Library

TOL = 1e-5


@pytest.fixture(scope="module")
def running(reference_library, turn_libraries):
    """The running library, with the turn libraries joined to it (``_env`` reads them)."""
    TURN_LIBS.clear()
    TURN_LIBS.update(turn_libraries)
    return Library.load(reference_library)


TURN_LIBS: dict[str, str] = {}


def _env(running, terms=None, speed=2.0, observation="paper_turn", num_envs=1, overrides=(), reward="reference"):
    cfg = env_compose(reward, "none", [f"env/observation={observation}", "env.pd.centre=reference",
                                       f"env.command.speed={speed}", "env.init.random_phase=false", *overrides])
    if "env.turns.reference=heading" not in overrides:
        cfg.env.turns.libraries = TURN_LIBS
    return make_env(cfg.env, cfg.reward, {"name": "turns", "terms": terms or {}}, running, mjcf=cassie_xml(),
                    num_envs=num_envs, seed=1)



@pytest.mark.parametrize("angle", [90.0, -90.0])
def test_the_spliced_reference_is_continuous_at_both_splices(running, angle):
    env = _env(running)
    env.reset()
    env.step_arrays(np.zeros((1, 10)))
    assert env.request_turn(0, angle) is None
    log = env.turn_log[0][-1]
    run = env.references()[0]
    phi = 0.0 if angle > 0 else 0.5           # the lead foot's touch-down: left at 0, right at 0.5
    seam = splice_jump(lambda t: {k: np.atleast_1d(v)[None] if np.ndim(v) < 2 else v[None]
                            for k, v in run.at(float(t[0])).items()}, (1.0 + phi) * run.period)
    for key in ("start", "end"):
        jump = splice_jump(env.reference_at, log[key])
        assert jump["p"] < TOL and jump["v"] < TOL and jump["phase"] < TOL, (key, jump)
        assert jump["q"] < seam["q"] + TOL, (key, jump, seam)
        assert np.all(jump["feet"] < seam["feet"] + TOL), (key, jump, seam)
        assert np.all((jump["feet"] < TOL) | (np.abs(jump["feet"] - seam["feet"]) < TOL)), (key, jump, seam)
    # the turn starts at the lead foot's touch-down and lasts 3 running periods
    assert ((env._t0[0] + log["start"]) / run.period - phi + 0.5) % 1.0 == pytest.approx(0.5, abs=1e-6)
    assert log["end"] - log["start"] == pytest.approx(3 * run.period, rel=1e-5)
    assert env.request_turn(0, angle) == "turning"          # a turn during a turn is refused


def test_after_a_left_turn_at_2_mps_the_reference_and_the_path_head_90_degrees(running):
    env = _env(running, {"turn": {"func": "turn", "mode": "interval", "params": {"time": 0.2, "angle": 90}}})
    td = env.reset()
    for _ in range(int(3.0 / env.policy_dt)):            # request at 0.2 s, the turn ends by ~2.4 s
        td["action"] = torch.zeros(1, 10)
        td = env.step(td)["next"]
    log = env.turn_log[0]
    assert len(log) == 1 and env._time[0] > log[0]["end"]
    ref = env.reference_at()
    state = env.last_state
    run_yaw = float(quat.yaw(env.references()[0].at(0.0)["q"]))   # the running cycle's own yaw at phase 0
    later = env.reference_at(env.episode_time + 0.5)
    assert ref["heading"][0] == pytest.approx(np.pi / 2, abs=1e-9)
    assert np.degrees(np.arctan2(*(later["p"][0, 1::-1] - ref["p"][0, 1::-1]))) == pytest.approx(90.0, abs=3.0)
    assert np.degrees(quat.yaw(ref["q"][0]) - run_yaw) == pytest.approx(90.0, abs=3.0)   # the gait's yaw sway
    assert np.degrees(state.path[0, 2]) == pytest.approx(90.0, abs=0.1)
    assert state.target_heading[0] == pytest.approx(state.path[0, 2])
    assert float(ref["turn_progress"][0]) == 0.0 and not env._turning[0]


def test_an_env_with_turn_events_passes_check_env_specs(running):
    from torchrl.envs.utils import check_env_specs

    env = _env(running, {"turn": {"func": "turn", "mode": "interval", "params": {"time": 0.0, "angle": -90}},
                         "random": {"func": "random_turns", "mode": "interval", "params": {"probability": 1.0}}},
               num_envs=2)
    check_env_specs(env, seed=0)
    assert env.obs_slices["heading_command"].stop - env.obs_slices["heading_command"].start == 2
    assert env.observation_spec["observation"].shape[-1] == 50


def _rotated(state, angle: float):
    """The same robot state turned by ``angle`` about the world z axis through the origin, with its
    command, path and heading frame turned with it."""
    s = copy.deepcopy(state)
    R = quat.yaw_matrix(angle)
    qz = quat.from_yaw(angle)
    vec = lambda v: v @ R.T                                          # noqa: E731
    for name in ("pelvis_pos", "com", "com_vel", "angmom", "foot_pos", "foot_vel", "foot_grf"):
        setattr(s, name, vec(getattr(s, name)))
    s.pelvis_quat = quat.canonical(quat.mul(qz, s.pelvis_quat))
    s.pelvis_rot = np.einsum("ij,njk->nik", R, s.pelvis_rot)
    s.foot_quat = quat.mul(qz, s.foot_quat)
    s.qpos = s.qpos.copy()
    s.qpos[:, 0:3] = vec(s.qpos[:, 0:3])
    s.qpos[:, 3:7] = quat.mul(qz, s.qpos[:, 3:7])
    s.path = s.path.copy()
    s.path[:, :2] = s.path[:, :2] @ R[:2, :2].T
    s.path[:, 2] += angle
    s.heading = s.heading + angle
    s.target_heading = s.target_heading + angle
    ref = dict(s.ref)
    for name in ("p", "v", "foot_pos", "foot_force"):
        ref[name] = vec(ref[name])
    ref["q"] = quat.mul(qz, ref["q"])
    s.ref = ref
    return s


def test_the_observation_and_the_reward_are_the_same_for_the_same_state_turned_90_degrees(running):
    env = _env(running, {"turn": {"func": "turn", "mode": "interval", "params": {"time": 0.0, "angle": 90}}})
    td = env.reset()
    for _ in range(30):                                     # into the turn
        td["action"] = torch.zeros(1, 10)
        td = env.step(td)["next"]
    state = env.last_state
    assert 0 < state.ref["turn_progress"][0] < 1
    turned = _rotated(state, np.pi / 2)
    obs = env.observations.compute(env, state, env._rngs)
    obs_turned = env.observations.compute(env, turned, env._rngs)
    np.testing.assert_allclose(obs_turned, obs, atol=1e-5)
    rewards = env.rewards.compute(state)[2]
    for name, value in env.rewards.compute(turned)[2].items():
        np.testing.assert_allclose(value, rewards[name], atol=1e-6, err_msg=name)


def test_a_turn_angle_without_a_library_is_one_line(running):
    with pytest.raises(ConfigError, match=r"^turn angle 45 deg is not in env.turns.libraries \(angles: -90, 90\)$"):
        _env(running, {"turn": {"func": "turn", "mode": "interval", "params": {"angle": 45}}})
    env = _env(running)
    with pytest.raises(ConfigError, match="turn angle 30 deg"):
        env.request_turn(0, 30.0)
    env_slow = _env(running, speed=1.0)
    assert env_slow.request_turn(0, 90.0) == "speed"         # below the turn libraries' 1.5 m/s: refused


def test_the_turn_libraries_are_named_and_each_turns_by_its_own_angle(running, turn_libraries):
    """``env.turns.libraries`` maps names to libraries and reads each one's angle from the library:
    one side is replaced on the command line by its name (Hydra's grammar has no key ``-90``); two
    libraries of one angle, a missing library, and a numeric name (a run saved before the names)
    whose library turns the other way are one line each; a numeric name that is right still works."""
    from srbm.config import compose
    from srbm.env.turns import TurnLibraries

    cfg = compose(["task=train", "env.turns.libraries.right=/elsewhere/right", "~env.turns.libraries.left"])
    assert dict(cfg.env.turns.libraries) == {"right": "/elsewhere/right"}
    assert TurnLibraries(turn_libraries).angles == [-90.0, 90.0]
    twice = TurnLibraries({"left": turn_libraries["left"], "again": turn_libraries["left"]})
    with pytest.raises(ConfigError, match=r"^env.turns.libraries: left and again both turn 90 deg$"):
        twice.check(90.0)
    with pytest.raises(ConfigError, match=r"^env.turns.libraries.right: /nowhere/right is not a library"):
        TurnLibraries({"right": "/nowhere/right"}).check(-90.0)
    assert TurnLibraries({"90": "/nowhere/left"}).angles == [90.0]          # stated: nothing loaded
    wrong = TurnLibraries({"90": turn_libraries["right"]})
    with pytest.raises(ConfigError, match=r"^env.turns.libraries.90: .* turns -90.0 deg, not 90$"):
        wrong.library(90.0)
    old = TurnLibraries({"90": turn_libraries["left"], "-90": turn_libraries["right"]})
    assert old.speed_range(-90.0) == (1.5, 2.0) and old.angles == [-90.0, 90.0]


def test_a_second_random_turn_waits_for_the_first_to_end(running):
    env = _env(running, {"turns": {"func": "random_turns", "mode": "interval",
                                   "params": {"probability": 1.0, "count": [2, 2], "window": [0.1, 0.2],
                                              "angles": [90]}}})
    env.reset()
    for _ in range(int(2.6 / env.policy_dt)):
        env.step_arrays(np.zeros((1, 10)))
    log = env.turn_log[0]
    assert len(log) == 2 and log[1]["requested"] >= log[0]["end"] - 1e-9
    assert log[1]["target_heading"] == pytest.approx(np.pi, abs=1e-6)     # turned twice: 180°


def test_the_command_mix_draws_turns_speed_steps_and_plain_running_in_its_fractions():
    from types import SimpleNamespace

    from srbm.env.commands import SpeedCommands
    from srbm.env.turns import TurnCommands, command_mix

    sim = SimpleNamespace(substeps=np.array([50]), base=SimpleNamespace(opt=SimpleNamespace(timestep=0.0005)))
    asked = []
    turns = TurnCommands(1, lambda i, angle: asked.append(angle))
    commands = SpeedCommands(1, rate=2.0, quantum=0.1, speed_range=(0.5, 3.0))
    rng = np.random.default_rng(0)
    kinds = []
    for _ in range(2000):
        command_mix(sim, 0, rng, t=0.0, turns=turns, commands=commands)
        kinds.append("turn" if turns.planned[0] else "step" if turns.step_plan[0] else "plain")
        assert all(0.5 <= when <= 4.0 and angle in (90.0, -90.0) for when, angle in turns.planned[0])
        assert 1 <= len(turns.planned[0]) <= 2 or not turns.planned[0]
    share = {k: kinds.count(k) / len(kinds) for k in ("turn", "step", "plain")}
    assert share["turn"] == pytest.approx(0.5, abs=0.04) and share["step"] == pytest.approx(0.25, abs=0.04)
    assert not asked                                            # nothing is asked for at t = 0


def test_turn_success_is_judged_2_s_after_the_turn_on_heading_and_speed():
    from srbm.rl.eval_episodes import turn_outcome

    t = np.arange(1, 401) * 0.025
    log = [{"start": 1.0, "end": 3.0, "target_heading": np.pi / 2, "angle": 90.0}]
    heading = np.where(t > 3.0, np.pi / 2 + np.radians(5.0), 0.0)
    vel = np.stack([np.zeros_like(t), np.full_like(t, 1.9)], axis=1)          # 1.9 m/s along +y
    goal = np.full_like(t, 2.0)
    assert turn_outcome(log, 0, t, heading, vel, goal, 400, False)["outcome"] == "success"
    assert turn_outcome(log, 0, t, heading + np.radians(6.0), vel, goal, 400, False)["outcome"] == "missed"
    assert turn_outcome(log, 0, t, heading, 0.8 * vel, goal, 400, False)["outcome"] == "missed"
    assert turn_outcome(log, 0, t, heading, vel, goal, 150, True)["outcome"] == "terminated"
    assert turn_outcome(log, 0, t, heading, vel, goal, 150, False)["success"] is None           # cut short
    refused = turn_outcome([], 1, t, heading, vel, goal, 400, False)
    assert refused["outcome"] == "refused" and refused["success"] is None         # not judged
    assert turn_outcome([], 0, t, heading, vel, goal, 400, False) is None


def test_the_path_deviation_is_the_distance_to_the_reference_path_not_to_the_reference_in_time():
    """An L-shaped reference path (1 m/s along x for 5 s, then along y); the CoM follows it 0.5 s
    late (0.5 m behind in time, 0 off the path) but steps 0.12 m sideways at 2-2.5 s, and 0.3 m at
    8 s, after the turn's judging time (5 s): the deviation over the turn is 0.12 m."""
    from srbm.rl.eval_episodes import path_deviation, turn_outcome

    t = np.arange(1, 401) * 0.025

    def along(time):
        return np.stack([np.minimum(time, 5.0), np.maximum(time - 5.0, 0.0)], axis=1)

    ref = along(t)
    com = along(np.maximum(t - 0.5, 0.0))
    com[(t >= 2.0) & (t <= 2.5), 1] += 0.12
    com[np.abs(t - 8.0) < 0.02, 0] += 0.3
    log = [{"start": 1.0, "end": 3.0, "target_heading": np.pi / 2, "angle": 90.0}]
    heading, vel, goal = np.zeros_like(t), np.zeros((400, 2)), np.ones_like(t)
    got = turn_outcome(log, 0, t, heading, vel, goal, 400, False, com, ref)
    assert got["path_deviation"] == pytest.approx(0.12, abs=1e-9)
    assert path_deviation(com, ref) == pytest.approx(0.3, abs=1e-9)                  # the whole episode
    assert path_deviation(np.array([[1.0, 1.0]]), np.array([[0.0, 0.0], [2.0, 0.0]])) == pytest.approx(1.0)
    assert path_deviation(np.array([[3.0, 0.0]]), np.array([[0.0, 0.0], [2.0, 0.0]])) == pytest.approx(1.0)


def test_a_speed_step_during_a_turn_waits_for_its_end_and_a_reset_clears_the_turn(running):
    env = _env(running, {"turn": {"func": "turn", "mode": "interval", "params": {"time": 0.1, "angle": -90}},
                         "step": {"func": "speed_step", "mode": "interval", "params": {"time": 0.5, "to": 1.0}}})
    env.reset()
    told = []
    for _ in range(int(3.5 / env.policy_dt)):
        env.step_arrays(np.zeros((1, 10)))
        told.append((float(env._time[0]), float(env.commanded_speed[0])))
    end = env.turn_log[0][0]["end"]
    assert all(speed == 2.0 for t, speed in told if t < end)
    assert told[-1][1] < 2.0 and env.speed_goal[0] == 1.0
    env.reset()
    assert not env._turning[0] and env.turn_log[0] == [] and env.reference_at()["heading"][0] == 0.0


def test_the_turn_table_on_the_command_line(reference_library, turn_libraries, tmp_path):
    """``robustness=turns`` with run_reference.pt (which has not learnt turns) at 2 m/s, under the
    lenient termination so that its turns are judged: each turn row judges its episodes, each
    with the path's deviation, the straight-on runner's far over 0.3 m (the reference turned 90°
    under it); the speed steps run only at their own speeds, with recovery times; the table has
    the turn success with the deviation."""
    import json

    out = tmp_path / "turns"
    # env.turns.libraries' default paths are relative to the working directory: the session's there
    (tmp_path / "outputs" / "libraries").mkdir(parents=True)
    for side, name in (("left", "joined_turn_speeds"), ("right", "joined_turn_right_speeds")):
        (tmp_path / "outputs" / "libraries" / name).symlink_to(turn_libraries[side])
    proc = run_cli("task=robustness", "robustness=turns", f"checkpoint={REPO / 'policies' / 'run_reference.pt'}",
                   "robustness.speeds=[2.0]", "robustness.episodes=2", "robustness.steps=260",
                   "robustness.scenarios.step_down.speeds=[2.0]",
                   "robustness.scenarios.step_down.terms.speed_step.params.to=1.0",
                   "robustness.scenarios.step_up.speeds=[1.5]", "robustness.scenarios.step_up.terms.speed_step.params.to=2.0",
                   "termination=lenient", "robustness.record=false", "train.progress=false", f"robot.mjcf={cassie_xml()}",
                   f"reference.dir={reference_library}", f"hydra.run.dir={out}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert [(r["variant"], r["speed"]) for r in rows] == [("turn angle=90", 2.0), ("turn angle=-90", 2.0),
                                                          ("step_down", 2.0), ("step_up", 1.5)]
    for r in rows[:2]:
        turns = r["turns"]
        assert turns["asked"] == 2 and sum(turns["outcomes"].values()) == 2
        for verdict in turns["episodes"]:
            assert verdict["path_deviation"] is not None and verdict["path_deviation"] >= 0.0
        # it runs on straight (or falls) while the reference turns: off the path by far more
        # than the reference's own sway (the baseline: 0.31-0.77 m, docs/turns.md)
        assert max(v["path_deviation"] for v in turns["episodes"]) > 0.25
        if turns["judged"]:
            assert turns["max_path_deviation"] == max(v["path_deviation"] for v in turns["episodes"]
                                                      if v["success"] is not None)
    for r in rows[2:]:
        assert "turns" not in r or r["turns"] is None
        assert r["recovery_times"] is not None and len(r["recovery_times"]) == round(r["survived_fraction"] * 2)
    text = (out / "robustness.md").read_text()
    assert "Turn success" in text and "| turn angle=-90 |" in text and "| step_up |" in text
    # the top view: each judged episode's paths from 0.5 s before its turn, at 20 Hz
    verdict = rows[0]["turns"]["episodes"][0]
    assert len(verdict["com_path"]) == len(verdict["ref_path"]) > 20
    assert (out / "turn_paths.png").stat().st_size > 10_000


@pytest.mark.parametrize("angle", [90.0, -90.0])
def test_a_turn_without_the_turn_reference_turns_the_running_reference_at_once(running, angle):
    """env.turns.reference=heading (issue 24's ablation), with no turn library anywhere: at the
    lead foot's touch-down the running reference turns by the angle about its CoM (CoM, velocity
    magnitude and phase continuous; heading, path and command at the new heading at once); the
    turn's clock runs 0 -> 1 over env.turns.periods running periods, then the robot runs on."""
    env = _env(running, overrides=("env.turns.reference=heading", "env.turns.periods=2",
                                   "env.turns.libraries={}", "env.turns.speed_range=[0.5,3.0]"))
    env.reset()
    env.step_arrays(np.zeros((1, 10)))
    assert env.request_turn(0, angle) is None and env.request_turn(0, angle) == "turning"
    log = env.turn_log[0][-1]
    run = env.references()[0]
    phi = 0.0 if angle > 0 else 0.5
    assert ((env._t0[0] + log["start"]) / run.period - phi + 0.5) % 1.0 == pytest.approx(0.5, abs=1e-6)
    assert log["end"] - log["start"] == pytest.approx(2 * run.period, rel=1e-9)
    a, b = env.reference_at(np.array([log["start"] - 1e-7])), env.reference_at(np.array([log["start"] + 1e-7]))
    assert np.abs(a["p"] - b["p"]).max() < TOL and abs((float(b["phase"][0] - a["phase"][0]) + 0.5) % 1.0 - 0.5) < TOL
    assert np.linalg.norm(b["v"][0]) == pytest.approx(np.linalg.norm(a["v"][0]), abs=TOL)
    turned = np.radians(angle)
    assert float(a["heading"][0]) == 0.0 and float(b["heading"][0]) == pytest.approx(turned, abs=1e-12)
    np.testing.assert_allclose(quat.rotate_z(a["v"], turned), b["v"], atol=TOL)     # the velocity turned
    mid = env.reference_at(np.array([log["start"] + run.period]))
    assert float(mid["turn_progress"][0]) == pytest.approx(0.5, abs=1e-9)
    assert env._target_heading[0] == pytest.approx(turned)
    while env._time[0] < log["end"] + 0.1:
        env.step_arrays(np.zeros((1, 10)))
    ref, state = env.reference_at(), env.last_state
    assert not env._turning[0] and float(ref["turn_progress"][0]) == 0.0
    assert float(ref["heading"][0]) == pytest.approx(turned) and state.path[0, 2] == pytest.approx(turned, abs=1e-3)
    slow = _env(running, speed=0.5, overrides=("env.turns.reference=heading", "env.turns.libraries={}",
                                                "env.turns.speed_range=[1.0,3.0]"))
    slow.reset()
    assert slow.request_turn(0, angle) == "speed"


def test_the_commanded_heading_reward_and_a_bad_turn_reference(running):
    from types import SimpleNamespace

    from srbm.env.rewards import commanded_heading

    yaw = np.array([0.0, 0.5, np.pi - 0.1])
    state = SimpleNamespace(pelvis_quat=quat.from_yaw(yaw), heading=np.zeros(3),
                            target_heading=np.array([0.0, 0.0, -np.pi + 0.1]))
    np.testing.assert_allclose(commanded_heading(state, scale=2.0), np.exp(-2.0 * np.array([0.0, 0.5, 0.2])))
    with pytest.raises(ConfigError, match=r"^env.turns.reference='spliced': one of joined, heading$"):
        _env(running, overrides=("env.turns.reference=spliced",))
    with pytest.raises(ConfigError, match=r"turn angle 0 deg: a turn turns"):
        _env(running, {"turn": {"func": "turn", "mode": "interval", "params": {"angle": 0}}},
             overrides=("env.turns.reference=heading",))
    # in the env: facing the start heading, the term is the exp of the pelvis' yaw error; once a
    # +90° turn is asked for, of that error less 90°
    env = _env(running, reward="reference_free_heading", overrides=("env.turns.reference=heading",))
    env.reset()
    env.step_arrays(np.zeros((1, 10)))
    yaw = float(quat.yaw(env.last_state.pelvis_quat)[0])
    assert env.rewards.compute(env.last_state)[2]["heading"][0] == pytest.approx(np.exp(-abs(yaw)), rel=1e-6)
    assert env.request_turn(0, 90.0) is None
    env.step_arrays(np.zeros((1, 10)))
    yaw = float(quat.yaw(env.last_state.pelvis_quat)[0])
    assert env.rewards.compute(env.last_state)[2]["heading"][0] == pytest.approx(np.exp(-abs(yaw - np.pi / 2)), rel=1e-6)


def test_eval_follows_a_command_schedule(reference_library, tmp_path):
    """``task=eval ... train.eval.commands=[...]``: a turn (without a turn reference, so no library
    is needed) and a speed step at their times, in the episodes and in the recorded rollout; the
    summary holds the turn verdicts and the settling after the first command, and the table says
    them. A bad command is one line."""
    import json

    out = tmp_path / "eval"
    proc = run_cli("task=eval", f"checkpoint={REPO / 'policies' / 'run_reference.pt'}", "speed=1.5",
                   "train.eval.commands=[{at: 0.5, turn: 90}, {at: 3.5, speed: 1.0}]", "env.turns.reference=heading",
                   "env.turns.libraries={}", "env.turns.periods=2", "train.eval.episodes=2", "train.eval.steps=200",
                   "termination=lenient", "train.progress=false", f"robot.mjcf={cassie_xml()}",
                   f"reference.dir={reference_library}", f"hydra.run.dir={out}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads((out / "summary.json").read_text())["results"][0]
    assert result["turns"]["asked"] == 2 and sum(result["turns"]["outcomes"].values()) == 2
    assert all(v["angle"] == 90.0 and 0.5 <= v["start"] < 0.5 + 1.0 for v in result["turns"]["episodes"])
    assert result["recovery_times"] is not None       # timed from the last command, the step at 3.5 s
    assert "m/s turns:" in proc.stdout and "after the last command" in proc.stdout
    assert (out / "speed_1.50.rrd").stat().st_size > 10_000
    bad = run_cli("task=eval", f"checkpoint={REPO / 'policies' / 'run_reference.pt'}", "speed=1.5",
                  "train.eval.commands=[{at: 0.5, trun: 90}]", f"reference.dir={reference_library}",
                  f"hydra.run.dir={tmp_path / 'bad'}")
    lines = [ln for ln in bad.stderr.strip().splitlines() if ln.strip()]
    assert bad.returncode == 2 and len(lines) == 1 and "train.eval.commands[0]: unknown key 'trun'" in lines[0], lines


def test_a_command_schedule_compiles_to_interval_events_and_refuses_bad_commands():
    from srbm.env.schedule import schedule_terms

    assert schedule_terms([{"at": 1, "turn": -90}, {"at": 4.5, "speed": 1.0}]) == {
        "command_0": {"func": "turn", "mode": "interval", "params": {"time": 1.0, "angle": -90.0}},
        "command_1": {"func": "speed_step", "mode": "interval", "params": {"time": 4.5, "to": 1.0}}}
    for bad, message in [([{"turn": 90}], "give `at`"), ([{"at": 1, "turn": 90, "speed": 1}], "one of turn, speed"),
                         ([{"at": -1, "speed": 1}], "before the episode"), ([{"at": "x", "speed": 1}], "are numbers"),
                         ([3], "a command is a mapping")]:
        with pytest.raises(ConfigError, match=message):
            schedule_terms(bad)
