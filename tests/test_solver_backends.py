"""Solver backends: FATROP on the stage-wise layout solves the same NLP as IPOPT.

Checked against IPOPT and against the independent constraint check (srbm.to.verify), not
against FATROP's own output: the staged NLP must evaluate to the original rows and objective
at any point, both backends must reach the same optimum from the same guess, and a library
must build with the new backend.
"""

import numpy as np
import pytest

from conftest import run_cli
from srbm.registry import UnknownName
from srbm.tasks.maneuver_config import build_problem
from srbm.to.backends import make_backend
from srbm.to.backends.cache import cached_problem, problem_key
from srbm.to.backends.staging import StagedNLP
from srbm.to.verify import failures, verify, worst_violation

SMALL = {
    "spin_jump": ["maneuver=spin_jump", "height=1.1", "maneuver.knots=6"],
    "run": ["maneuver=run", "speed=1.5", "maneuver.knots=6"],
    "turn": ["maneuver=turn", "speed=1.5", "angle=60", "maneuver.knots=6"],
    "turn_then_turn": ["maneuver=turn_then_turn", "maneuver.knots=5"],
}


def _solve(compose, overrides, backend):
    problem = build_problem(compose(*overrides, f"solver={backend}"))
    return problem, problem.solve()


@pytest.mark.parametrize("maneuver", sorted(SMALL))
def test_staged_nlp_is_the_same_nlp(compose, maneuver):
    """At a random point the staged rows equal the original rows (permuted), the copy gaps
    vanish and the objective is the same: a re-expression, not another problem."""
    import casadi as ca

    problem = build_problem(compose(*SMALL[maneuver]))
    st = StagedNLP(problem.nlp, problem.g, problem.nlp.objective, problem.nlp.parameter_vector())
    rng = np.random.default_rng(0)
    x = problem.initial_guess(problem.parameter_vector()) + 0.05 * rng.standard_normal(problem.nlp.num_vars)
    p = problem.parameter_vector()
    g0, f0 = (np.asarray(v).ravel() for v in problem._functions(x, p))
    fs = ca.Function("staged", [st.w, st.p], [st.g, st.f])
    g1, f1 = (np.asarray(v).ravel() for v in fs(st.from_original(x), p))
    np.testing.assert_allclose(st.rows_to_original(g1), g0, rtol=1e-12, atol=1e-12)
    gaps = np.setdiff1d(np.arange(st.num_rows), st.row_index)
    assert gaps.size > 0 and np.all(g1[gaps] == 0.0)
    assert f1[0] == pytest.approx(f0[0], rel=1e-12)
    assert np.array_equal(st.to_original(st.from_original(x)), x)
    # the layout is stage-wise: every path row of stage s reads only stage s
    assert sum(st.nx) + sum(st.nu) == st.w.numel() and len(st.nx) == st.stages
    assert st.nx[0] == 0 and max(st.nx) < 40   # copies carried, not the horizon


@pytest.mark.parametrize("maneuver", sorted(SMALL))
def test_both_backends_reach_the_same_verified_optimum(compose, maneuver):
    _, ref = _solve(compose, SMALL[maneuver], "ipopt")
    problem, res = _solve(compose, SMALL[maneuver], "fatrop")
    assert problem.backend.name == "fatrop"
    for r in (ref, res):
        assert r.converged, r.status
        assert worst_violation(verify(r.trajectory)) <= 1e-6, failures(r.trajectory)
    assert res.cost == pytest.approx(ref.cost, rel=1e-4)
    a, b = ref.trajectory, res.trajectory
    np.testing.assert_allclose(b.t, a.t, atol=1e-4)
    np.testing.assert_allclose(b.p, a.p, atol=1e-3)
    np.testing.assert_allclose(b.foot_force, a.foot_force, atol=1e-2 * ref.trajectory.mass * 9.81)


def test_library_builds_with_fatrop(compose, tmp_path):
    """The builder on plain data (srbm.library_build), without the task edge; full body off."""
    from omegaconf import OmegaConf

    from srbm.library import Library
    from srbm.library_build import LibraryBuild, build_library, library_identity, sweep_values

    cfg = compose("library=run_speeds", "library.values=[1.0,1.3,1.6]", "maneuver.knots=6", "solver=fatrop")
    plain = OmegaConf.to_container(cfg, resolve=True)
    values = sweep_values(plain["library"])
    build = LibraryBuild(name="fatrop", parameter="speed", maneuver="run", values=values, directory=tmp_path / "lib",
                         identity=library_identity(plain, values), config_yaml=OmegaConf.to_yaml(plain),
                         durations=plain["library"]["durations"], plots=False, recording=False)
    summary = build_library(build, build_problem(cfg), tmp_path)
    assert summary["converged"] == 3 and summary["failed_values"] == []
    lib = Library.load(tmp_path / "lib")
    for i, value in enumerate(lib.parameters):
        tr = lib.entry(i)
        assert not failures(tr), failures(tr)
        assert (tr.p[-1, 0] - tr.p[0, 0]) / tr.duration == pytest.approx(value, abs=1e-6)


def test_unknown_backend_is_a_one_line_error(compose, tmp_path):
    problem = build_problem(compose(*SMALL["run"]))
    with pytest.raises(UnknownName, match="did you mean 'fatrop'|Did you mean 'fatrop'"):
        make_backend(problem, {"backend": "fatorp"})
    proc = run_cli("maneuver=run", "maneuver.knots=4", "solver.backend=fatorp", "output.plots=false",
                   "output.recording=false", f"hydra.run.dir={tmp_path / 'job'}")
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr and "fatorp" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_problem_cache_shares_one_build_per_config(compose):
    from srbm.tasks.maneuver_config import segments_of
    from srbm.to.problem import robot_params
    from omegaconf import OmegaConf

    def inputs(*extra):
        cfg = compose(*SMALL["run"], *extra)
        c = lambda node: OmegaConf.to_container(node, resolve=True)  # noqa: E731
        return (cfg.maneuver.name, segments_of(cfg.maneuver), int(cfg.maneuver.knots), robot_params(c(cfg.robot)),
                c(cfg.constraints), c(cfg.solver), c(cfg.objective))

    a, b, other = inputs(), inputs(), inputs("solver=fatrop")
    assert problem_key(*a) == problem_key(*b) != problem_key(*other)
    pa, pb, po = cached_problem(*a), cached_problem(*b), cached_problem(*other)
    assert pa is pb and po is not pa and po.solver_cfg["backend"] == "fatrop"
    assert pa.solve().converged
