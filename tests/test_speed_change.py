"""A joined speed change (issues 23 and 24: srbm/to/maneuvers/joined_speed_change.py) starts in
the running reference at one speed and ends in it at another, at the same phase: two running
cycles are solved and retargeted here, the change takes its states at their cycle boundaries
(srbm.gait_join.GaitJoin), and both ends are compared with them, SRBM and full body
(srbm.gait_join.join_errors, the tolerances of tests/test_turn_join.py, whose docstring says what
they mean). The independent check catches a broken join and a violated inner leg length.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import run_cli
from join_fixtures import assert_joins, retargeted, stance_friction_ratio
from srbm.errors import ConfigError
from srbm.gait_join import END_PARAMETERS, PARAMETERS, GaitJoin, join_errors
from srbm.library import Library
from srbm.tasks.maneuver_config import build_problem
from srbm.to.verify import failures

KNOTS = "maneuver.knots=8"
# run_speeds' cadence at each speed (its library.durations)
CADENCE = {0.5: "[0.408,0.458]", 3.0: "[0.275,0.325]"}
# the whole schedule, as conf/library/speed_changes.yaml gives it to the change
ROWS = [[0.5, 0.408, 0.458], [1.0, 0.354, 0.404], [1.5, 0.321, 0.371], [2.0, 0.296, 0.346], [2.5, 0.278, 0.328],
        [3.0, 0.275, 0.325]]
CADENCE_ROWS = "maneuver.cadence=" + str(ROWS).replace(" ", "")


@pytest.fixture(scope="module")
def cycles(compose, retargeter):
    """The running references at 0.5 and 3.0 m/s: 2-step cycles with their full-body states."""
    out = {}
    for speed, cadence in CADENCE.items():
        result = build_problem(compose("maneuver=run", f"speed={speed}", KNOTS,
                                       f"maneuver.stance_duration={cadence}")).solve()
        assert result.converged, result.status
        out[speed] = retargeted(retargeter, result.trajectory)
    return out


def join_values(start: GaitJoin, end: GaitJoin) -> dict[str, float]:
    """The NLP boundary values of a speed change from ``start`` into ``end``."""
    values = start.parameters()
    values.update({e: end.parameters()[p] for p, e in zip(PARAMETERS, END_PARAMETERS)})
    return values


@pytest.fixture(scope="module", params=[(3.0, 0.5), (0.5, 3.0)], ids=["slow_down", "speed_up"])
def change(request, compose, retargeter, cycles):
    """3.0 -> 0.5 and 0.5 -> 3.0 m/s in 4 stances (conf/library/speed_changes.yaml), retargeted
    from the start cycle's configuration at the join."""
    v0, v1 = request.param
    start, end = GaitJoin.of_cycle(cycles[v0]), GaitJoin.of_cycle(cycles[v1])
    result = build_problem(compose("maneuver=joined_speed_change", f"speed={v0}", f"end_speed={v1}",
                                   KNOTS, CADENCE_ROWS)).solve(join_values(start, end))
    assert result.converged, result.status
    assert not failures(result.trajectory), failures(result.trajectory)
    return retargeted(retargeter, result.trajectory, initial_qpos=start.qpos), v0, v1


def test_the_ends_join_the_running_references_at_both_speeds(change, cycles, retargeter):
    tr, v0, v1 = change
    errors = join_errors(tr, cycles[v0], 0.0, kinematics=retargeter.kin, end_cycle=cycles[v1])
    assert_joins(errors)
    # the speed changed, along the heading
    assert tr.v[0, 0] == pytest.approx(GaitJoin.of_cycle(cycles[v0]).v[0], abs=1e-6)
    assert tr.v[-1, 0] == pytest.approx(GaitJoin.of_cycle(cycles[v1]).v[0], abs=1e-6)
    assert abs(tr.v[-1, 0] - tr.v[0, 0]) > 2.0
    # each stance at the running cadence of the speed it passes: 2.69, 2.06, 1.44, 0.81 m/s (slowing)
    passed = [v0 + (v1 - v0) * (i + 0.5) / 4 for i in range(4)]
    table = np.array(ROWS)
    lo, hi = np.interp(passed, table[:, 0], table[:, 1]), np.interp(passed, table[:, 0], table[:, 2])
    np.testing.assert_allclose(np.array(tr.meta["mode_duration_bounds"]), np.stack([lo, hi], axis=1), atol=1e-12)
    assert np.all(tr.mode_durations() >= lo - 1e-6) and np.all(tr.mode_durations() <= hi + 1e-6)
    assert np.degrees(abs(tr.yaw()[-1] - tr.yaw()[0])) < 3.0


def test_the_other_joins_are_wrong_by_the_speed_difference(change, cycles):
    """Compared with the start's cycle at both ends (as a joined turn would be), the end misses."""
    tr, v0, v1 = change
    errors = join_errors(tr, cycles[v0], 0.0)
    assert errors["end"]["velocity_mps"] > 2.0, errors["end"]


def test_the_check_catches_a_broken_join_and_a_long_inner_leg(change):
    tr = change[0]
    broken = dataclasses.replace(tr, v=tr.v.copy(), p=tr.p.copy())
    broken.v[-1, 0] += 0.01
    middle = tr.mode_slices()[1]
    broken.p[middle.start + 2, 2] += 0.3       # the CoM lifted off its stance foot mid-change
    bad = failures(broken)
    assert "joined_speed_change[0].end_velocity" in bad, bad
    assert "joined_speed_change[0].inner_leg_length" in bad, bad


def test_config_errors_are_one_line(compose, tmp_path):
    with pytest.raises(ConfigError, match="must be even"):
        build_problem(compose("maneuver=joined_speed_change", "steps=3", KNOTS))
    with pytest.raises(ValueError, match="boundary parameters"):
        build_problem(compose("maneuver=joined_speed_change", KNOTS)).solve()
    proc = run_cli("maneuver=joined_speed_change", "steps=5", f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0, proc.stderr
    assert "steps=5 must be even" in proc.stderr


def test_the_low_friction_changes_keep_inside_their_cone(reference_library, compose, tmp_path):
    """conf/library/speed_changes_low_friction.yaml: 2.0 -> 0.5 m/s within a friction cone of 0.3
    in the same 4 stances (speed_changes.yaml's entry asks for more: measured 0.43), feasible on
    the full body; env/command=speed_changes_low_friction names its six libraries."""
    ratios = {}
    for name in ("speed_changes", "speed_changes_low_friction"):
        out = tmp_path / name
        proc = run_cli(f"library={name}", "end_speed=0.5", "library.values=[2.0]", f"library.dir={out}",
                       f"reference.dir={reference_library}", "output.recording=false", "output.plots=false",
                       f"hydra.run.dir={tmp_path / ('job_' + name)}", timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
        tr = Library.load(out).entry(0)
        assert len(tr.modes) == 4 and not failures(tr), (tr.modes, failures(tr))
        ratios[name] = stance_friction_ratio(tr)
    assert ratios["speed_changes_low_friction"] <= 0.3 + 1e-6 < 0.35 < ratios["speed_changes"], ratios
    transitions = compose("env/command=speed_changes_low_friction").env.command.transitions
    assert [t.rsplit("_", 1)[1] for t in transitions] == ["0.5", "1.0", "1.5", "2.0", "2.5", "3.0"]
    assert all("speed_change_low_friction_to_" in t for t in transitions)
