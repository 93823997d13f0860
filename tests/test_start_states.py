"""Reference start states (issue #9): at reset the robot stands in its reference's retargeted
full-body state at the drawn phase — CoM, pelvis orientation and stance feet as the reference's,
closed chains closed — re-measured here in plain MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hydra import compose as hydra_compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from conftest import REPO, cassie_xml
from env_fixtures import compose as env_compose
from srbm import Library, rotations
from srbm.app import execute
from srbm.env import make_env
from srbm.env.start_states import reference_has_fullbody

NO_NOISE = ["env.init.joint_noise=0", "env.init.velocity_noise=0", "env.init.angular_velocity_noise=0"]


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    root = tmp_path_factory.mktemp("startlib")
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = hydra_compose(config_name="config", overrides=[
            "library=run_speeds", "library.values=[1.0,2.0]", "output.recording=false", "output.plots=false",
            f"library.dir={root / 'lib'}", f"robot.mjcf={cassie_xml()}"])
    GlobalHydra.instance().clear()
    assert execute(cfg, root / "job")[0] == 0
    lib = Library.load(root / "lib")
    assert reference_has_fullbody(lib)
    return lib


def _env(library, *overrides, num_envs=4, seed=3):
    cfg = env_compose("reference", "none", ["env.init.mode=reference", *overrides])
    return make_env(cfg.env, cfg.reward, cfg.randomization, library, mjcf=cassie_xml(), num_envs=num_envs,
                    seed=seed)


def test_reference_starts_match_the_reference_at_the_drawn_phase(library):
    env = _env(library, *NO_NOISE)
    env.reset()
    model = env.sim.models[0]
    pelvis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "cassie-pelvis")
    sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in ("left-foot-pt", "right-foot-pt")]
    phases = []
    for i in range(env.num_envs):
        ref = env._refs[i]
        t0 = float(env._t0[i])
        phases.append(t0 / ref.period)
        r0 = ref.at(t0)
        d = mujoco.MjData(model)
        d.qpos[:] = env.sim.datas[i].qpos
        mujoco.mj_forward(model, d)
        # tolerances: horizontally the verdict's 5 mm (the IK reaches ~0.1 mm); vertically the
        # robot is lifted so that no sole starts inside the floor: the soles lie up to ~8 mm
        # below the point-foot sites the SRBM stands on, so z may be up to 10 mm high, never low
        lift = d.subtree_com[pelvis][2] - r0["p"][2]
        assert np.linalg.norm(d.subtree_com[pelvis][:2] - r0["p"][:2]) < 5e-3 and -1e-3 < lift < 1e-2
        q_pelvis = d.xquat[pelvis]
        assert rotations.angle(q_pelvis, r0["q"]) < np.radians(0.5)
        for f in (0, 1):
            if r0["contact"][f]:
                gap = d.site_xpos[sites[f]] - r0["foot_pos"][f]
                assert np.linalg.norm(gap[:2]) < 5e-3 and abs(gap[2] - lift) < 5e-3
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        assert all(d.contact[c].dist > -1e-4 for c in range(d.ncon) if floor in (d.contact[c].geom1, d.contact[c].geom2))
        eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert np.abs(d.efc_pos[eq]).max() < 1e-3            # the closed chains start closed
        np.testing.assert_allclose(env.sim.datas[i].qvel, r0["qvel"], atol=1e-9)
    assert len({round(p, 6) for p in phases}) == env.num_envs  # random phases, one per robot


def test_mixture_and_a_library_without_fullbody_states(library, tmp_path):
    env = _env(library, "env.init.mode=mixture", "env.init.reference_fraction=1.0", *NO_NOISE, num_envs=2)
    env.reset()
    r0 = env._refs[0].at(float(env._t0[0]))
    np.testing.assert_allclose(env.sim.datas[0].qvel, r0["qvel"], atol=1e-9)
    from srbm.bench.synthetic_reference import running_trajectory
    from srbm.looped_reference import LoopedReference

    class NoFullBody:   # a provider of plain SRBM references (like a library built before retargeting)
        speed_range = (1.0, 1.0)

        def reference(self, speed):
            return LoopedReference(running_trajectory(1.0))

    with pytest.raises(ValueError, match="full-body states"):
        _env(NoFullBody(), num_envs=1)
