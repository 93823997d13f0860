"""Built problems, shared within a process, keyed by a hash of everything that shapes them.

Building a :class:`~srbm.to.problem.ManeuverProblem` (symbolic graph, constraint terms) and
its solver objects (SX expansion, derivatives; FATROP's stage-wise layout) costs 0.5-3 s; a
solve then costs 0.1-1 s. A library, a benchmark, a test session or a multirun job that
solves the same configuration again gets the same object back.

Two keys:

* :func:`problem_key`, of every input: the same key returns the very same object;
* :func:`structure_key`, of every input but the values of the maneuver's NLP parameters
  (``speed``, ``height``, ``yaw``, ``angle``, ...: symbols of the NLP, numbers only as the
  defaults a solve starts from). The same structure returns a shallow copy of the built
  problem that shares its NLP and solver objects and carries a freshly compiled maneuver
  with the new default values: ``-m speed=0.5,1.0,1.5`` builds once.

Nothing is written to disk (compiling the NLP functions to C bought < 10 % per solve here,
docs/benchmarks.md, and a CasADi serialisation is not worth its load-time risk).
"""

from __future__ import annotations

import copy
import hashlib
import json
import time
from collections import OrderedDict

_CACHE: OrderedDict[str, object] = OrderedDict()       # problem_key -> problem
_STRUCTURES: OrderedDict[str, object] = OrderedDict()  # structure_key -> first problem built
MAX_ENTRIES = 8
STATS = {"built": 0, "same": 0, "reparametrised": 0}


def _plain(obj):
    import dataclasses

    import numpy as np

    if dataclasses.is_dataclass(obj):
        return _plain(dataclasses.asdict(obj))
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _digest(**parts) -> str:
    blob = json.dumps(_plain(parts), sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def problem_key(name: str, segments_cfg, knots: int, robot, constraints_cfg, solver_cfg, objective) -> str:
    """sha256 of the problem's inputs (robot as its parameters, arrays as lists)."""
    return _digest(name=name, segments=segments_cfg, knots=int(knots), robot=robot,
                   constraints=constraints_cfg, solver=solver_cfg, objective=objective)


def without_parameters(segments_cfg) -> list[dict]:
    """The segment configs without the values of their kinds' NLP parameters."""
    from srbm.to.maneuvers import SEGMENTS

    out = []
    for seg in segments_cfg or []:
        seg = dict(seg)
        try:
            names = set(SEGMENTS.get(seg.get("kind")).parameters)
        except Exception:  # an unknown kind: keep everything, the build reports it
            names = set()
        out.append({k: v for k, v in seg.items() if k not in names})
    return out


def structure_key(name: str, segments_cfg, knots: int, robot, constraints_cfg, solver_cfg, objective) -> str:
    """:func:`problem_key` without the NLP parameters' values: problems that differ only there share it."""
    return problem_key(name, without_parameters(segments_cfg), knots, robot, constraints_cfg, solver_cfg, objective)


def _remember(store: OrderedDict, key: str, problem) -> None:
    store[key] = problem
    store.move_to_end(key)
    while len(store) > MAX_ENTRIES:
        store.popitem(last=False)


def reparametrised(problem, segments_cfg):
    """A copy of ``problem`` sharing its NLP and solvers, with the maneuver compiled from ``segments_cfg``."""
    from srbm.to.maneuvers import compile_maneuver

    t0 = time.perf_counter()
    clone = copy.copy(problem)
    clone.maneuver = compile_maneuver(problem.name, segments_cfg, problem.robot)
    clone.build_time = time.perf_counter() - t0
    if clone.maneuver.parameter_names != problem.maneuver.parameter_names or \
            [m.name for m in clone.maneuver.modes] != [m.name for m in problem.maneuver.modes]:
        raise RuntimeError("problem cache: a reparametrised maneuver changed its structure")
    return clone


def cached_problem(name: str, segments_cfg, knots: int, robot, constraints_cfg, solver_cfg=None, objective=None):
    """The ManeuverProblem of these inputs, built on the first call and returned again after.

    Same signature as ``ManeuverProblem(...)``. The object is shared: its solves are
    sequential and stateless apart from the solver objects it keeps, so callers may share it.
    ``problem.cache_hit`` says how the object was made: ``"built"`` or ``"reparametrised"``
    (from a problem of the same structure); :data:`STATS` also counts the ``"same"`` returns.
    """
    from srbm.to.problem import ManeuverProblem

    key = problem_key(name, segments_cfg, knots, robot, constraints_cfg, solver_cfg, objective)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        STATS["same"] += 1
        return _CACHE[key]
    skey = structure_key(name, segments_cfg, knots, robot, constraints_cfg, solver_cfg, objective)
    if skey in _STRUCTURES:
        _STRUCTURES.move_to_end(skey)
        problem = reparametrised(_STRUCTURES[skey], segments_cfg)
        problem.cache_hit = "reparametrised"
    else:
        problem = ManeuverProblem(name, segments_cfg, knots, robot, constraints_cfg, solver_cfg, objective=objective)
        problem.cache_hit = "built"
        _remember(_STRUCTURES, skey, problem)
    STATS[problem.cache_hit] += 1
    problem.config_hash = key
    _remember(_CACHE, key, problem)
    return problem


def clear() -> None:
    _CACHE.clear()
    _STRUCTURES.clear()
