"""Compile a maneuver config into a CasADi/IPOPT problem, solve it, and read a Trajectory back.

``ManeuverProblem`` is built once (the expensive part: symbolic graph + solver) and can be
solved many times with other parameter values, other mode-duration bounds (a library's
stepping-frequency schedule; durations are decision variables, so their bounds are ``lbx``/``ubx``
of the same NLP) and warm starts, which is what libraries do.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from srbm.to.constraints import split_terms
from srbm.to.maneuvers import CompiledManeuver, Frame, ModeGuess, compile_maneuver
from srbm.to.solver_config import SolverConfig
from srbm.to.transcription import STATE_SIZE, RobotParams, Transcription
from srbm.trajectory import Trajectory



@dataclass
class SolveResult:
    trajectory: Trajectory
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    status: str
    converged: bool
    iterations: int
    solve_time: float
    cost: float
    max_violation: float
    violations: dict[str, float] = field(default_factory=dict)

    def stats(self) -> dict:
        return {"status": self.status, "converged": self.converged, "iterations": self.iterations,
                "solve_time_s": self.solve_time, "cost": self.cost,
                "max_constraint_violation": self.max_violation}


def scheduled_durations(schedule: dict, value: float) -> dict[str, tuple[float, float]]:
    """Duration bounds of a schedule at a swept ``value``: ``{mode name: (min, max)}``.

    ``schedule`` is ``{"modes": [mode names], "points": [[value, min, max], ...]}`` (rows in
    increasing value); between rows the bounds are linear in the value. A value outside the
    rows is an error, not an extrapolation.
    """
    points = np.asarray(schedule.get("points") or [], dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError("a duration schedule's points are rows [value, min, max]")
    if np.any(np.diff(points[:, 0]) <= 0):
        raise ValueError(f"a duration schedule's values must increase: {points[:, 0].tolist()}")
    if not np.all((points[:, 1] > 0) & (points[:, 1] <= points[:, 2])):
        raise ValueError("a duration schedule needs 0 < min <= max in every row")
    lo_v, hi_v = points[0, 0], points[-1, 0]
    if not lo_v - 1e-9 <= value <= hi_v + 1e-9:
        raise ValueError(f"value {value:g} is outside the duration schedule's range [{lo_v:g}, {hi_v:g}]")
    lo = float(np.interp(value, points[:, 0], points[:, 1]))
    hi = float(np.interp(value, points[:, 0], points[:, 2]))
    modes = list(schedule.get("modes") or [])
    if not modes:
        raise ValueError("a duration schedule names the modes it bounds (modes: [...])")
    return {m: (lo, hi) for m in modes}


def robot_params(robot_cfg) -> RobotParams:
    """The solver's view of ``robot`` (conf/robot, schema ``srbm.config.RobotConfig``): every field
    of :class:`RobotParams` taken from it by name, numbers as floats, the inertia as 3x3."""
    r = dict(robot_cfg)
    values = {f.name: float(r[f.name]) for f in dataclasses.fields(RobotParams) if f.name != "inertia"}
    return RobotParams(inertia=np.asarray(r["inertia"], float).reshape(3, 3), **values)


class ManeuverProblem:
    """One compiled NLP for a maneuver (structure fixed, parameters free)."""

    def __init__(self, name: str, segments_cfg: list[dict], knots: int, robot: RobotParams,
                 constraints_cfg: dict, solver_cfg: dict | None = None, objective: dict | None = None) -> None:
        """``objective``: ``{"term": <name in OBJECTIVES>, **params}``; None is the paper's integral."""
        t0 = time.perf_counter()
        self.name = name
        self.robot = robot
        self.maneuver: CompiledManeuver = compile_maneuver(name, segments_cfg, robot)
        spec = dict(objective or {})
        self.objective = {"term": spec.pop("term", None) or "force_squared_integral", **spec}
        self.nlp = Transcription(self.maneuver.modes, knots, robot, self.maneuver.parameter_names,
                                 objective_term=self.objective["term"], objective_params=spec)
        # the terms that apply, and the beyond-the-paper ones off for want of the robot's numbers
        self.terms, self.terms_off = split_terms(constraints_cfg)
        self.constraint_settings = {t.term_name: {k: v for k, v in vars(t).items()} for t in self.terms}
        self._duration_term = next((t for t in self.terms if t.term_name == "mode_duration"), None)
        headings, starts = self.maneuver.headings(self.nlp.params)
        for term in self.terms:
            term.apply(self.nlp, headings)
        for seg, ms, h0 in zip(self.maneuver.segments, self.maneuver.mode_ranges, starts):
            seg.constrain(self.nlp, ms, self.maneuver.segment_params(seg, self.nlp.params), h0, first=seg.index == 0)
        # gauge: the maneuver starts above the origin
        self.nlp.set_bounds(self.nlp.state_index(0, "p", 0)[:2], 0.0, 0.0)
        g, self.lbg, self.ubg = self.nlp.constraint_vector()
        self.g = g
        self.solver_cfg = dict(solver_cfg or {})
        nlp = {"x": self.nlp.x, "p": self.nlp.parameter_vector(), "f": self.nlp.objective, "g": g}
        self._functions = ca.Function("srbm_eval", [self.nlp.x, self.nlp.parameter_vector()],
                                      [g, self.nlp.objective])
        self._solvers = {}
        self._nlp = nlp
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ solver handles
    def _solver(self, warm: bool):
        if warm not in self._solvers:
            opts = dict(self.solver_cfg.get("ipopt", {}))
            if warm:
                # a solver config without warm-start options: the schema's (srbm.to.solver_config.SolverConfig)
                opts.update(self.solver_cfg.get("warm_start") or SolverConfig().warm_start)
            self._solvers[warm] = ca.nlpsol(
                "srbm", "ipopt", self._nlp,
                {"expand": bool(self.solver_cfg.get("expand", True)), "print_time": False,
                 "error_on_fail": False, "ipopt": opts})
        return self._solvers[warm]

    @property
    def backend(self):
        """The solver backend named by ``solver.backend`` (srbm.to.backends; default ipopt), built once."""
        if getattr(self, "_backend", None) is None:
            from srbm.to.backends import make_backend

            self._backend = make_backend(self)
        return self._backend

    # ------------------------------------------------------------------ parameters & guesses
    def parameter_vector(self, overrides: dict[str, float] | None = None) -> np.ndarray:
        values = self.maneuver.parameter_values()
        for key, value in (overrides or {}).items():
            matched = [k for k in values if k == key or k.split(".", 1)[1] == key]
            if not matched:
                raise KeyError(f"{self.name} has no parameter {key!r}; parameters: {sorted(values)}")
            for k in matched:
                values[k] = float(value)
        unset = [n for n in self.maneuver.boundary_names if not np.isfinite(values[n])]
        if unset:
            raise ValueError(f"{self.name}: the boundary parameters {sorted({n.split('.', 1)[1] for n in unset})} "
                             "have no value (a joined maneuver's running state: srbm.gait_join.GaitJoin.parameters())")
        return np.array([values[n] for n in self.maneuver.parameter_names])

    def parameter_dict(self, pvec: np.ndarray) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.maneuver.parameter_names, pvec)}

    def initial_guess(self, pvec: np.ndarray) -> np.ndarray:
        """A guess from the maneuver's own description, chained segment to segment."""
        values = self.parameter_dict(pvec)
        frame = Frame()
        guesses: list[ModeGuess] = []
        for seg in self.maneuver.segments:
            params = self.maneuver.segment_params(seg, values)
            seg_guess = seg.guess(params, frame, self.nlp.knots)
            guesses += seg_guess
            last = seg_guess[-1]
            frame = Frame(heading=seg.end_heading(params, frame.heading),
                          time=frame.time + sum(gm.T for gm in seg_guess),
                          position=last.X[0:3, -1].copy())
        x0 = np.zeros(self.nlp.num_vars)
        for mv, gm in zip(self.nlp.vars, guesses):
            s = mv.slices()
            x0[s["X"]] = gm.X.ravel(order="F")
            x0[s["F"]] = gm.F.ravel(order="F")
            x0[s["T"]] = gm.T
            x0[s["P"]] = gm.P
        return np.clip(x0, self.nlp.lbx, self.nlp.ubx)

    # ------------------------------------------------------------------ duration bounds
    def duration_bounds(self, durations: dict | None = None) -> list[tuple[float, float]]:
        """Per-mode (min, max) duration: the maneuver's table, with ``durations`` (mode name ->
        (min, max), e.g. a library's schedule at one value) replacing the named modes' rows."""
        durations = dict(durations or {})
        modes = self.maneuver.modes
        unknown = sorted(set(durations) - {m.name for m in modes})
        if unknown:
            raise ValueError(f"{self.name} has no mode {unknown}; its modes: {sorted({m.name for m in modes})}")
        if durations and self._duration_term is None:
            raise ValueError("duration bounds given, but the mode_duration constraint is not enabled")
        out = []
        for m in modes:
            lo, hi = (float(v) for v in durations.get(m.name, m.duration))
            if not 0.0 < lo <= hi:
                raise ValueError(f"duration bounds of {m.name} must satisfy 0 < min <= max, got [{lo}, {hi}]")
            out.append((lo, hi))
        return out

    def variable_bounds(self, bounds: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
        """``lbx``, ``ubx`` with the mode durations bounded by ``bounds`` (as the mode_duration term does)."""
        lbx, ubx = self.nlp.lbx.copy(), self.nlp.ubx.copy()
        if self._duration_term is None:
            return lbx, ubx
        scale = float(self._duration_term.scale)
        for mv, (lo, hi) in zip(self.nlp.vars, bounds):
            i = mv.slices()["T"]
            lbx[i], ubx[i] = max(1e-3, lo / scale), min(10.0, hi * scale)
        return lbx, ubx

    # ------------------------------------------------------------------ solve
    def solve(self, overrides: dict[str, float] | None = None, warm: dict | None = None,
              meta: dict | None = None, durations: dict | None = None) -> SolveResult:
        """Solve at parameter ``overrides`` with mode ``durations`` bounds (see :meth:`duration_bounds`),
        warm-started from ``warm`` (``x``, ``lam_g``, ``lam_x`` of a neighbour) or cold."""
        pvec = self.parameter_vector(overrides)
        bounds = self.maneuver.stance_bounds(self.duration_bounds(durations), self.parameter_dict(pvec))
        lbx, ubx = self.variable_bounds(bounds)
        args = {"p": pvec, "lbx": lbx, "ubx": ubx, "lbg": self.lbg, "ubg": self.ubg}
        if warm is not None:
            # a neighbour's durations may lie outside this entry's bounds: start on the bound
            args.update(x0=np.clip(warm["x"], lbx, ubx), lam_g0=warm["lam_g"], lam_x0=warm["lam_x"])
        else:
            args["x0"] = np.clip(self.initial_guess(pvec), lbx, ubx)
        self.backend.prepare(warm is not None)  # solver objects are built outside the timing
        t0 = time.perf_counter()
        sol, stats = self.backend.solve(args, warm is not None)
        solve_time = time.perf_counter() - t0
        x = np.asarray(sol["x"]).ravel()
        g_val, f_val = self._functions(x, pvec)
        violations = self.violations(np.asarray(g_val).ravel(), x, lbx, ubx)
        status = str(stats.get("return_status", "unknown"))
        worst = max(violations.values()) if all(np.isfinite(list(violations.values()))) else float("inf")
        converged = bool(stats.get("success", False)) and bool(np.all(np.isfinite(x))) and worst < 1e-6
        cost = float(f_val) * self.robot.weight ** 2
        values = self.parameter_dict(pvec)
        boundary = set(self.maneuver.boundary_names)
        traj_meta = {"maneuver": self.name, "parameters": {k: v for k, v in values.items() if k not in boundary},
                     "solver": {"status": status, "converged": converged,
                                "iterations": int(stats.get("iter_count", -1)),
                                "solve_time_s": solve_time, "cost": cost, "warm_start": warm is not None,
                                "objective": dict(self.objective)},
                     "constraints": self.constraint_settings,
                     **({"constraints_off": list(self.terms_off)} if self.terms_off else {}),
                     "segments": [dict(s.settings(), kind=s.kind, **self.maneuver.segment_params(s, values)) for s in self.maneuver.segments],
                     "mode_headings": [float(h) for h in self.maneuver.headings(values)[0]],
                     "mode_duration_bounds": [list(b) for b in bounds],
                     "stand_height": self.robot.com_height,
                     "knots_per_mode": self.nlp.knots}
        footholds = self.boundary_footholds(x, values)
        if footholds is not None:
            traj_meta["footholds"] = footholds
        traj_meta.update(meta or {})
        traj = self.trajectory(x, traj_meta)
        return SolveResult(trajectory=traj, x=x, lam_g=np.asarray(sol["lam_g"]).ravel(),
                           lam_x=np.asarray(sol["lam_x"]).ravel(), status=status, converged=converged,
                           iterations=int(stats.get("iter_count", -1)), solve_time=solve_time, cost=cost,
                           max_violation=worst, violations=violations)

    def violations(self, g: np.ndarray, x: np.ndarray, lbx: np.ndarray | None = None,
                   ubx: np.ndarray | None = None) -> dict[str, float]:
        """Largest violation per constraint block and of the variable bounds (default: the built ones)."""
        lbx = self.nlp.lbx if lbx is None else lbx
        ubx = self.nlp.ubx if ubx is None else ubx
        out = {}
        for name, sl in self.nlp.block_slices().items():
            over = np.maximum(g[sl] - self.ubg[sl], self.lbg[sl] - g[sl])
            out[name] = float(np.max(over, initial=0.0)) if over.size else 0.0  # NaN stays NaN
        out["variable_bounds"] = float(np.max(np.maximum(x - ubx, lbx - x), initial=0.0))
        return out

    # ------------------------------------------------------------------ decode
    def boundary_footholds(self, x: np.ndarray, values: dict) -> dict | None:
        """Where the feet in the air at the ends lifted off / will land (the first segment's
        :meth:`~srbm.to.maneuvers.base.Segment.footholds_before`, the last one's ``footholds_after``),
        as ``Trajectory.meta["footholds"]`` holds them; None when no segment knows any."""
        starts = self.maneuver.headings(values)[1]
        first, last = self.maneuver.segments[0], self.maneuver.segments[-1]
        p_first = x[self.nlp.state_index(0, "p", 0)]
        p_last = x[self.nlp.state_index(len(self.nlp.vars) - 1, "p", self.nlp.knots - 1)]
        before = first.footholds_before(self.maneuver.segment_params(first, values), float(starts[0]), p_first)
        after = last.footholds_after(self.maneuver.segment_params(last, values), float(starts[-1]), p_last)
        if all(f is None for f in (*before, *after)):
            return None
        return {side: [None if f is None else [float(c) for c in f] for f in feet]
                for side, feet in (("before", before), ("after", after))}

    def trajectory(self, x: np.ndarray, meta: dict) -> Trajectory:
        N = self.nlp.knots
        rows = {k: [] for k in ("t", "p", "q", "v", "w", "contact", "foot_force", "mode_index")}
        stance_pos: list[dict[int, np.ndarray]] = []
        t_start = 0.0
        for m, mv in enumerate(self.nlp.vars):
            s = mv.slices()
            X = x[s["X"]].reshape((STATE_SIZE, N), order="F")
            F = x[s["F"]].reshape((3 * len(mv.mode.feet), N), order="F") * self.robot.weight
            T = float(x[s["T"]][0])
            feet = {foot: x[s["P"]][3 * i:3 * i + 3] for i, foot in enumerate(mv.mode.feet)}
            stance_pos.append(feet)
            rows["t"].append(t_start + np.linspace(0.0, T, N))
            t_start += T
            rows["p"].append(X[0:3].T)
            rows["q"].append(X[3:7].T)
            rows["v"].append(X[7:10].T)
            rows["w"].append(X[10:13].T)
            contact = np.zeros((N, 2), bool)
            force = np.zeros((N, 2, 3))
            for i, foot in enumerate(mv.mode.feet):
                contact[:, foot] = True
                force[:, foot, :] = F[3 * i:3 * i + 3].T
            rows["contact"].append(contact)
            rows["foot_force"].append(force)
            rows["mode_index"].append(np.full(N, m))
        arrays = {k: np.concatenate(v) for k, v in rows.items()}
        arrays["foot_pos"] = _foot_positions(arrays["t"], arrays["p"], arrays["mode_index"], stance_pos,
                                             self.robot.delta_min + 0.04, arrays["q"], meta.get("footholds"))
        return Trajectory(**arrays, modes=[m.name for m in self.maneuver.modes], mass=self.robot.mass,
                          inertia=self.robot.inertia, gravity=self.robot.gravity, meta=meta)


def _foot_positions(t, p, mode_index, stance_pos, spacing, q, footholds=None):
    """Stance feet where placed; swing feet linear in time between their stance locations (and the
    ground points just outside the trajectory, ``footholds``: Trajectory.meta["footholds"])."""
    K = t.shape[0]
    out = np.zeros((K, 2, 3))
    modes = int(mode_index.max()) + 1
    t_mode = [(t[mode_index == m][0], t[mode_index == m][-1]) for m in range(modes)]
    footholds = footholds or {}
    for foot, side in ((0, 1.0), (1, -1.0)):
        # (time, position) anchors: the span of each stance of this foot
        anchors = []
        before, after = (footholds.get(k) or [None, None] for k in ("before", "after"))
        if before[foot] is not None:
            anchors.append((t[0], np.asarray(before[foot], float)))
        for m in range(modes):
            if foot in stance_pos[m]:
                anchors += [(t_mode[m][0], stance_pos[m][foot]), (t_mode[m][1], stance_pos[m][foot])]
        if after[foot] is not None:
            anchors.append((t[-1], np.asarray(after[foot], float)))
        for k in range(K):
            m = mode_index[k]
            if foot in stance_pos[m]:
                out[k, foot] = stance_pos[m][foot]
                continue
            before = [a for a in anchors if a[0] <= t[k]]
            after = [a for a in anchors if a[0] >= t[k]]
            if before and after:
                (ta, pa), (tb, pb) = before[-1], after[0]
                s = 0.0 if tb <= ta else (t[k] - ta) / (tb - ta)
                out[k, foot] = (1 - s) * pa + s * pb
            else:
                w, x_, y_, z_ = q[k]
                yaw = np.arctan2(2 * (w * z_ + x_ * y_), 1 - 2 * (y_ * y_ + z_ * z_))
                out[k, foot] = [p[k, 0] - side * spacing * np.sin(yaw), p[k, 1] + side * spacing * np.cos(yaw), 0.0]
    return out
