"""A joined turn (issue 24: srbm/to/maneuvers/joined_turn.py) starts and ends in the running
reference at the same speed and phase: a running cycle is solved and retargeted here, the turn
takes its state at the cycle boundary (srbm.gait_join.GaitJoin), and both ends are compared with
the cycle, SRBM and full body (srbm.gait_join.join_errors). Today's free-ended turn fails the same
comparison, and the independent check catches a broken join.

Tolerances (what the numbers mean is in join_errors' docstring):

* SRBM state and feet (both ground points), both ends: 1e-6 (m, m/s, rad, rad/s) -- the solver's
  and the independent check's tolerance: the joins are equality constraints;
* full body at the start: qpos within the IK's step tolerance, 1e-4 (m / rad), foot sites within
  its stance-foot tolerance, 1e-4 m (RetargetConfig) -- the turn's IK starts from the cycle's
  configuration at the join, whose targets are the turn's own (at most a stalled step more);
* full body at the end: the root within 2 mm of the CoM offset and the pelvis within 1e-3 rad (the
  IK's orientation tolerance), joints within 0.05 rad, foot sites within 5 mm (the feasibility
  verdict's foot tolerance). The IK is redundant and path-dependent: run_speeds' own last
  configuration differs from its first by 0.015-0.017 rad in the joints, 4.0-4.2 mm in the foot
  sites and 0.5-0.6 mm in the root (0.5-3.0 m/s, 20 knots per mode); the joined turn libraries'
  ends by at most 0.017 rad, 4.5 mm and 0.6 mm (measured).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import run_cli
from join_fixtures import SRBM_TOL, STATE, assert_joins, retargeted, stance_friction_ratio
from srbm.errors import ConfigError
from srbm.gait_join import PARAMETERS, GaitJoin, RunningJoins, join_errors
from srbm.library import Library
from srbm.tasks.joins import join_at
from srbm.tasks.maneuver_config import build_problem
from srbm.to.verify import failures

SPEED = 1.0
KNOTS = "maneuver.knots=8"
STANCE = "maneuver.stance_duration=[0.354,0.404]"    # run_speeds' cadence at 1.0 m/s (its library.durations)


@pytest.fixture(scope="module")
def cycle(compose, retargeter):
    """The running reference at SPEED: one 2-step cycle with its full-body states."""
    result = build_problem(compose("maneuver=run", f"speed={SPEED}", KNOTS, STANCE)).solve()
    assert result.converged, result.status
    return retargeted(retargeter, result.trajectory)


TURNS = {"left": (90.0, 0), "right": (-90.0, 1)}   # +90° from the left touch-down, -90° from the right one


@pytest.fixture(scope="module", params=sorted(TURNS))
def turn(request, compose, retargeter, cycle):
    """A joined turn from that cycle (+90° led by the left foot, -90° by the right one, as
    conf/library/joined_turn_*speeds.yaml), retargeted from the cycle's configuration at the join."""
    angle, lead = TURNS[request.param]
    join = GaitJoin.of_cycle(cycle, lead)
    result = build_problem(compose("maneuver=joined_turn", f"speed={SPEED}", f"angle={angle}",
                                   f"maneuver.lead={request.param}", KNOTS, STANCE)).solve(join.parameters())
    assert result.converged, result.status
    assert not failures(result.trajectory), failures(result.trajectory)
    return retargeted(retargeter, result.trajectory, initial_qpos=join.qpos), angle, lead


def test_the_joins_match_the_running_reference(turn, cycle, retargeter):
    turn, angle, lead = turn
    errors = join_errors(turn, cycle, angle, lead, kinematics=retargeter.kin)
    assert_joins(errors)
    # the turn turned: 90° of heading and of velocity between its ends
    assert np.degrees(turn.yaw()[-1] - turn.yaw()[0]) == pytest.approx(angle, abs=0.5)
    assert np.dot(turn.v[0, :2], turn.v[-1, :2]) == pytest.approx(0.0, abs=1e-6)


def test_the_swing_feet_lift_off_and_land_on_the_running_footholds(turn, cycle):
    turn, angle, lead = turn
    join = GaitJoin.of_cycle(cycle, lead)
    before, after = turn.meta["footholds"]["before"], turn.meta["footholds"]["after"]
    assert before[lead] is None and after[1 - lead] is None       # the stance feet are the trajectory's
    np.testing.assert_allclose(np.array(before[1 - lead])[:2] - turn.p[0, :2], join.trail_xy, atol=1e-9)
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    np.testing.assert_allclose(np.array(after[lead])[:2] - turn.p[-1, :2], np.array([[c, -s], [s, c]]) @ join.lead_xy,
                               atol=1e-9)
    assert turn.contact[0, lead] and turn.contact[-1, 1 - lead]


def test_todays_free_ended_turn_does_not_join(compose, cycle):
    """The paper's turn (conf/maneuver/turn.yaml) fixes only heading and horizontal speed at its
    ends: the same comparison fails it (its CoM band keeps it below running height)."""
    result = build_problem(compose("maneuver=turn", f"speed={SPEED}", KNOTS, STANCE)).solve()
    assert result.converged, result.status
    errors = join_errors(result.trajectory, cycle, 90.0)
    for end in ("start", "end"):
        assert errors[end]["height_m"] > 0.03, errors[end]
        assert max(errors[end][name] for name in STATE) > 100 * SRBM_TOL


def test_the_check_catches_a_broken_join(turn):
    turn = turn[0]
    broken = dataclasses.replace(turn, v=turn.v.copy(), w=turn.w.copy())
    broken.v[-1, 2] += 0.01
    broken.w[0, 0] += 0.01
    bad = failures(broken)
    assert "joined_turn[0].end_velocity" in bad and "joined_turn[0].start_angular_velocity" in bad, bad


def test_the_join_round_trips_through_its_parameters(cycle):
    join = GaitJoin.of_cycle(cycle)
    values = join.parameters()
    assert list(values) == list(PARAMETERS)
    assert GaitJoin.from_parameters(values).parameters() == values
    # the right touch-down is the left one mirrored: grounded running is symmetric (the cycle's
    # own mirror tolerance, 2 deg, bounds its orientation; velocities are mirrored exactly)
    right = GaitJoin.of_cycle(cycle, 1)
    assert right.z == pytest.approx(join.z, abs=1e-6)
    np.testing.assert_allclose(right.v, join.v * [1, -1, 1], atol=1e-6)
    np.testing.assert_allclose(right.w, join.w * [-1, 1, -1], atol=1e-6)
    np.testing.assert_allclose(right.lead_xy, join.lead_xy * [1, -1], atol=5e-3)
    with pytest.raises(ValueError, match="2-step running cycle"):
        GaitJoin.of_cycle(dataclasses.replace(cycle, modes=["stance_right", "stance_left"]))


def test_config_errors_are_one_line(compose, tmp_path):
    with pytest.raises(ConfigError, match="must be even"):
        build_problem(compose("maneuver=joined_turn", "steps=3", KNOTS))
    with pytest.raises(ConfigError, match="must be even"):
        build_problem(compose("maneuver=joined_turn", "steps=1", KNOTS))
    with pytest.raises(ConfigError, match="lead='middle' must be one of"):
        build_problem(compose("maneuver=joined_turn", "maneuver.lead=middle", KNOTS))
    # a solve without the running state it joins is refused (tasks take it from reference.library)
    with pytest.raises(ValueError, match="boundary parameters"):
        build_problem(compose("maneuver=joined_turn", KNOTS)).solve()
    proc = run_cli("maneuver=joined_turn", "steps=3", f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0, proc.stderr
    assert "steps=3 must be even" in proc.stderr


def test_a_speed_outside_the_running_library_is_a_config_error(reference_library):
    """The running library (the session's, 0.5-2.0 m/s) bounds the speeds a turn can join."""
    joins = RunningJoins(Library.load(reference_library))
    assert join_at(joins, 1.5, 1).lead == 1
    with pytest.raises(ConfigError, match="speed=3 is outside the running library"):
        join_at(joins, 3.0, 0)


def test_the_low_friction_turns_keep_inside_their_cone(reference_library, turn_libraries, tmp_path):
    """conf/library/joined_turn_low_friction_speeds.yaml at 2 m/s: 10 single stances within a
    friction cone of 0.3 (joined_turn_speeds' entry there rides its 0.6 cone), the middle stances
    within 0.97 m of leg, feasible on the full body; the check catches a middle stance overreached."""
    out = tmp_path / "lib"
    proc = run_cli("library=joined_turn_low_friction_speeds", "library.values=[2.0]", f"library.dir={out}",
                   f"reference.dir={reference_library}", "output.recording=false", "output.plots=false",
                   f"hydra.run.dir={tmp_path / 'job'}", timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    low = Library.load(out).entry(0)
    assert low.meta["segments"][0]["steps"] == 10
    assert sum(1 for m in low.modes if m.startswith("stance")) == 10, low.modes
    assert not failures(low), failures(low)
    assert stance_friction_ratio(low) <= 0.3 + 1e-6
    usual = Library.load(turn_libraries["left"]).interpolate(2.0)
    assert stance_friction_ratio(usual) > 0.45          # measured 0.60: the cone mu = 0.6 binds
    slices = low.mode_slices()
    for sl in slices[1:-1]:
        feet = np.flatnonzero(low.contact[sl.start])
        reach = np.linalg.norm(low.p[sl.start:sl.stop, None, :] - low.foot_pos[sl.start:sl.stop][:, feet, :], axis=2)
        assert reach.max() <= 0.97 + 1e-6
    broken = dataclasses.replace(low, p=low.p.copy())
    broken.p[slices[4].start + 2, 2] += 0.3
    assert "joined_turn[0].inner_leg_length" in failures(broken), failures(broken)
