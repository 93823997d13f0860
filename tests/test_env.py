"""The Cassie environment: specs, observation layout against MuJoCo, rewards at and away from the
reference, randomization, divergence handling, rollouts."""

from __future__ import annotations

import json
import shutil
import subprocess

import mujoco
import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from torchrl.envs.utils import check_env_specs, step_mdp

from env_fixtures import INERTIA, SyntheticProvider, cassie_mjcf, compose
from srbm.robot_model import composite_rigid_body, load_model, standing_qpos
from srbm import rotations as quat
from srbm.env import make_env
from srbm.env.locomotion_env import TERMINATION_REASONS
from srbm.env.randomization import friction_geoms
from srbm.env.rewards import REWARD_TERMS, RewardManager, expected_stance
from srbm.env.sim import StepState

torch.set_num_threads(1)
MJCF = cassie_mjcf()
QUIET_INIT = ["env.init.random_phase=false", "env.init.velocity_noise=0", "env.init.angular_velocity_noise=0",
              "env.init.tilt_noise=0", "env.init.yaw_noise=0", "env.init.joint_noise=0"]


@pytest.fixture(scope="module")
def provider():
    return SyntheticProvider()


@pytest.fixture(scope="module")
def cfg_ref():
    return compose("reference", "none")


def build(cfg, provider, num_envs=2, seed=0, **kwargs):
    return make_env(cfg.env, cfg.reward, cfg.randomization, provider, mjcf=MJCF, num_envs=num_envs, seed=seed,
                    **kwargs)


# ---------------------------------------------------------------------- configs and specs
def test_a_reference_without_full_body_states_is_refused_a_reference_start(provider):
    """The synthetic reference (like a library built with fullbody.enabled=false) has no full-body
    states: the env refuses to start on it or centre actions on it, naming what to pass."""
    for override in ("env.init.mode=reference", "env.init.mode=mixture", "env.pd.centre=reference"):
        with pytest.raises(ValueError, match=f"{override}.* need a reference with full-body states"):
            build(compose("reference", "none", [override]), provider)


def test_configs_compose_and_typos_fail():
    from hydra.errors import ConfigCompositionException

    for reward in ("reference", "reference_free"):
        for rand in ("paper", "none"):
            cfg = compose(reward, rand)
            assert cfg.reward.name == reward and cfg.randomization.name == rand
    cfg = compose("reference", "paper")
    # the paper's coefficients are the weights (sum 2.45, the normaliser)
    weights = {k: t.weight for k, t in cfg.reward.terms.items()}
    assert weights["velocity_x"] == 0.35 and weights["orientation"] == 0.05 and weights["foot_x"] == 0.15
    assert sum(weights.values()) == pytest.approx(2.45)
    assert list(cfg.randomization.terms.joint_damping.params.range) == [0.5, 3.5]
    with pytest.raises(ConfigCompositionException):
        compose("reference", "none", ["env.rates.policy_hzz=30"])
    with pytest.raises(ConfigCompositionException):
        compose("reference", "none", ["reward.terms.clock.wieght=1"])
    with pytest.raises(ConfigCompositionException):
        compose("reference", "none", ["env.episode_steps=many"])


def test_bad_terms_fail_when_built():
    with pytest.raises(KeyError, match="unknown reward term 'orientaton'"):
        RewardManager({"terms": {"a": {"func": "orientaton", "weight": 1.0}}})
    with pytest.raises(TypeError, match="scal"):
        RewardManager({"terms": {"a": {"func": "orientation", "weight": 1.0, "params": {"scal": 2}}}})
    skipped = RewardManager({"terms": {"a": {"func": "orientation", "weight": 0.0},
                                       "b": {"func": "lateral_drift", "weight": 2.0}}})
    assert skipped.names == ["b"] and skipped.scale == 0.5


@pytest.mark.parametrize("reward", ["reference", "reference_free"])
def test_check_env_specs(provider, reward):
    cfg = compose(reward, "paper")
    env = build(cfg, provider, num_envs=3)
    check_env_specs(env, seed=0)
    td = env.reset()
    assert td["observation"].shape == (3, 44) and env.observations.size == 44   # the paper's layout for Cassie
    assert set(td["reward_terms"].keys()) == set(cfg.reward.terms.keys())


# ---------------------------------------------------------------------- observation vs MuJoCo
def _set_state(env, i, qpos, qvel):
    env.sim.reset(i, qpos, qvel, env.sim.nominal_motor)
    return env._observe(env._state(env._prev_action, env._prev_action))[i]


def test_observation_layout_against_mujoco(cfg_ref, provider):
    env = build(cfg_ref, provider, num_envs=2)
    lay = env.layout
    model = load_model(MJCF)          # an independent copy: sensors, sites, names
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    qpos = standing_qpos(model)
    qpos[:3] = [0.4, -0.2, 1.05]
    qpos[3:7] = quat.from_rotvec(np.array([0.1, -0.15, 0.7]))
    for name in ("left-hip-roll", "left-hip-pitch", "right-hip-yaw", "left-knee", "right-foot"):
        qpos[model.joint(name).qposadr[0]] += rng.uniform(-0.1, 0.1)
    qvel = rng.normal(0, 0.5, model.nv)
    obs = _set_state(env, 1, qpos, qvel)
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    mujoco.mj_forward(model, data)
    s = env.obs_slices

    def sensor(name):
        adr, dim = model.sensor(name).adr[0], model.sensor(name).dim[0]
        return data.sensordata[adr:adr + dim]
    np.testing.assert_allclose(obs[s["pelvis_orientation"]], quat.canonical(sensor("pelvis-orientation")), atol=1e-6)
    np.testing.assert_allclose(obs[s["pelvis_angular_velocity"]], sensor("pelvis-angular-velocity"), atol=1e-5)
    pelvis = model.body("cassie-pelvis").id
    rot = data.xmat[pelvis].reshape(3, 3)
    for side, key in (("left", "left_foot_position"), ("right", "right_foot_position")):
        site = data.site_xpos[model.site(f"{side}-foot-pt").id]       # the simulator's foot point
        np.testing.assert_allclose(obs[s[key]], rot.T @ (site - data.xpos[pelvis]), atol=1e-5)
    motors = ["left-hip-roll", "left-hip-yaw", "left-hip-pitch", "left-knee", "left-foot",
              "right-hip-roll", "right-hip-yaw", "right-hip-pitch", "right-knee", "right-foot"]
    passive = ["left-shin", "left-tarsus", "right-shin", "right-tarsus"]
    np.testing.assert_allclose(obs[s["motor_position"]], [qpos[model.joint(j).qposadr[0]] for j in motors], atol=1e-6)
    np.testing.assert_allclose(obs[s["motor_velocity"]], [qvel[model.joint(j).dofadr[0]] for j in motors], atol=1e-5)
    np.testing.assert_allclose(obs[s["passive_joint_position"]], [qpos[model.joint(j).qposadr[0]] for j in passive],
                               atol=1e-6)
    np.testing.assert_allclose(obs[s["passive_joint_velocity"]], [qvel[model.joint(j).dofadr[0]] for j in passive],
                               atol=1e-5)
    # the joint-input sensors of the model read the same motor positions
    np.testing.assert_allclose(obs[s["motor_position"]][4], sensor("left-foot-output")[0], atol=1e-6)
    # task part: commanded speed and the clock of the reference phase
    ref = env.references()[1]
    phase = (env._t0[1] + env._time[1]) / ref.period % 1.0
    np.testing.assert_allclose(obs[s["commanded_speed"]], [env.commanded_speed[1]], atol=1e-6)
    np.testing.assert_allclose(obs[s["clock"]], [np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], atol=1e-6)
    assert lay.motor_qpos.size == 10


def test_foot_positions_are_a_property_of_the_legs(cfg_ref, provider):
    """Standing pose: the feet hang ~1 m below the pelvis, mirrored left/right, and moving or
    yawing the pelvis (legs unchanged) does not change them in the pelvis frame."""
    env = build(cfg_ref, provider, num_envs=1)
    s = env.obs_slices
    model = env.sim.base
    qpos = standing_qpos(model)
    obs0 = _set_state(env, 0, qpos, np.zeros(model.nv))
    left, right = obs0[s["left_foot_position"]], obs0[s["right_foot_position"]]
    np.testing.assert_allclose(left[1], -right[1], atol=2e-3)      # mirror symmetric
    np.testing.assert_allclose(left[[0, 2]], right[[0, 2]], atol=2e-3)
    assert 0.08 < left[1] < 0.2 and -1.1 < left[2] < -0.9
    moved = qpos.copy()
    moved[:3] += [1.0, 2.0, 0.3]
    moved[3:7] = quat.from_yaw(np.array(1.2))
    obs1 = _set_state(env, 0, moved, np.zeros(model.nv))
    np.testing.assert_allclose(obs1[7:13], obs0[7:13], atol=1e-6)
    np.testing.assert_allclose(obs1[13:41], obs0[13:41], atol=1e-6)


def test_angular_momentum_is_composite_inertia_times_omega(cfg_ref, provider):
    """Rigid rotation of the whole robot: L about the CoM = I_composite w (pelvis frame)."""
    env = build(cfg_ref, provider, num_envs=1)
    model = env.sim.base
    qpos = standing_qpos(model)
    w = np.array([0.3, -0.5, 0.8])
    qvel = np.zeros(model.nv)
    qvel[env.layout.pelvis_dof_ang] = w
    env.sim.reset(0, qpos, qvel, env.sim.nominal_motor)
    state = env._state(env._prev_action, env._prev_action)
    body_l = state.pelvis_rot[0].T @ state.angmom[0]
    crb = composite_rigid_body(load_model(MJCF), qpos)
    np.testing.assert_allclose(body_l, crb["inertia"] @ w, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(state.com[0], crb["com"], atol=1e-9)


def test_r_L_is_srbm_inertia_times_pelvis_omega(cfg_ref, provider):
    """r_L = exp(-||J w - J w_ref||): J the reference's SRBM inertia (the robot config's), w the
    pelvis angular velocity in the pelvis frame, whatever the legs do; checked by hand."""
    env = build(cfg_ref, provider, num_envs=1)
    env.reset()
    model = env.sim.base
    qpos = env.sim.place(0, standing_qpos(model), np.zeros(2), 0.0)
    qpos[env.layout.pelvis_qpos_quat] = quat.from_rotvec(np.array([0.1, -0.2, 0.4]))
    w = np.array([0.3, -0.5, 0.8])
    qvel = np.zeros(model.nv)
    qvel[env.layout.pelvis_dof_ang] = w
    qvel[env.layout.motor_dof] = 5.0            # leg swing: whole-body L changes, J w does not
    env.sim.reset(0, qpos, qvel, env.sim.nominal_motor)
    state = env._state(env._prev_action, env._prev_action)
    J = np.asarray(INERTIA, float)
    np.testing.assert_allclose(state.srbm_inertia[0], J)
    np.testing.assert_allclose(state.pelvis_angvel[0], w, atol=1e-12)
    w_ref = state.ref["w"][0]
    np.testing.assert_allclose(state.ref["angular_momentum"][0], J @ w_ref, atol=1e-9)
    expected = np.exp(-np.linalg.norm(J @ w - J @ w_ref))
    values = env.rewards.compute(state)[2]
    assert values["angular_momentum"][0] == pytest.approx(expected, rel=1e-9)
    term = REWARD_TERMS.get("angular_momentum")
    # the world frame rotates both sides by their own orientation: same norm only if they match
    state.pelvis_rot = quat.to_matrix(state.ref["q"])
    assert term(state, frame="world")[0] == pytest.approx(expected, rel=1e-9)
    whole = term(state, model="whole_body")[0]
    assert whole != pytest.approx(expected, rel=1e-3)
    diag = np.diag([1.0, 2.0, 3.0]).tolist()
    assert term(state, inertia=diag)[0] == pytest.approx(
        np.exp(-np.linalg.norm(np.diag([1.0, 2.0, 3.0]) @ w - state.ref["angular_momentum"][0])), rel=1e-9)


def test_foot_forces_balance_the_momentum_change(provider):
    """Only the feet touch the floor: their net GRFs equal M (dv_com/dt + g) over one substep."""
    cfg = compose("reference", "none", QUIET_INIT + ["env.init.velocity_fraction=0", "env.command.speed=1.0"])
    env = build(cfg, provider, num_envs=1)
    td = env.reset()
    for _ in range(8):
        td["action"] = torch.zeros(1, 10)
        td = env.step(td)["next"]
    m, d = env.sim.models[0], env.sim.datas[0]
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    state = env.sim.read()
    floor = env.layout.floor_geom
    touching = {int(m.geom_bodyid[g2 if g1 == floor else g1]) for g1, g2 in d.contact.geom[:d.ncon]}
    assert touching == set(env.layout.foot_body.tolist())          # both feet, nothing else
    mass = m.body_mass.sum()
    p0 = mass * d.subtree_linvel[1].copy()
    mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    external = mass * (d.subtree_linvel[1] - p0 / mass) / m.opt.timestep + mass * np.array([0, 0, 9.81])
    np.testing.assert_allclose(state.foot_grf[0].sum(axis=0), external, rtol=1e-3, atol=0.5)
    assert state.foot_grf[0, :, 2].min() > 50                        # both feet carry weight
    np.testing.assert_allclose(state.foot_force[0], np.linalg.norm(state.foot_grf[0], axis=-1))


# ---------------------------------------------------------------------- rewards
def matched_state(ref: dict, nominal_feet: np.ndarray, joint_dof: dict, nv: int = 32) -> StepState:
    """A robot state that matches the reference exactly (one robot, N = 1)."""
    one = {k: np.asarray(v)[None] for k, v in ref.items()}
    rot = quat.to_matrix(one["q"])
    stance = one["contact"][0]
    foot_vel = np.zeros((1, 2, 3))
    foot_vel[0, ~stance] = [1.5, 0.0, 0.4]                          # swing feet move
    grf = np.where(stance[:, None], one["foot_force"][0], 0.0)[None]
    heading = quat.from_yaw(quat.yaw(one["q"]))
    height = np.where(stance, 0.0, 0.15 * 4 * one["swing_progress"] * (1 - one["swing_progress"]))
    return StepState(
        qpos=np.zeros((1, 35)), qvel=np.zeros((1, nv)), pelvis_pos=one["p"].copy(), pelvis_quat=one["q"].copy(),
        pelvis_rot=rot, pelvis_angvel=one["w"].copy(), com=one["p"].copy(), com_vel=one["v"].copy(),
        angmom=np.einsum("nij,nj->ni", rot, one["angular_momentum"]), foot_pos=one["foot_pos"].copy(),
        foot_vel=foot_vel, foot_quat=quat.mul(heading[:, None], nominal_feet[None]),
        foot_force=np.linalg.norm(grf, axis=-1), foot_grf=grf,
        foot_height=height, floor_contact=np.zeros((1, 30), bool), action=np.zeros((1, 10)),
        prev_action=np.zeros((1, 10)), speed=np.array([2.0]), time=np.zeros(1), ref=one, joint_dof=joint_dof,
        foot_quat_nominal=nominal_feet, srbm_inertia=np.asarray(INERTIA, float)[None])


def _rotate(q, axis, angle):
    return quat.mul(q, quat.from_rotvec(np.asarray(axis, float) * angle))


PERTURB = {
    "orientation": lambda s, d: setattr(s, "pelvis_quat", _rotate(s.pelvis_quat, [0.3, 1.0, 0.2], d)),
    "velocity_x": lambda s, d: s.com_vel.__setitem__((0, 0), s.com_vel[0, 0] + d),
    "velocity_y": lambda s, d: s.com_vel.__setitem__((0, 1), s.com_vel[0, 1] - d),
    "velocity_z": lambda s, d: s.com_vel.__setitem__((0, 2), s.com_vel[0, 2] + d),
    "angular_momentum": lambda s, d: s.pelvis_angvel.__setitem__(0, s.pelvis_angvel[0] + d * np.array([0.2, 1.0, -0.4])),
    "foot_x": lambda s, d: s.foot_pos.__setitem__((0, 1, 0), s.foot_pos[0, 1, 0] + 0.1 * d),
    "foot_y": lambda s, d: s.foot_pos.__setitem__((0, 0, 1), s.foot_pos[0, 0, 1] - 0.1 * d),
    "clock": lambda s, d: (s.foot_force.__setitem__((0, 1), 100 * d),            # load on the swing foot
                           s.foot_vel.__setitem__((0, 0), [d, 0.0, 0.0])),       # the stance foot slips
    "foot_orientation": lambda s, d: setattr(s, "foot_quat", _rotate(s.foot_quat, [0.0, 0.0, 1.0], d)),
    "foot_height": lambda s, d: s.foot_height.__setitem__((0, 1), s.foot_height[0, 1] - 0.2 * d),
    "lateral_drift": lambda s, d: s.com.__setitem__((0, 1), 0.2 + 0.1 * d),
    "hip_roll": lambda s, d: s.qvel.__setitem__((0, 6), d),
    "hip_yaw": lambda s, d: s.qvel.__setitem__((0, 20), -d),
}


def test_reference_terms_are_maximal_at_the_reference(cfg_ref, provider):
    env = build(cfg_ref, provider, num_envs=1)
    ref = provider.reference(2.0).at(0.15)        # mid left stance, right foot mid swing
    assert ref["contact"].tolist() == [True, False]
    np.testing.assert_allclose(ref["contact_smooth"], [1.0, 0.0])
    manager = RewardManager(OmegaConf.to_container(cfg_ref.reward, resolve=True))
    assert set(PERTURB) == set(manager.names)
    base = matched_state(ref, env.sim.foot_quat_nominal, env.layout.joint_dof)
    assert env.layout.joint_dof["left-hip-roll"] == 6 and env.layout.joint_dof["right-hip-yaw"] == 20
    reward, contributions, values = manager.compute(base)
    for name in manager.names:
        assert values[name][0] == pytest.approx(1.0, abs=1e-9), name
    assert reward[0] == pytest.approx(1.0)                      # normalised by the sum of weights
    assert sum(c[0] for c in contributions.values()) == pytest.approx(reward[0])
    for name, perturb in PERTURB.items():
        previous = 1.0
        for delta in (0.1, 0.3, 0.9):
            state = matched_state(ref, env.sim.foot_quat_nominal, env.layout.joint_dof)
            perturb(state, delta)
            value = manager.compute(state)[2][name][0]
            assert value < previous - 1e-6, (name, delta, value)
            previous = value


def test_closed_form_term_values(cfg_ref, provider):
    env = build(cfg_ref, provider, num_envs=1)
    ref = provider.reference(2.0).at(0.15)
    state = matched_state(ref, env.sim.foot_quat_nominal, env.layout.joint_dof)
    state.com_vel[0, 0] += 0.5
    state.foot_pos[0, 0, 0] += 0.01                                  # one foot of two
    state.pelvis_quat = _rotate(state.pelvis_quat, [1.0, 0.0, 0.0], 0.2)
    state.com[0, 1] = 0.3
    assert REWARD_TERMS.get("com_velocity")(state, axis="x")[0] == pytest.approx(np.exp(-0.5))
    assert REWARD_TERMS.get("foot_position")(state, axis="x", scale=20.0)[0] == pytest.approx((np.exp(-0.2) + 1) / 2)
    assert REWARD_TERMS.get("orientation")(state)[0] == pytest.approx(np.exp(-0.2))
    assert REWARD_TERMS.get("lateral_drift")(state)[0] == pytest.approx(np.exp(-4.5))
    state.com[0, 1] = 0.19
    assert REWARD_TERMS.get("lateral_drift")(state)[0] == 1.0


def test_reset_state_tracks_the_reference_in_mujoco(provider):
    """With no initial noise the reset robot has the reference's orientation and CoM velocity, so
    those terms are exactly 1 on MuJoCo's own CoM velocity."""
    cfg = compose("reference", "none", QUIET_INIT + ["env.command.speed=2.5"])
    env = build(cfg, provider, num_envs=1)
    env.reset()
    state = env.last_state
    ref = provider.reference(2.5).at(0.0)
    np.testing.assert_allclose(state.com_vel[0], ref["v"], atol=1e-9)
    np.testing.assert_allclose(state.com[0, :2], ref["p"][:2], atol=1e-9)
    values = env.rewards.compute(state)[2]
    for name in ("orientation", "velocity_x", "velocity_y", "velocity_z"):
        assert values[name][0] == pytest.approx(1.0, abs=1e-9), name
    lowest = min(env.sim.rest_offset)  # feet on the floor: foot point heights at rest offsets
    assert np.min(state.foot_height[0]) == pytest.approx(0.0, abs=0.02) and lowest > 0


def test_reference_free_terms():
    phase = np.array([0.25, 0.75, 0.0, 0.5])
    np.testing.assert_allclose(expected_stance(phase, 0.0, 0.5, 0.02), [1.0, 0.0, 0.5, 0.5], atol=1e-6)
    np.testing.assert_allclose(expected_stance(phase, 0.5, 0.5, 0.0), [0.0, 1.0, 0.0, 1.0])
    # the smoothed indicator is the wrapped normal CDF difference: check one value in closed form
    from math import erf, sqrt
    x = 0.01 / 0.02
    assert expected_stance(np.array([0.51]), 0.0, 0.5, 0.02)[0] == pytest.approx(1 - 0.5 * (1 + erf(x / sqrt(2))),
                                                                                   abs=1e-6)
    ref = {"phase": np.array([0.25])}
    state = StepState(*[None] * 17)
    state.ref = ref
    state.foot_force = np.array([[300.0, 0.0]])        # left stance loaded, right swing unloaded
    state.foot_vel = np.array([[[0.0, 0, 0], [2.0, 0, 0.5]]])
    assert REWARD_TERMS.get("periodic_foot_force")(state)[0] == pytest.approx(1.0, abs=1e-6)
    assert REWARD_TERMS.get("periodic_foot_speed")(state)[0] == pytest.approx(1.0, abs=1e-6)
    state.foot_force = np.array([[300.0, 50.0]])
    assert REWARD_TERMS.get("periodic_foot_force")(state, force_scale=0.01)[0] == pytest.approx(
        (1 + np.exp(-0.5)) / 2, abs=1e-5)



def test_friction_ratio_term_in_closed_form():
    """exp(-scale sum of the loaded feet's |F_xy| / F_z above the limit); unloaded feet and
    flight count nothing, and the config that adds it composes onto the paper's reward."""
    state = StepState(*[None] * 17)
    state.foot_grf = np.array([[[30.0, 40.0, 200.0], [0.0, 0.0, 0.0]],      # ratio 0.25, flight
                               [[0.0, 90.0, 300.0], [12.0, 16.0, 400.0]],   # 0.30 and 0.05
                               [[10.0, 0.0, 40.0], [0.0, 0.0, 0.0]]])      # 0.25 but below min_force
    values = REWARD_TERMS.get("friction_ratio")(state, limit=0.2, min_force=50.0, scale=10.0)
    np.testing.assert_allclose(values, [np.exp(-0.5), np.exp(-1.0), 1.0], rtol=1e-12)
    from env_fixtures import compose
    cfg = compose("reference_low_slip")
    assert set(cfg.reward.terms) == set(compose("reference").reward.terms) | {"friction_ratio"}
    RewardManager(cfg.reward)

# ---------------------------------------------------------------------- randomization
DERIVED = {"body_subtreemass", "body_invweight0", "dof_invweight0", "tendon_invweight0", "actuator_acc0",
           "actuator_length0", "tendon_length0", "cam_pos0", "cam_poscom0", "cam_mat0", "light_pos0", "light_poscom0",
           "light_dir0", "flex_invweight0", "dof_M0"}


def _array_fields(model):
    return [n for n in dir(model) if not n.startswith("_") and isinstance(getattr(model, n, None), np.ndarray)]


def test_randomization_changes_exactly_the_declared_quantities(provider):
    cfg = compose("reference", "paper")
    env = build(cfg, provider, num_envs=3, seed=11)
    base = env.sim.base
    lay = env.layout
    floor_and_touching = friction_geoms(base, lay.floor_geom)
    assert lay.floor_geom in floor_and_touching and set(lay.foot_geoms[0]) <= set(floor_and_touching)
    for _ in range(3):
        env.reset()
        for i, model in enumerate(env.sim.models):
            changed = {n for n in _array_fields(model) if not np.array_equal(getattr(model, n), getattr(base, n))}
            assert changed - DERIVED <= {"dof_damping", "body_mass", "body_inertia", "geom_friction"}, changed
            assert {"dof_damping", "body_mass", "body_inertia", "geom_friction"} <= changed
            # joint damping x[0.5, 3.5] on the joints, the floating base untouched
            ratio = model.dof_damping[lay.robot_dofs] / np.where(base.dof_damping[lay.robot_dofs] > 0,
                                                                 base.dof_damping[lay.robot_dofs], 1.0)
            has = base.dof_damping[lay.robot_dofs] > 0
            assert np.all((ratio[has] >= 0.5) & (ratio[has] <= 3.5)) and np.ptp(ratio[has]) > 0
            base_dofs = np.setdiff1d(np.arange(base.nv), lay.robot_dofs)
            np.testing.assert_array_equal(model.dof_damping[base_dofs], base.dof_damping[base_dofs])
            # body mass x[0.5, 1.5], inertia scaled by the same factor, world body untouched
            m_ratio = model.body_mass[1:] / base.body_mass[1:]
            assert np.all((m_ratio >= 0.5) & (m_ratio <= 1.5))
            np.testing.assert_allclose(model.body_inertia[1:] / base.body_inertia[1:], m_ratio[:, None] * np.ones(3))
            assert model.body_mass[0] == base.body_mass[0]
            assert model.body_subtreemass[1] == pytest.approx(model.body_mass[1:].sum())    # derived, recomputed
            # ground friction in [0.35, 1.1] on the floor and every geom touching it, nothing else
            mu = model.geom_friction[floor_and_touching, 0]
            assert np.all(mu == mu[0]) and 0.35 <= mu[0] <= 1.1
            others = np.setdiff1d(np.arange(base.ngeom), floor_and_touching)
            np.testing.assert_array_equal(model.geom_friction[others], base.geom_friction[others])
            np.testing.assert_array_equal(model.geom_friction[:, 1:], base.geom_friction[:, 1:])
            # policy rate x[0.95, 1.05]: base / f substeps (25 at 1 ms, 50 at 0.5 ms)
            b = env.sim.base_substeps
            assert round(b / 1.05) <= env.sim.substeps[i] <= round(b / 0.95)


def test_joint_stiffness_scales_the_named_springs_only(provider):
    """``joint_stiffness`` (issue 28's stiff-heel run): the heel springs' stiffness times the draw,
    every other joint's untouched; null joints: every sprung joint (knee and heel)."""
    def with_term(params):
        cfg = compose("reference", "none")
        rand = OmegaConf.to_container(cfg.randomization)
        rand["terms"]["springs"] = {"func": "joint_stiffness", "params": params}
        return make_env(cfg.env, cfg.reward, rand, provider, mjcf=MJCF, num_envs=1, seed=0)

    env = with_term({"range": [10.0, 10.0], "joints": ["left-heel-spring", "right-heel-spring"]})
    env.reset()
    base, model = env.sim.base, env.sim.models[0]
    heels = [mujoco.mj_name2id(base, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("left-heel-spring", "right-heel-spring")]
    np.testing.assert_allclose(model.jnt_stiffness[heels], 12500.0)
    others = np.setdiff1d(np.arange(base.njnt), heels)
    np.testing.assert_array_equal(model.jnt_stiffness[others], base.jnt_stiffness[others])
    assert np.count_nonzero(base.jnt_stiffness[others]) == 2                  # the knee springs, 1500
    every = with_term({"range": [0.5, 0.5]})
    every.reset()
    np.testing.assert_allclose(every.sim.models[0].jnt_stiffness, 0.5 * base.jnt_stiffness)


def test_command_focus_draws_that_share_of_speeds_from_its_range(provider):
    plain = build(compose("reference", "none"), provider, num_envs=1)
    focus = build(compose("reference", "none", ["env.command.focus_range=[3.0,3.5]",
                                               "env.command.focus_fraction=0.75"]), provider, num_envs=4)
    rng = np.random.default_rng(0)
    draws = np.array([focus._draw_speed(rng) for _ in range(8000)])
    plain_draws = np.array([plain._draw_speed(rng) for _ in range(8000)])
    assert draws.min() >= 0.5 and draws.max() <= 3.5                      # still in the speed range
    # P(v >= 3) = 0.75 + 0.25 * (0.5 / 3.0) with the emphasis, 0.5 / 3.0 without
    assert abs(np.mean(draws >= 3.0) - (0.75 + 0.25 / 6)) < 0.02
    assert abs(np.mean(plain_draws >= 3.0) - 1 / 6) < 0.02
    assert np.mean(draws < 3.0) > 0.15                                     # the rest still trained
    every = build(compose("reference", "none", ["env.command.focus_range=[3.0,3.5]",
                                               "env.command.focus_fraction=1.0"]), provider, num_envs=4)
    every.reset()
    assert np.all((every._speed >= 3.0) & (every._speed <= 3.5)), every._speed


def test_randomization_is_reproducible_from_the_seed(provider):
    cfg = compose("reference", "paper")
    a, b, c = (build(cfg, provider, num_envs=2, seed=s) for s in (5, 5, 6))
    for env in (a, b, c):
        env.reset()

    def snapshot(env):
        return [np.concatenate([m.body_mass, m.dof_damping, m.geom_friction[:, 0], d.qpos, d.qvel, [s]])
                for m, d, s in zip(env.sim.models, env.sim.datas, env.sim.substeps)]
    for x, y in zip(snapshot(a), snapshot(b)):
        np.testing.assert_array_equal(x, y)
    assert not np.allclose(snapshot(a)[0], snapshot(c)[0])
    assert not np.allclose(snapshot(a)[0], snapshot(a)[1])      # robots draw independently


def test_no_randomization_keeps_the_nominal_model(cfg_ref, provider):
    env = build(cfg_ref, provider, num_envs=1)
    env.reset()
    model, base = env.sim.models[0], env.sim.base
    for name in _array_fields(model):
        np.testing.assert_array_equal(getattr(model, name), getattr(base, name), err_msg=name)
    assert env.sim.substeps[0] == round(1.0 / (cfg_ref.env.sim.timestep * cfg_ref.env.rates.policy_hz))


def test_sim_settings_set_solver_timestep_and_substeps(provider):
    """env.sim: the solver, its iterations and the timestep reach MuJoCo; the substeps follow
    the timestep so that the policy stays at 40 Hz; a timestep that does not divide fails."""
    for option, solver, dt, substeps in (("paper", mujoco.mjtSolver.mjSOL_PGS, 0.0005, 50),
                                         ("fast", None, None, None)):
        cfg = compose("reference", "none", [f"env/sim={option}"])
        env = build(cfg, provider, num_envs=1)
        opt = env.sim.models[0].opt
        if solver is not None:
            assert opt.solver == solver and opt.iterations == 50 and opt.timestep == dt
        assert env.sim.base_substeps * opt.timestep * cfg.env.rates.policy_hz == pytest.approx(1.0)
        env.reset()
        env.rand_step(env.reset())
        assert env.episode_time[0] == pytest.approx(1 / 40)
    with pytest.raises(ValueError, match="whole number of substeps"):
        build(compose("reference", "none", ["env.sim.timestep=0.0007"]), provider, num_envs=1)
    with pytest.raises(ValueError, match="PGS, CG, Newton"):
        build(compose("reference", "none", ["env.sim.solver=pgs"]), provider, num_envs=1)


# ---------------------------------------------------------------------- robustness
def test_divergence_ends_the_episode_cleanly(cfg_ref, provider, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)      # MuJoCo writes its warning log (MUJOCO_LOG.TXT) to the cwd
    env = build(cfg_ref, provider, num_envs=3)
    td = env.reset()
    env.sim.datas[1].qvel[:] = np.nan
    env.sim.datas[2].qacc_warmstart[:] = 1e30
    env.sim.datas[2].qvel[5] = 1e12
    td["action"] = torch.zeros(3, 10)
    stepped = env.step(td)
    out = stepped["next"].clone()
    assert out["diverged"][:, 0].tolist() == [False, True, True]
    assert out["terminated"][1:].all() and not out["terminated"][0]
    assert out["termination_reason"][1:, 0].tolist() == [TERMINATION_REASONS.index("diverged")] * 2
    assert out["reward"][1:].abs().sum() == 0 and torch.isfinite(out["observation"]).all()
    assert all(float(v[1:].abs().sum()) == 0 for v in out["reward_terms"].values())
    # the collector's path (step_mdp, then reset what is done): the diverged robots are reset,
    # the other one keeps running
    nxt = env.maybe_reset(step_mdp(stepped))
    assert env._steps.tolist() == [1, 0, 0] and torch.isfinite(nxt["observation"]).all()
    assert not nxt["diverged"].any()
    rollout = env.rollout(5, break_when_any_done=False)
    assert torch.isfinite(rollout["next", "observation"]).all()
    assert (tmp_path / "MUJOCO_LOG.TXT").is_file()      # the warning went here, not to the repository


def test_exception_in_physics_is_a_divergence(cfg_ref, provider, monkeypatch):
    env = build(cfg_ref, provider, num_envs=2)
    td = env.reset()
    import srbm.env.sim as sim_module

    real = sim_module.mujoco.mj_step
    calls = {"n": 0}

    def flaky(m, d, nstep=1):
        calls["n"] += 1
        if calls["n"] == 2:
            raise mujoco.FatalError("simulated failure")
        return real(m, d, nstep=nstep)
    monkeypatch.setattr(sim_module.mujoco, "mj_step", flaky)
    td["action"] = torch.zeros(2, 10)
    out = env.step(td)["next"]
    assert out["diverged"][:, 0].tolist() == [False, True]


# ---------------------------------------------------------------------- rollouts
def test_zero_and_random_rollouts_for_every_library_speed(provider):
    for speed in provider.speeds:
        cfg = compose("reference", "paper", [f"env.command.speed={speed}"])
        env = build(cfg, provider, num_envs=1, seed=int(speed * 10))
        zero = env.rollout(250, policy=lambda td: td.set("action", torch.zeros(1, 10)), break_when_any_done=False)
        rand = env.rollout(250, break_when_any_done=False)
        for r in (zero, rand):
            assert r.batch_size == (1, 250)
            assert torch.isfinite(r["next", "observation"]).all() and torch.isfinite(r["next", "reward"]).all()
            assert not r["next", "diverged"].any()
            assert (r["next", "reward"] >= 0).all() and (r["next", "reward"] <= 1).all()
            np.testing.assert_allclose(r["next", "observation"][..., 41].numpy(), speed, rtol=1e-6)


def test_episode_is_truncated_after_250_steps(provider):
    # a robot that cannot fall (no terminations) runs exactly episode_steps steps
    cfg = compose("reference", "none", ["env.episode_steps=30"])
    env = build(cfg, provider, num_envs=1, termination_cfg={"terms": {"diverged": {"func": "diverged"}}})
    r = env.rollout(40, break_when_any_done=True)
    assert r.batch_size == (1, 30)
    assert r["next", "truncated"][0, -1] and not r["next", "terminated"].any()
    np.testing.assert_allclose(env.episode_time[0], 30 / 40.0)


def test_run_rollout_writes_summary_and_recording(tmp_path, provider):
    from srbm.rl.inputs import RLRun
    from srbm.tasks.rollout import record_rollout

    base = compose("reference", "none")
    run = RLRun.from_plain(OmegaConf.to_container(OmegaConf.create(
        {"env": base.env, "reward": base.reward, "randomization": base.randomization,
         "robot": {"mjcf": str(MJCF)}, "seed": 1}), resolve=True))
    summary = record_rollout(run, provider, tmp_path, policy="random", speed=2.0)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    assert 1 <= on_disk["steps"] <= 250 and on_disk["speed"] == 2.0
    assert on_disk["termination_reason"] in (*TERMINATION_REASONS[1:], "time_limit")
    assert sum(on_disk["reward_terms"].values()) == pytest.approx(on_disk["return"], rel=1e-5)
    assert set(on_disk["reward_terms"]) == set(base.reward.terms) and on_disk["policy_steps_per_second"] > 0
    rrd = tmp_path / "recording.rrd"
    assert rrd.stat().st_size > 10_000
    rerun = shutil.which("rerun")
    if rerun:
        done = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr


# ---------------------------------------------------------------------- other model variant
def test_free_joint_model_without_floor(tmp_path, cfg_ref, provider):
    """Menagerie's layout (a free joint, no floor): the env adds a floor and works the same."""
    spec = mujoco.MjSpec.from_file(str(MJCF))
    pelvis = spec.body("cassie-pelvis")
    for joint in list(pelvis.joints):
        spec.delete(joint)
    pelvis.add_freejoint()
    spec.delete(spec.geom("floor"))
    spec.meshdir = str(MJCF.parent / spec.meshdir)
    variant = tmp_path / "cassie_free.xml"
    variant.write_text(spec.to_xml())
    env = make_env(cfg_ref.env, cfg_ref.reward, cfg_ref.randomization, provider, mjcf=variant, num_envs=1)
    model = env.sim.base
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and model.geom("floor").id >= 0
    reference_env = build(cfg_ref, provider, num_envs=1)
    np.testing.assert_allclose(env.reset()["observation"], reference_env.reset()["observation"], atol=1e-5)
    check_env_specs(env)


# ---------------------------------------------------------------------- simulation settings
def test_fidelity_check_compares_the_same_run_on_both_settings():
    """The same state and actions: identical settings give exactly zero divergence, PGS and
    Newton at one timestep agree (one solution of MuJoCo's soft constraints), the fast setting
    stays within millimetres over 0.25 s."""
    from srbm.bench.env_throughput import sim_setting
    from srbm.bench.sim_fidelity import fidelity

    paper = sim_setting("paper")
    same = fidelity(dict(paper), paper, seeds=[0], duration=0.25, mjcf=str(MJCF))
    assert same["max_com_m"] == 0.0 and same["max_orientation_deg"] == 0.0
    newton = fidelity(sim_setting("paper", solver="Newton"), paper, seeds=[0], duration=0.25, mjcf=str(MJCF))
    assert newton["max_com_m"] < 1e-6
    fast = fidelity(sim_setting("fast"), paper, seeds=[0], duration=0.25, mjcf=str(MJCF))
    assert 0.0 < fast["max_com_m"] < 0.01 and fast["max_orientation_deg"] < 1.0
    assert fast["seeds"][0]["steps"] == 10 and not fast["seeds"][0]["diverged"]


def test_throughput_bench_writes_fast_over_paper(tmp_path):
    from srbm.bench.env_throughput import main

    out = main(["--num-envs", "2", "--steps", "5", "--repeats", "1", "--mjcf", str(MJCF),
                "--json", str(tmp_path / "b.json")])
    on_disk = json.loads((tmp_path / "b.json").read_text())
    assert set(on_disk["settings"]) == {"paper", "fast"} and on_disk["settings"]["paper"]["substeps"] == 50
    paper, fast = (on_disk["settings"][k]["env_policy_steps_per_s"] for k in ("paper", "fast"))
    assert on_disk["fast_over_paper"] == pytest.approx(fast / paper) == pytest.approx(out["fast_over_paper"])
    assert not any(s["episode_ended_during_timing"] for s in on_disk["settings"].values())
