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


class Statics:
    def __init__(self, kin: Kinematics) -> None:
        self.kin = kin
        nv = kin.model.nv
        legs = kin.leg_dofs
        self._b = np.eye(nv)[kin.motor_dofs][:, legs].T        # (legs, n_motor)
        self._s = np.eye(nv)[kin.spring_dofs][:, legs].T       # (legs, n_spring)

    def torques(self, qpos: np.ndarray, forces: np.ndarray, contact: np.ndarray) -> tuple[np.ndarray, float]:
        """Motor joint torques (n_motor,) and the equilibrium residual (N m) at one knot."""
        kin = self.kin
        kin.forward(qpos)
        _, j_eq = kin.equality_rows()
        legs = kin.leg_dofs
        rhs = np.zeros(kin.model.nv)
        for f in np.flatnonzero(contact):
            rhs -= kin.site_jacobian(kin.foot_sites[f]).T @ forces[f]
        a = np.hstack([self._b, self._s, j_eq[:, legs].T])
        x = least_squares(a, rhs[legs])
        residual = float(np.max(np.abs(a @ x - rhs[legs]))) if legs.size else 0.0
        return x[:self._b.shape[1]], residual

    def torque_ratios(self, qpos: np.ndarray, forces: np.ndarray, contact: np.ndarray) -> np.ndarray:
        """(n_motor,) |tau_j| / (gear_j x ctrl limit_j)."""
        if not (np.all(np.isfinite(qpos)) and np.all(np.isfinite(forces))):
            return np.full(self.kin.torque_limit.shape, np.inf)
        tau, _ = self.torques(qpos, forces, contact)
        return np.abs(tau) / self.kin.torque_limit
