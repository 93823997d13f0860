"""Issue 14: running references with a stepping frequency that changes with speed.

The library's duration schedule is applied per entry as bounds of one NLP; the objective is a
declared term; the gait-timing plot and its numbers; looped references between entries of
different periods stay continuous at the loop boundary.
"""

import json
import math

import casadi as ca
import numpy as np
import pytest

from conftest import run_cli
from srbm import Library
from srbm.to.problem import ManeuverProblem, scheduled_durations
from srbm.to.verify import failures

VALUES = [0.1, 0.5, 1.0]
SMALL = ["library=run_speeds", f"library.values=[{','.join(map(str, VALUES))}]", "maneuver.knots=8",
         "output.recording=false"]


def _schedule() -> dict:
    """run_speeds' duration schedule as the CLI composes it (YAML on its schema)."""
    from omegaconf import OmegaConf

    from srbm.config import compose

    return OmegaConf.to_container(compose(["library=run_speeds"]).library.durations, resolve=True)


@pytest.fixture(scope="module")
def timed_library(tmp_path_factory):
    root = tmp_path_factory.mktemp("gait")
    proc = run_cli(*SMALL, f"library.dir={root / 'lib'}", f"hydra.run.dir={root / 'job'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return root / "lib"


# ------------------------------------------------------------------------ the schedule
def test_schedule_is_linear_between_rows_and_refuses_outside():
    sched = {"modes": ["stance_left", "stance_right"], "points": [[0.0, 0.4, 0.5], [2.0, 0.2, 0.3]]}
    assert scheduled_durations(sched, 0.0)["stance_left"] == (0.4, 0.5)
    lo, hi = scheduled_durations(sched, 0.5)["stance_right"]
    assert lo == pytest.approx(0.35) and hi == pytest.approx(0.45)
    with pytest.raises(ValueError, match="outside"):
        scheduled_durations(sched, 2.5)
    with pytest.raises(ValueError, match="increase"):
        scheduled_durations(dict(sched, points=[[1.0, 0.4, 0.5], [1.0, 0.2, 0.3]]), 1.0)
    with pytest.raises(ValueError, match="min <= max"):
        scheduled_durations(dict(sched, points=[[0.0, 0.5, 0.4]]), 0.0)


def test_default_schedule_spans_the_papers_cycles_monotonically():
    sched = _schedule()
    speeds = np.round(np.arange(0.1, 3.5 + 1e-9, 0.1), 10)
    cycles = np.array([2 * scheduled_durations(sched, v)["stance_left"][0] for v in speeds])
    assert cycles[0] >= 0.9 and cycles[-1] <= 0.6
    assert np.all(np.diff(cycles) < 0)


# ------------------------------------------------------------------------ objective terms
def _problem(term: str, knots: int = 5) -> ManeuverProblem:
    from srbm.to.problem import robot_params

    from srbm.config import compose

    robot = robot_params(compose([]).robot)
    return ManeuverProblem("run", [{"kind": "run"}], knots, robot, {}, objective={"term": term})


@pytest.mark.parametrize("term", ["force_squared_integral", "force_squared_per_time", "force_squared_per_distance"])
def test_objective_terms_against_closed_form(term):
    """Each stance foot right under the CoM pushing exactly one body weight: |F|² = (mg)², M = 0,
    so ∫ = Σ T (units (mg)² s) exactly under the trapezoidal rule, per time 1, per distance 1/v."""
    problem = _problem(term)
    nlp = problem.nlp
    rng = np.random.default_rng(0)
    x = rng.normal(size=nlp.num_vars)
    durations = [0.31, 0.47]
    for mv, T in zip(nlp.vars, durations):
        s = mv.slices()
        X = x[s["X"]].reshape(13, -1, order="F")
        F = np.zeros((3, nlp.knots))
        F[2] = 1.0
        x[s["F"]] = F.ravel(order="F")
        x[s["T"]] = T
        X[0:2, :] = 0.3  # CoM above the foot
        X[2, :] = 0.9
        x[s["X"]] = X.ravel(order="F")
        x[s["P"]] = [0.3, 0.3, 0.0]
    speed = 1.7
    f = ca.Function("f", [nlp.x, nlp.parameter_vector()], [nlp.objective])
    value = float(f(x, problem.parameter_vector({"speed": speed})))
    expected = {"force_squared_integral": sum(durations), "force_squared_per_time": 1.0,
                "force_squared_per_distance": 1.0 / speed}[term]
    assert value == pytest.approx(expected, rel=1e-12)


def test_unknown_objective_and_outside_schedule_are_one_line_errors(tmp_path):
    proc = run_cli("library=run_speeds", "objective.term=force_cubed", f"library.dir={tmp_path / 'a'}",
                   f"hydra.run.dir={tmp_path / 'j1'}")
    assert proc.returncode != 0 and "force_cubed" in proc.stderr and "Traceback" not in proc.stderr
    proc = run_cli("library=run_speeds", "library.values=[4.0]", f"library.dir={tmp_path / 'b'}",
                   f"hydra.run.dir={tmp_path / 'j2'}")
    assert proc.returncode != 0 and "outside the duration schedule" in proc.stderr
    assert "Traceback" not in proc.stderr


# ------------------------------------------------------------------------ the library
def test_entries_follow_the_schedule_and_pass_the_recheck(timed_library):
    lib = Library.load(timed_library)
    np.testing.assert_allclose(lib.parameters, VALUES)
    sched = _schedule()
    cycles = []
    for i, v in enumerate(VALUES):
        tr = lib.entry(i)
        assert not failures(tr), failures(tr)
        lo, hi = scheduled_durations(sched, v)["stance_left"]
        d = tr.mode_durations()
        assert np.all(d >= lo - 1e-6) and np.all(d <= hi + 1e-6), (v, d, lo, hi)
        # the integral objective grows with duration: every stance sits on its lower bound
        np.testing.assert_allclose(d, lo, atol=1e-5)
        assert tr.meta["mode_duration_bounds"] == [[lo, hi]] * 2
        cycles.append(tr.duration)
    assert np.all(np.diff(cycles) < 0)
    assert [r.warm_start for r in lib.records] == [False, True, True]


def test_gait_timing_plot_and_numbers(timed_library):
    import matplotlib.image as mpimg

    table = json.loads((timed_library / "gait_timing.json").read_text())
    lib = Library.load(timed_library)
    assert table["parameter"] == "speed" and table["values"] == VALUES
    for i, tr in enumerate(lib.entries()):  # recomputed here from the stored entries
        fz = tr.foot_force[:, 0, 2] + tr.foot_force[:, 1, 2]
        assert table["cycle_time_s"][i] == pytest.approx(tr.t[-1] - tr.t[0], abs=1e-12)
        assert table["peak_vertical_grf_N"][i] == pytest.approx(fz.max(), abs=1e-9)
        assert table["peak_vertical_grf_bw"][i] == pytest.approx(fz.max() / (tr.mass * 9.81), rel=1e-3)
        assert table["com_vertical_excursion_m"][i] == pytest.approx(tr.p[:, 2].max() - tr.p[:, 2].min(), abs=1e-12)
        # a grounded run: the vertical impulse over one cycle carries the weight
        impulse = np.trapezoid(fz, tr.t) if hasattr(np, "trapezoid") else np.trapz(fz, tr.t)
        assert impulse == pytest.approx(tr.mass * tr.gravity * tr.duration, rel=2e-3)
    image = mpimg.imread(timed_library / "gait_timing.png")
    assert image.ndim == 3 and image.shape[0] > 500 and image.shape[1] > 500
    assert np.ptp(image[..., :3]) > 0.5  # not a blank canvas


# ------------------------------------------------------------------------ RL side
def _attitude_gap(tr) -> float:
    return float(min(np.linalg.norm(tr.q[-1] - tr.q[0]), np.linalg.norm(tr.q[-1] + tr.q[0])))


def test_looped_reference_between_entries_of_different_periods_is_continuous(timed_library):
    lib = Library.load(timed_library)
    a, b = lib.entry(0), lib.entry(1)
    assert abs(a.duration - b.duration) > 0.1  # 1.0 s vs 0.82 s cycles
    ref = lib.reference(speed=0.3)
    s = (0.3 - 0.1) / (0.5 - 0.1)
    assert ref.period == pytest.approx((1 - s) * a.duration + s * b.duration, rel=1e-12)
    eps = 1e-7
    for loop in (1, 2, 5):
        t = loop * ref.period
        before, after = ref.at(t - eps), ref.at(t + eps)
        speed = max(np.linalg.norm(before["v"]), 1e-3)
        assert np.linalg.norm(after["p"] - before["p"]) <= 3 * speed * eps + 1e-9
        np.testing.assert_allclose(after["v"], before["v"], atol=1e-5)
        np.testing.assert_allclose(after["w"], before["w"], atol=1e-5)
        # attitude: each entry closes its loop only to within θ_mirror / θ_tol, the blend no worse
        jump = min(np.linalg.norm(after["q"] - before["q"]), np.linalg.norm(after["q"] + before["q"]))
        assert jump <= max(_attitude_gap(a), _attitude_gap(b)) + 1e-5
        assert jump < 2 * math.sin(math.radians(2.0) / 2)
        assert before["phase"] == pytest.approx(1.0, abs=1e-6) and after["phase"] == pytest.approx(0.0, abs=1e-6)
        np.testing.assert_allclose(after["contact_smooth"], before["contact_smooth"], atol=1e-4)
    # one loop advances the CoM by the blend's own displacement, and the reference moves forward
    np.testing.assert_allclose(ref.at(ref.period)["p"] - ref.at(0.0)["p"], ref.displacement, atol=1e-9)
    assert ref.displacement[0] == pytest.approx((1 - s) * 0.1 * a.duration + s * 0.5 * b.duration, rel=1e-5)
    # the phase advances at the blended period: half a period in, the phase is one half
    assert ref.at(2.5 * ref.period)["phase"] == pytest.approx(0.5, abs=1e-9)
    assert not math.isclose(ref.period, a.duration) and not math.isclose(ref.period, b.duration)
