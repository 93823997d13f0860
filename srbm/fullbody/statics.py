"""Quasi-static joint torques that hold a trajectory's ground reaction forces in a pose.

For a stance knot with foot forces F_f (world frame, ground on robot, at the foot points) the
leg joints are in static equilibrium when

    B^T tau_act + S^T tau_spring + J_eq^T lambda = -sum_f J_f^T F_f      (leg rows of nv)

with ``B`` selecting the motor joints (tau_act: joint torques, gear x motor torque), ``S`` the
shin and heel springs (stiff: they carry whatever torque their small deflection gives),
``J_eq`` the closed-chain (connect) rows with their constraint forces lambda -- the rods carry
the knee and foot loads to the tarsus and the foot -- and ``J_f`` the translational Jacobians
of the foot points (``mj_jacSite``). Every other joint (the rods' ball and hinge joints, the
tarsus, the foot crank) is passive: zero torque. The root's six rows are left out (the SRBM's
own dynamics balance them). Gravity and inertia of the legs are neglected: held statically, the
legs' own weight needs at most 3 % of a motor's limit in the 1.2 m spin jump and the 2 m/s run
(measured with ``mj_rne`` through the same equilibrium), while the GRFs reach several body
weights. The system is square (13 rows and unknowns per leg) and solved by least squares:
rows that nothing reaches (a rod spinning about its own axis) are zero on both sides, and the
free constraint-force components there do not enter the motor torques (checked: the null
space has no motor components).
"""

from __future__ import annotations

import numpy as np

from srbm.fullbody.model import Kinematics


def least_squares(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``argmin |a x - b|`` by LAPACK's SVD (``rcond`` 1e-9); where that SVD does not converge
    (LAPACK's gelsd fails on rare finite matrices: seen once in 10^6 training steps), by the
    regularized normal equations, whose solution differs only in the null space of ``a``, which
    holds no motor component (see the module docstring)."""
    try:
        x, *_ = np.linalg.lstsq(a, b, rcond=1e-9)
        return x
    except np.linalg.LinAlgError:
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            return np.full(a.shape[1], np.nan)
        normal = a.T @ a
        ridge = 1e-12 * max(float(np.trace(normal)), 1e-300)
        return np.linalg.solve(normal + ridge * np.eye(a.shape[1]), a.T @ b)


def _regularized_solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Least-squares solutions of the stacked systems ``a`` (K, m, n), ``b`` (K, m): the normal
    equations with the ridge of :func:`least_squares`'s fallback, then one refinement step on the
    residual (which removes the ridge's bias in the range of ``a``)."""
    at = np.swapaxes(a, 1, 2)
    normal = at @ a
    ridge = 1e-12 * np.maximum(np.trace(normal, axis1=1, axis2=2), 1e-300)
    normal = normal + ridge[:, None, None] * np.eye(a.shape[2])
    x = np.linalg.solve(normal, (at @ b[..., None]))
    residual = b[..., None] - a @ x
    x = x + np.linalg.solve(normal, at @ residual)
    return x[..., 0]


class Statics:
    def __init__(self, kin: Kinematics) -> None:
        self.kin = kin
        nv = kin.model.nv
        legs = kin.leg_dofs
        self._b = np.eye(nv)[kin.motor_dofs][:, legs].T        # (legs, n_motor)
        self._s = np.eye(nv)[kin.spring_dofs][:, legs].T       # (legs, n_spring)

    def system(self, qpos: np.ndarray, forces: np.ndarray, contact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The equilibrium's matrix (legs, unknowns) and right-hand side (legs,) at one knot (the
        module docstring's equation; unknowns: motor torques, spring torques, constraint forces)."""
        kin = self.kin
        kin.forward(qpos)
        _, j_eq = kin.equality_rows()
        legs = kin.leg_dofs
        rhs = np.zeros(kin.model.nv)
        for f in np.flatnonzero(contact):
            rhs -= kin.site_jacobian(kin.foot_sites[f]).T @ forces[f]
        return np.hstack([self._b, self._s, j_eq[:, legs].T]), rhs[legs]

    def torques(self, qpos: np.ndarray, forces: np.ndarray, contact: np.ndarray) -> tuple[np.ndarray, float]:
        """Motor joint torques (n_motor,) and the equilibrium residual (N m) at one knot."""
        a, b = self.system(qpos, forces, contact)
        x = least_squares(a, b)
        residual = float(np.max(np.abs(a @ x - b))) if b.size else 0.0
        return x[:self._b.shape[1]], residual

    def motor_torques(self, qpos: np.ndarray, forces: np.ndarray, contact: np.ndarray) -> np.ndarray:
        """Motor joint torques (K, n_motor) at K knots (``qpos`` (K, nq), ``forces`` (K, 2, 3),
        ``contact`` (K, 2)): :meth:`torques` over the knots, solved for all knots at once by the
        ridge-regularized normal equations plus one step of iterative refinement (batched
        ``np.linalg.solve``; the ridge only fixes the null space, which holds no motor component),
        ~3x faster than an SVD per knot. The motor torques equal :func:`least_squares`'s to
        rounding (at most 1e-11 N m over the stance knots of a 0.1-3.5 m/s library, measured; 1e-9 on
        a run's and a spin jump's knots in tests/test_fullbody.py); a
        batch with a non-finite or singular system is solved knot by knot."""
        k_count = len(qpos)
        n_motor = self._b.shape[1]
        if k_count == 0:
            return np.zeros((0, n_motor))
        systems = [self.system(qpos[k], forces[k], contact[k]) for k in range(k_count)]
        a, b = np.stack([s[0] for s in systems]), np.stack([s[1] for s in systems])
        try:
            if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
                raise np.linalg.LinAlgError("non-finite statics")
            x = _regularized_solve(a, b)
        except np.linalg.LinAlgError:
            x = np.stack([least_squares(a[k], b[k]) for k in range(k_count)])
        return x[:, :n_motor]

    def torque_ratios(self, qpos: np.ndarray, forces: np.ndarray, contact: np.ndarray) -> np.ndarray:
        """(n_motor,) |tau_j| / (gear_j x ctrl limit_j)."""
        if not (np.all(np.isfinite(qpos)) and np.all(np.isfinite(forces))):
            return np.full(self.kin.torque_limit.shape, np.inf)
        tau, _ = self.torques(qpos, forces, contact)
        return np.abs(tau) / self.kin.torque_limit
