"""conf/robot/<name>.yaml's mass, inertia and CoM height are what each MuJoCo model gives
(srbm.robot_model.composite_rigid_body over the base body's subtree, in the standing pose)."""

import numpy as np
import pytest
import yaml

from conftest import REPO
from srbm.robot_model import composite_rigid_body, default_robot_model, load_model


@pytest.mark.parametrize("robot", ["cassie", "h1"])
def test_yaml_mass_and_inertia_match_the_model(robot):
    params = yaml.safe_load((REPO / f"conf/robot/{robot}.yaml").read_text())
    description = default_robot_model(robot)
    model = load_model(None, description)      # the robot's env variable, else ../shared
    derived = composite_rigid_body(model, robot=description)
    assert params["mass"] == np.round(derived["mass"], 3)
    inertia = derived["inertia"].copy()
    np.testing.assert_allclose(np.array(params["inertia"]), _sagittal(inertia), atol=2e-4)
    assert params["com_height"] == np.round(derived["com"][2], 4)
    # the models are left/right symmetric: the products we drop are small against the diagonal
    assert abs(inertia[0, 1]) < 3e-3 * inertia[0, 0] and abs(inertia[1, 2]) < 3e-3 * inertia[1, 1]
    # a composite inertia is symmetric positive definite and obeys the triangle inequality
    eig = np.linalg.eigvalsh(derived["inertia"])
    assert eig.min() > 0 and eig[0] + eig[1] >= eig[2]


def test_the_composite_is_the_base_subtree_only():
    """The H1 file parks a dummy body (`not_use_body`, 0.1 kg at 20 m) outside the robot: the
    SRBM must not count it (with it, I_xx would be ~42 kg m^2 instead of ~6)."""
    description = default_robot_model("h1")
    model = load_model(None, description)
    body = composite_rigid_body(model, robot=description)
    total = float(model.body_mass[1:].sum())
    parked = float(model.body_mass[model.body("not_use_body").id])
    assert parked > 0 and body["mass"] == pytest.approx(total - parked, abs=1e-9)
    assert body["inertia"][0, 0] < 10.0


def _sagittal(inertia):
    out = inertia.copy()
    out[0, 1] = out[1, 0] = out[1, 2] = out[2, 1] = 0.0
    return out
