"""`solver=ipopt_fast` and the problem cache (issue #13).

The tuned IPOPT config must reach the optimum the default config reaches, re-checked by the
independent check (srbm.to.verify), with the default's tolerances; the cache must give a
problem indistinguishable from a fresh build, also when only the NLP parameters differ.
"""

import json

import numpy as np
import pytest
from omegaconf import OmegaConf

from conftest import run_cli
from srbm.tasks.maneuver_config import build_problem, segments_of
from srbm.to.backends import cache
from srbm.to.problem import ManeuverProblem, robot_params
from srbm.to.verify import failures, verify, worst_violation

SMALL = {
    "spin_jump": ["maneuver=spin_jump", "height=1.1", "maneuver.knots=6"],
    "run": ["maneuver=run", "speed=1.5", "maneuver.knots=6"],
    "turn": ["maneuver=turn", "speed=1.5", "angle=60", "maneuver.knots=6"],
    "turn_then_turn": ["maneuver=turn_then_turn", "maneuver.knots=5"],
}


@pytest.mark.parametrize("maneuver", sorted(SMALL))
def test_ipopt_fast_reaches_the_verified_ipopt_optimum(compose, maneuver):
    ref = build_problem(compose(*SMALL[maneuver], "solver=ipopt")).solve()
    problem = build_problem(compose(*SMALL[maneuver], "solver=ipopt_fast"))
    res = problem.solve()
    assert problem.solver_cfg["ipopt"]["mu_strategy"] == "adaptive"
    for r in (ref, res):
        assert r.converged, r.status
        assert worst_violation(verify(r.trajectory)) <= 1e-6, failures(r.trajectory)
    assert res.cost == pytest.approx(ref.cost, rel=1e-4)
    np.testing.assert_allclose(res.trajectory.t, ref.trajectory.t, atol=1e-3)


def test_ipopt_fast_keeps_the_default_tolerances(compose):
    """The speed comes from the ordering and the barrier rule, not from stopping earlier."""
    base = OmegaConf.to_container(compose("solver=ipopt").solver, resolve=True)
    fast = OmegaConf.to_container(compose("solver=ipopt_fast").solver, resolve=True)
    for key in ("tol", "constr_viol_tol", "acceptable_tol", "acceptable_constr_viol_tol", "max_iter", "linear_solver"):
        assert fast["ipopt"][key] == base["ipopt"][key], key
    assert fast["backend"] == "ipopt" and fast["expand"] is True
    # warm starts keep the start point: the default's warm options, on the monotone rule
    assert {k: v for k, v in fast["warm_start"].items() if k != "mu_strategy"} == base["warm_start"]
    assert fast["warm_start"]["mu_strategy"] == "monotone"


def _inputs(compose, *overrides):
    cfg = compose(*overrides)
    c = lambda node: OmegaConf.to_container(node, resolve=True)  # noqa: E731
    return (cfg.maneuver.name, segments_of(cfg.maneuver), int(cfg.maneuver.knots), robot_params(c(cfg.robot)),
            c(cfg.constraints), c(cfg.solver), c(cfg.objective))


@pytest.mark.parametrize("first,second", [
    (["maneuver=run", "speed=1.0"], ["maneuver=run", "speed=2.5"]),
    (["maneuver=spin_jump", "height=1.1", "yaw=-90"], ["maneuver=spin_jump", "height=1.3", "yaw=-45"]),
    (["maneuver=turn", "angle=90", "speed=2.0"], ["maneuver=turn", "angle=-60", "speed=1.2"]),
    (["maneuver=long_jump", "distance=0.6"], ["maneuver=long_jump", "distance=0.9"]),
])
def test_reparametrised_problem_is_a_fresh_build(compose, first, second):
    """Another speed/height/yaw/angle/distance reuses the NLP: its rows, bounds, guess and
    parameters are those of a problem built from scratch at those values."""
    cache.clear()
    knots = ["maneuver.knots=5"]
    a = cache.cached_problem(*_inputs(compose, *first, *knots))
    b = cache.cached_problem(*_inputs(compose, *second, *knots))
    assert (a.cache_hit, b.cache_hit) == ("built", "reparametrised")
    assert b._nlp is a._nlp and b._solvers is a._solvers and b.config_hash != a.config_hash
    assert cache.cached_problem(*_inputs(compose, *second, *knots)) is b
    fresh = ManeuverProblem(*_inputs(compose, *second, *knots)[:6], objective=_inputs(compose, *second, *knots)[6])
    p = b.parameter_vector()
    np.testing.assert_array_equal(p, fresh.parameter_vector())
    assert not np.array_equal(p, a.parameter_vector())
    np.testing.assert_array_equal(b.initial_guess(p), fresh.initial_guess(p))
    for x, y in zip(b.variable_bounds(b.duration_bounds()), fresh.variable_bounds(fresh.duration_bounds())):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(b.lbg, fresh.lbg)
    np.testing.assert_array_equal(b.ubg, fresh.ubg)
    rng = np.random.default_rng(1)
    x = fresh.initial_guess(p) + 0.05 * rng.standard_normal(fresh.nlp.num_vars)
    for u, v in zip(b._functions(x, p), fresh._functions(x, p)):
        np.testing.assert_allclose(np.asarray(u), np.asarray(v), rtol=1e-12, atol=1e-12)
    r = b.solve()
    assert r.converged and not failures(r.trajectory)
    assert r.trajectory.meta["parameters"] == fresh.parameter_dict(p)


def test_build_problem_builds_once_per_structure(compose):
    cache.clear()
    p1 = build_problem(compose("maneuver=run", "speed=1.0", "maneuver.knots=4"))
    p2 = build_problem(compose("maneuver=run", "speed=1.5", "maneuver.knots=4"))
    p3 = build_problem(compose("maneuver=run", "speed=1.5", "maneuver.knots=5"))
    assert (p1.cache_hit, p2.cache_hit, p3.cache_hit) == ("built", "reparametrised", "built")
    assert p2.parameter_dict(p2.parameter_vector()) == {"0.speed": 1.5}


def test_bad_ipopt_option_is_a_one_line_error(tmp_path):
    proc = run_cli("maneuver=run", "maneuver.knots=4", "solver=ipopt_fast", "solver.ipopt.mu_strategy=bogus",
                   "output.plots=false", "output.recording=false", "fullbody.enabled=false",
                   f"hydra.run.dir={tmp_path / 'job'}")
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "solver.ipopt" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_bench_compares_backends_and_rates_the_criteria(tmp_path, capsys):
    from srbm.bench.solve import main

    out = tmp_path / "solve.json"
    main(["--repeats", "1", "--only", "run", "--backends", "ipopt,ipopt_fast", "--json", str(out), "maneuver.knots=4"])
    data = json.loads(out.read_text())
    rows = {r["backend"]: r for r in data["results"]}
    assert set(rows) == {"ipopt", "ipopt_fast"}
    for r in rows.values():
        assert {"maneuver", "backend", "median_solve_s", "iterations", "cost", "converged"} <= set(r)
        assert r["converged"] and r["max_check_violation"] <= 1e-6
    assert rows["ipopt_fast"]["speedup_vs_ipopt"] == pytest.approx(
        rows["ipopt"]["median_solve_s"] / rows["ipopt_fast"]["median_solve_s"])
    verdict = data["done_when"]
    assert verdict["backend"] == "ipopt_fast" and verdict["costs_within_1e-4"] is True
    assert verdict["spin_jump_median_le_0.1s"] is None      # not measured in this run
    with pytest.raises(SystemExit):
        main(["--backends", "ipopt,ipopt_fastt", "--json", str(out)])
    assert "no solver config ['ipopt_fastt']" in capsys.readouterr().err
