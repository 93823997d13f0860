"""conf/robot/cassie.yaml's mass and inertia are what the MuJoCo model gives."""

import numpy as np
import yaml

from conftest import REPO
from srbm.robot_model import composite_rigid_body, load_model


def test_yaml_mass_and_inertia_match_the_model(cassie_mjcf):
    params = yaml.safe_load((REPO / "conf/robot/cassie.yaml").read_text())
    derived = composite_rigid_body(load_model(cassie_mjcf))
    assert params["mass"] == np.round(derived["mass"], 3)
    inertia = derived["inertia"].copy()
    np.testing.assert_allclose(np.array(params["inertia"]), _sagittal(inertia), atol=2e-4)
    assert params["com_height"] == np.round(derived["com"][2], 4)
    # the model is left/right symmetric: the products we drop are tiny
    assert abs(inertia[0, 1]) < 2e-3 and abs(inertia[1, 2]) < 2e-3
    # a composite inertia is symmetric positive definite and obeys the triangle inequality
    eig = np.linalg.eigvalsh(derived["inertia"])
    assert eig.min() > 0 and eig[0] + eig[1] >= eig[2]


def _sagittal(inertia):
    out = inertia.copy()
    out[0, 1] = out[1, 0] = out[1, 2] = out[2, 1] = 0.0
    return out
