"""Compile a maneuver config into a CasADi/IPOPT problem, solve it, and read a Trajectory back.

``ManeuverProblem`` is built once (the expensive part: symbolic graph + solver) and can be
solved many times with other parameter values and warm starts, which is what libraries do.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from srbm.to.constraints import build_terms
from srbm.to.maneuvers import CompiledManeuver, Frame, ModeGuess, compile_maneuver
from srbm.to.transcription import STATE_SIZE, RobotParams, Transcription
from srbm.trajectory import Trajectory

# IPOPT options that keep a warm start where it is (the defaults, mu_init 0.1 and
# bound_push 0.01, push it back into the interior). Measured on a 0.1 m/s-step running sweep:
# 3-4 iterations per entry here vs ~22 with mu_init 1e-4 / pushes 1e-6.
WARM_START_OPTIONS = {"warm_start_init_point": "yes", "mu_init": 1e-7,
                      "warm_start_bound_push": 1e-9, "warm_start_bound_frac": 1e-9,
                      "warm_start_slack_bound_push": 1e-9, "warm_start_slack_bound_frac": 1e-9,
                      "warm_start_mult_bound_push": 1e-9}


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


def robot_params(robot_cfg) -> RobotParams:
    r = dict(robot_cfg)
    return RobotParams(
        mass=float(r["mass"]), inertia=np.asarray(r["inertia"], float).reshape(3, 3),
        gravity=float(r["gravity"]), leg_length_max=float(r["leg_length_max"]),
        leg_cone_deg=float(r["leg_cone_deg"]), mu=float(r["mu"]), force_max=float(r["force_max"]),
        yank_max=float(r["yank_max"]), omega_max=float(r["omega_max"]),
        delta_min=float(r["delta_min"]), com_height=float(r["com_height"]))


class ManeuverProblem:
    """One compiled NLP for a maneuver (structure fixed, parameters free)."""

    def __init__(self, name: str, segments_cfg: list[dict], knots: int, robot: RobotParams,
                 constraints_cfg: dict, solver_cfg: dict | None = None) -> None:
        t0 = time.perf_counter()
        self.name = name
        self.robot = robot
        self.maneuver: CompiledManeuver = compile_maneuver(name, segments_cfg, robot)
        self.nlp = Transcription(self.maneuver.modes, knots, robot, self.maneuver.parameter_names)
        self.terms = build_terms(constraints_cfg)
        self.constraint_settings = {t.term_name: {k: v for k, v in vars(t).items()} for t in self.terms}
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
                opts.update(self.solver_cfg.get("warm_start") or WARM_START_OPTIONS)
            self._solvers[warm] = ca.nlpsol(
                "srbm", "ipopt", self._nlp,
                {"expand": bool(self.solver_cfg.get("expand", True)), "print_time": False,
                 "error_on_fail": False, "ipopt": opts})
        return self._solvers[warm]

    # ------------------------------------------------------------------ parameters & guesses
    def parameter_vector(self, overrides: dict[str, float] | None = None) -> np.ndarray:
        values = self.maneuver.parameter_values()
        for key, value in (overrides or {}).items():
            matched = [k for k in values if k == key or k.split(".", 1)[1] == key]
            if not matched:
                raise KeyError(f"{self.name} has no parameter {key!r}; parameters: {sorted(values)}")
            for k in matched:
                values[k] = float(value)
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

    # ------------------------------------------------------------------ solve
    def solve(self, overrides: dict[str, float] | None = None, warm: dict | None = None,
              meta: dict | None = None) -> SolveResult:
        pvec = self.parameter_vector(overrides)
        args = {"p": pvec, "lbx": self.nlp.lbx, "ubx": self.nlp.ubx, "lbg": self.lbg, "ubg": self.ubg}
        if warm is not None:
            args.update(x0=warm["x"], lam_g0=warm["lam_g"], lam_x0=warm["lam_x"])
        else:
            args["x0"] = self.initial_guess(pvec)
        solver = self._solver(warm is not None)
        t0 = time.perf_counter()
        sol = solver(**args)
        solve_time = time.perf_counter() - t0
        stats = solver.stats()
        x = np.asarray(sol["x"]).ravel()
        g_val, f_val = self._functions(x, pvec)
        violations = self.violations(np.asarray(g_val).ravel(), x)
        status = str(stats.get("return_status", "unknown"))
        converged = bool(stats.get("success", False)) and max(violations.values()) < 1e-6
        cost = float(f_val) * self.robot.weight ** 2
        traj_meta = {"maneuver": self.name, "parameters": self.parameter_dict(pvec),
                     "solver": {"status": status, "converged": converged,
                                "iterations": int(stats.get("iter_count", -1)),
                                "solve_time_s": solve_time, "cost": cost, "warm_start": warm is not None},
                     "constraints": self.constraint_settings,
                     "segments": [dict(s.settings(), kind=s.kind, **self.maneuver.segment_params(s, self.parameter_dict(pvec))) for s in self.maneuver.segments],
                     "mode_headings": [float(h) for h in self.maneuver.headings(self.parameter_dict(pvec))[0]],
                     "mode_duration_bounds": [list(m.duration) for m in self.maneuver.modes],
                     "stand_height": self.robot.com_height,
                     "knots_per_mode": self.nlp.knots}
        traj_meta.update(meta or {})
        traj = self.trajectory(x, traj_meta)
        return SolveResult(trajectory=traj, x=x, lam_g=np.asarray(sol["lam_g"]).ravel(),
                           lam_x=np.asarray(sol["lam_x"]).ravel(), status=status, converged=converged,
                           iterations=int(stats.get("iter_count", -1)), solve_time=solve_time, cost=cost,
                           max_violation=max(violations.values()), violations=violations)

    def violations(self, g: np.ndarray, x: np.ndarray) -> dict[str, float]:
        """Largest violation per constraint block and of the variable bounds."""
        out = {}
        for name, sl in self.nlp.block_slices().items():
            over = np.maximum(g[sl] - self.ubg[sl], self.lbg[sl] - g[sl])
            out[name] = float(max(0.0, over.max())) if over.size else 0.0
        out["variable_bounds"] = float(max(0.0, np.max(np.maximum(x - self.nlp.ubx, self.nlp.lbx - x))))
        return out

    # ------------------------------------------------------------------ decode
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
                                             self.robot.delta_min + 0.04, arrays["q"])
        return Trajectory(**arrays, modes=[m.name for m in self.maneuver.modes], mass=self.robot.mass,
                          inertia=self.robot.inertia, gravity=self.robot.gravity, meta=meta)


def _foot_positions(t, p, mode_index, stance_pos, spacing, q):
    """Stance feet where placed; swing feet linear in time between their stance locations."""
    K = t.shape[0]
    out = np.zeros((K, 2, 3))
    modes = int(mode_index.max()) + 1
    t_mode = [(t[mode_index == m][0], t[mode_index == m][-1]) for m in range(modes)]
    for foot, side in ((0, 1.0), (1, -1.0)):
        # (time, position) anchors: the span of each stance of this foot
        anchors = []
        for m in range(modes):
            if foot in stance_pos[m]:
                anchors += [(t_mode[m][0], stance_pos[m][foot]), (t_mode[m][1], stance_pos[m][foot])]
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
