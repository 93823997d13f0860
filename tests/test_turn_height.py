"""The turn's CoM height band (ours, beyond the paper: Turn.Settings min_height / max_height, set
from the robot's `limits:` by conf/maneuver/turn.yaml): the solved turn keeps p_z inside it at
every knot, without it the turn crouches below it, and the registered NumPy check catches a
trajectory that leaves it."""

import copy
import dataclasses

from pathlib import Path

import numpy as np
import pytest
import yaml

from srbm.tasks.maneuver_config import build_problem
from srbm.to.maneuvers.checking import MANEUVER_CHECKS, segment_parts
from srbm.to.maneuvers.turn import Turn
from srbm.to.verify import failures

KNOTS = 10
LIMITS = yaml.safe_load((Path(__file__).resolve().parents[1] / "conf/robot/cassie.yaml").read_text())["limits"]
LO, HI = LIMITS["turn_min_height"], LIMITS["turn_max_height"]   # Cassie's band


@pytest.fixture(scope="module")
def solve(compose):
    cache = {}

    def _solve(*overrides):
        if overrides not in cache:
            problem = build_problem(compose("maneuver=turn", "speed=0.5", f"maneuver.knots={KNOTS}", *overrides))
            cache[overrides] = problem.solve()
        return cache[overrides]
    return _solve


def own_check(tr) -> dict:
    (part,) = segment_parts(tr)
    return MANEUVER_CHECKS.get("turn").check(tr, part)


def test_defaults_are_a_band(compose):
    assert LO is not None and HI is not None and 0.45 < LO < HI
    assert {f.name for f in dataclasses.fields(Turn.Settings)} >= {"min_height", "max_height"}
    # the schema's default is the paper's turn (no band); the YAMLs take the robot's, every segment
    assert Turn.Settings().min_height is None and Turn.Settings().max_height is None
    turn = compose("maneuver=turn").maneuver
    assert (turn.min_height, turn.max_height) == (LO, HI)
    for seg in compose("maneuver=turn_then_turn").maneuver.segments:
        assert (seg.min_height, seg.max_height) == (LO, HI)
    h1 = compose("robot=h1", "maneuver=turn").maneuver
    assert (h1.min_height, h1.max_height) == tuple(compose("robot=h1").robot.limits[k]
                                                   for k in ("turn_min_height", "turn_max_height"))


def test_the_solved_turn_stays_in_the_band(solve):
    result = solve()
    assert result.converged, result.status
    tr = result.trajectory
    z = tr.p[:, 2]                               # the band, read off the arrays directly
    assert z.min() >= LO - 1e-6 and z.max() <= HI + 1e-6
    assert not failures(tr), failures(tr)
    own = own_check(tr)
    assert own["turn[0].min_height"] <= 1e-6 and own["turn[0].max_height"] <= 1e-6
    # the band is active: the optimizer pushes the CoM onto one of its sides somewhere
    assert min(z.min() - LO, HI - z.max()) < 1e-4


def test_without_the_band_the_turn_crouches(solve):
    result = solve("maneuver.min_height=null", "maneuver.max_height=null")
    assert result.converged, result.status
    tr = result.trajectory
    assert tr.p[:, 2].min() < LO - 0.05          # the paper's turn alone goes below the band
    own = own_check(tr)
    assert "turn[0].min_height" not in own and "turn[0].max_height" not in own   # off = not checked
    assert not failures(tr), failures(tr)


@pytest.mark.parametrize("name, shift", [("min_height", -1.0), ("max_height", +1.0)])
def test_the_check_catches_a_turn_outside_the_band(solve, name, shift):
    tr = copy.deepcopy(solve().trajectory)
    k = tr.num_knots // 2
    bound = LO if name == "min_height" else HI
    tr.p[k, 2] = bound + shift * 0.05            # 5 cm outside the band at one mid-turn knot
    assert own_check(tr)[f"turn[0].{name}"] == pytest.approx(0.05, abs=1e-9)
    assert f"turn[0].{name}" in failures(tr)


def test_the_check_reads_the_recorded_bound(solve):
    tr = copy.deepcopy(solve().trajectory)
    seg = tr.meta["segments"][0]
    assert seg["min_height"] == LO and seg["max_height"] == HI   # the solve recorded its settings
    seg["min_height"] = float(np.max(tr.p[:, 2])) + 0.01          # a bound the solution misses
    assert own_check(tr)["turn[0].min_height"] > 0.01 - 1e-9
