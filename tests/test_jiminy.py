"""The Jiminy backend (issue 28, ``env/sim=jiminy``, srbm/env/jiminy_sim.py): the joint map of
conf/env/sim/jiminy.yaml gives the policy the same observation in both simulators, and the
environment runs closed loop on Jiminy. Skipped without the jiminy extra
(``pip install -e '.[jiminy]'``), except the check that its absence is a one-line config error."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from conftest import cassie_xml
from env_fixtures import compose as env_compose
from srbm import Library, rotations
from srbm.env import make_env
from srbm.errors import ConfigError

SKIP = "the jiminy extra is not installed (pip install -e '.[jiminy]'): no Jiminy backend to test"
FIXED = ["env.init.joint_noise=0", "env.init.velocity_noise=0", "env.init.angular_velocity_noise=0",
         "env.command.speed=1.0", "env.init.random_phase=false"]
# The URDF's link offsets are cassie.xml's rounded to 0.1 mm (0.4348 vs 0.43476 m): the foot
# points differ by up to 6e-5 m. Everything else in the observation is the mapped state itself.
FOOT_TOL = 1e-4       # m
STATE_TOL = 1e-6


def _jiminy():
    pytest.importorskip("jiminy_py", reason=SKIP)
    pytest.importorskip("gym_jiminy.envs", reason=SKIP)


@pytest.fixture(scope="module")
def library(reference_library):
    """The session's small running library (conftest.py): its reference frames."""
    _jiminy()
    return Library.load(reference_library)


def _env(library, sim: str, randomization: str = "none", *overrides, num_envs: int = 1):
    cfg = env_compose("reference", randomization, [f"env/sim={sim}", *FIXED, *overrides])
    return make_env(cfg.env, cfg.reward, cfg.randomization, library, mjcf=cassie_xml(), num_envs=num_envs, seed=0)


@pytest.fixture(scope="module")
def envs(library):
    return _env(library, "paper"), _env(library, "jiminy")


def _observe(env, qpos, qvel):
    env.sim.reset(0, qpos, qvel, env.sim.nominal_motor)
    state = env._state(env._prev_action, env._prev_action)
    return env._observe(state)[0].astype(float), state


def _states(library, env):
    ref = library.reference(1.0)
    frame = ref.at(0.3 * ref.period)    # mid-stride: one foot loaded, one in the air, moving
    nv = env.sim.base.nv
    return {"standing": (env.sim.nominal_qpos.copy(), np.zeros(nv)),
            "reference": (np.asarray(frame["qpos"], float), np.asarray(frame["qvel"], float))}


@pytest.mark.parametrize("pose", ["standing", "reference"])
def test_the_same_state_gives_the_same_observation_in_both_engines(library, envs, pose):
    mj, jm = envs
    qpos, qvel = _states(library, mj)[pose]
    obs_mj, s_mj = _observe(mj, qpos, qvel)
    obs_jm, s_jm = _observe(jm, qpos, qvel)
    assert obs_mj.shape == obs_jm.shape == (44,)
    feet = np.zeros(44, bool)
    for block, sl in mj.obs_slices.items():
        feet[sl] = "foot" in block
    assert feet.sum() == 6
    np.testing.assert_allclose(obs_jm[~feet], obs_mj[~feet], atol=STATE_TOL, rtol=0)
    np.testing.assert_allclose(obs_jm[feet], obs_mj[feet], atol=FOOT_TOL, rtol=0)
    # the feet in the world, their orientations and the velocity of the foot points
    np.testing.assert_allclose(s_jm.foot_pos, s_mj.foot_pos, atol=FOOT_TOL, rtol=0)
    assert rotations.angle(s_jm.foot_quat, s_mj.foot_quat).max() < 1e-5
    np.testing.assert_allclose(s_jm.foot_vel, s_mj.foot_vel, atol=1e-3, rtol=0)
    # the pose set is the pose read back, in our joint order and conventions
    mapped = [mj.layout.joint_qpos[n] for n in jm.sim.map.names]
    np.testing.assert_allclose(s_jm.qpos[0, mapped], qpos[mapped], atol=STATE_TOL)


def test_the_models_masses_differ_as_documented(envs):
    """Not mapped (srbm/env/jiminy_sim.py): the URDF lacks the rods' and springs' bodies."""
    import pinocchio as pin

    mj, jm = envs
    mass = pin.computeTotalMass(jm.sim.sims[0].robot.pinocchio_model)
    assert abs(float(mj.sim.base.body_mass.sum()) - mass - 1.428) < 0.01


def test_matches_take_the_mujoco_models_values(library, envs):
    """``env.jiminy.match`` (the one-at-a-time runs of conf/robustness/sim_gap.yaml): the rotor
    inertias, the damping and the masses become cassie.xml's. The masses are lumped in the standing
    pose, so there the whole robot's mass and CoM equal MuJoCo's."""
    import pinocchio as pin

    mj, _ = envs
    env = _env(library, "jiminy", "none", "env.jiminy.match=[rotor_inertia,masses,joint_damping]")
    env.reset()
    sim = env.sim
    pm = sim.sims[0].robot.pinocchio_model
    base = mj.sim.base
    motors = [sim.map.index[m] for m in sim.layout.robot.motors]
    np.testing.assert_allclose(pm.rotorInertia[sim.map.jv[motors]], base.dof_armature[sim.map.mj_dof[motors]], rtol=1e-9)
    live = np.flatnonzero(sim.map.live)
    np.testing.assert_allclose(sim.base_damping[sim.map.jv[live]], base.dof_damping[sim.map.mj_dof[live]])
    assert pin.computeTotalMass(pm) == pytest.approx(float(base.body_mass.sum()), abs=1e-9)
    qpos, qvel = _states(library, mj)["standing"]
    _, s_mj = _observe(mj, qpos, qvel)
    _, s_jm = _observe(env, qpos, qvel)
    np.testing.assert_allclose(s_jm.com, s_mj.com, atol=1e-4)     # the URDF's rounded link offsets


def test_a_bad_match_or_contact_option_is_one_line(library):
    _jiminy()
    from srbm.registry import UnknownName

    with pytest.raises(UnknownName, match="rotor_inertia"):
        _env(library, "jiminy", "none", "env.jiminy.match=[rotor_inertias]")
    with pytest.raises(ConfigError, match="no contact option 'stifness'"):
        _env(library, "jiminy", "none", "+env.jiminy.contacts={stifness: 1.0}")


def test_joint_stiffness_scales_the_jiminy_knee_springs(library):
    """The MuJoCo term's draws, applied to the springs Jiminy has (the heel's has no joint there)."""
    _jiminy()
    rand = {"name": "springs", "terms": {"springs": {"func": "joint_stiffness", "params": {"range": [2.0, 2.0]}}}}
    cfg = env_compose("reference", "none", ["env/sim=jiminy", *FIXED])
    env = make_env(cfg.env, cfg.reward, rand, library, mjcf=cassie_xml(), num_envs=1, seed=0)
    env.reset()
    np.testing.assert_allclose(env.sim._spring_k_now[0], 2.0 * env.sim._spring_k)
    assert sorted(env.sim.spring_of_joint) == ["left-shin", "right-shin"]


def test_the_env_on_jiminy_passes_torchrl_checks_and_steps(library):
    from torchrl.envs.utils import check_env_specs

    env = _env(library, "jiminy", "paper", num_envs=2)
    check_env_specs(env, seed=0)
    td = env.reset()
    assert td["observation"].shape == (2, 44)
    # the paper's randomization applies in Jiminy: friction and masses drawn per robot
    sims = env.sim.sims
    friction = [s.engine.get_options()["contacts"]["friction"] for s in sims]
    assert all(0.35 <= f <= 1.1 for f in friction) and friction[0] != friction[1]
    pelvis = [s.robot.pinocchio_model.inertias[1].mass for s in sims]
    assert pelvis[0] != pelvis[1] and all(0.5 * 10.33 <= m <= 1.5 * 10.33 for m in pelvis)
    for _ in range(5):
        out = env.step_arrays(np.zeros((2, 10)))
        assert np.isfinite(out["observation"]).all() and not out["diverged"].any()
    assert (env.episode_time > 0.1).all()


def test_a_turn_command_runs_on_jiminy_as_on_mujoco(library, turn_libraries):
    """The turn events are the env's (srbm/env/turns.py), registered for Jiminy too: a +90° turn
    asked for 0.1 s in at 2 m/s is accepted and scheduled as on MuJoCo (the schedule follows the
    reference clock, not the simulator), and the turn observation reads the commanded heading
    against the pelvis yaw of Jiminy's own state; training's command mix builds on Jiminy too."""
    fixed = [x for x in FIXED if not x.startswith("env.command.speed")]
    logs = {}
    for sim in ("paper", "jiminy"):
        cfg = env_compose("reference", "none", [f"env/sim={sim}", *fixed, "env.command.speed=2.0",
                                                "env/observation=paper_turn"])
        cfg.env.turns.libraries = turn_libraries
        rand = {"name": "turn", "terms": {"turn": {"func": "turn", "mode": "interval",
                                                   "params": {"time": 0.1, "angle": 90}}}}
        env = make_env(cfg.env, cfg.reward, rand, library, mjcf=cassie_xml(), num_envs=1, seed=0)
        env.reset()
        for _ in range(8):
            out = env.step_arrays(np.zeros((1, 10)))
        logs[sim] = env.turn_log[0]
        assert len(logs[sim]) == 1 and logs[sim][0]["target_heading"] == pytest.approx(np.pi / 2)
        sin, cos = out["observation"][0, -3:-1]             # heading_command: the target minus the pelvis yaw
        yaw = float(rotations.yaw(env.last_state.pelvis_quat)[0])
        assert sin == pytest.approx(np.sin(np.pi / 2 - yaw), abs=1e-5) and cos == pytest.approx(np.cos(np.pi / 2 - yaw), abs=1e-5)
    assert logs["jiminy"] == logs["paper"]
    cfg = env_compose("reference", "turns", ["env/sim=jiminy", *FIXED, "env/observation=paper_turn"])
    cfg.env.turns.libraries = turn_libraries
    make_env(cfg.env, cfg.reward, cfg.randomization, library, mjcf=cassie_xml(), num_envs=1, seed=0)


def test_events_that_edit_a_mujoco_model_are_refused(library):
    _jiminy()
    with pytest.raises(ConfigError, match=r"terrain \(terrain\)"):
        _env(library, "jiminy", "robust", "env.terrain.enabled=true")


def test_without_jiminy_the_backend_is_a_config_error(monkeypatch):
    """Runs everywhere: srbm itself never imports Jiminy; asking for it without the extra fails
    with one line that says what to install."""
    monkeypatch.setitem(sys.modules, "jiminy_py", None)     # `import jiminy_py` raises ImportError
    cfg = env_compose("reference", "none", ["env/sim=jiminy"])
    with pytest.raises(ConfigError, match=r"pip install -e '\.\[jiminy\]'"):
        make_env(cfg.env, cfg.reward, cfg.randomization, None, mjcf=cassie_xml())


def test_the_mirror_closes_the_loops_jiminy_lacks(library, envs):
    """The achilles rods, foot cranks and plantar rods of the mirror (the drawing) follow the legs:
    in a mid-stride reference frame they come out as the reference's own, to 3 mrad."""
    mj, jm = envs
    qpos, qvel = _states(library, mj)["reference"]
    loops = jm.sim.loops
    assert loops.active and len(loops.dofs) == 10          # 2 x (ball 3 + crank 1 + plantar rod 1)
    for _ in range(3):                                     # from the standing values, then warm
        _, state = _observe(jm, qpos, qvel)
    hinge = [int(mj.sim.base.joint(f"{side}-{part}").qposadr[0])
             for side in ("left", "right") for part in ("foot-crank", "plantar-rod")]
    np.testing.assert_allclose(state.qpos[0, hinge], qpos[hinge], atol=3e-3)
    r, _ = loops.residual(jm.sim.datas[0])
    assert np.abs(r).max() < 1e-4
