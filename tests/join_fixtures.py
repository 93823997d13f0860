"""Shared helpers for the tests of joined maneuvers (tests/test_turn_join.py,
tests/test_speed_change.py): the quantities compared at a join and their tolerances (what they
mean: tests/test_turn_join.py's docstring), a retargeted trajectory, and the friction a trajectory asks for."""

from __future__ import annotations

STATE = ("height_m", "velocity_mps", "orientation_rad", "angular_velocity_radps", "feet_m")
SRBM_TOL = 1e-6
END_TOL = {"root_position_m": 2e-3, "root_orientation_rad": 1e-3, "joints_rad": 0.05, "foot_sites_m": 5e-3}


def retargeted(retargeter, tr, initial_qpos=None):
    """``tr`` with the full-body states the retargeting gives it."""
    return retargeter.run(tr, initial_qpos=initial_qpos).attach(tr)


def assert_joins(errors: dict) -> None:
    """``srbm.gait_join.join_errors``' result within the tolerances: the SRBM state and feet at both
    ends, the full body at the start within the IK's own tolerances, at the end within END_TOL."""
    from srbm.fullbody import RetargetConfig

    for end in ("start", "end"):
        for name in STATE:
            assert errors[end][name] <= SRBM_TOL, (end, name, errors[end])
    start = errors["start"]
    ik = RetargetConfig()
    assert max(start["root_position_m"], start["root_orientation_rad"], start["joints_rad"]) <= ik.step_tol, start
    assert start["foot_sites_m"] <= ik.foot_tol_m, start
    for name, tol in END_TOL.items():
        assert errors["end"][name] <= tol, (name, errors["end"])


def stance_friction_ratio(tr) -> float:
    """The largest |F_xy| / F_z of a trajectory's loaded feet (above 50 N): the friction it asks for."""
    import numpy as np

    from srbm.bench.friction_demand import stance_ratios

    force = np.asarray(tr.foot_force)
    return float(stance_ratios(force, np.ones(force.shape[:-1], bool), 50.0).max())
