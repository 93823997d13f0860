"""A leg's motor torques as a smooth function of where its foot is: the fitted moment arms.

Quasi-statically (massless legs, as in :mod:`srbm.fullbody.statics`) the motor torques that hold
a foot force F are linear in F, ``tau = G(r) F``, with ``G`` (motors x 3) fixed by the leg's
configuration, and so -- through the inverse kinematics -- by the body-frame vector ``r`` from
the hip to the foot. :class:`LegTorqueFit` holds ``G`` as polynomials in the leg's spherical
coordinates (length, fore-aft angle, sideways angle), fitted to the exact statics of the robot
model by :mod:`srbm.fullbody.leg_torque_fit` and stored with the robot's config
(``conf/robot/leg_torque/<robot>.yaml``). The TO term ``motor_torque`` bounds ``|G(r) F|`` per
motor; this module only evaluates the fit, on NumPy arrays or CasADi expressions alike.

The fit describes the left leg; the right leg is its mirror image (``side`` = -1 flips ``r_y``
and ``F_y``; the torques' signs flip with it, their magnitudes do not).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

COORDINATES = ("length", "pitch", "roll")   # |r| (m), atan2(r_x, -r_z), atan2(s r_y, -r_z) (rad)


def monomial_powers(degree: int) -> list[tuple[int, int, int]]:
    """Exponent triples of every monomial of total degree <= ``degree`` in three variables."""
    return [p for p in itertools.product(range(degree + 1), repeat=3) if sum(p) <= degree]


def leg_coordinates(r, side: float, *, atan2=np.arctan2, sqrt=np.sqrt):
    """(length, pitch, roll) of a hip-to-foot vector ``r`` (body frame) of the leg on ``side``."""
    depth = -r[2]
    return (sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), atan2(r[0], depth), atan2(side * r[1], depth))


@dataclass
class LegTorqueFit:
    """The stored fit (the YAML's keys; :mod:`srbm.fullbody.leg_torque_fit` writes them)."""

    hip: list[float]                 # left hip-roll joint from the CoM, body frame (as leg_workspace.hip)
    motors: list[str]                # the leg's motors, left leg names
    limit_nm: list[float]            # their joint-torque limits (gear x ctrlrange)
    degree: int
    centre: list[float]              # of the coordinates, subtracted before scaling
    scale: list[float]
    coefficients: list               # [motor][force axis x, y, z][monomial], N m per N
    domain: dict = field(default_factory=dict)     # {coordinate: [lo, hi]} of the samples it was fitted on
    accuracy: dict = field(default_factory=dict)   # held-out errors, written by the generator
    source: dict = field(default_factory=dict)     # model file, sample counts

    def __post_init__(self) -> None:
        n_terms = len(monomial_powers(self.degree))
        shape = np.shape(self.coefficients)
        if shape != (len(self.motors), 3, n_terms):
            raise ValueError(f"leg torque fit: coefficients have shape {shape}, expected "
                             f"({len(self.motors)}, 3, {n_terms}) for {len(self.motors)} motors, degree {self.degree}")
        if len(self.limit_nm) != len(self.motors) or not all(v > 0 for v in self.limit_nm):
            raise ValueError("leg torque fit: limit_nm needs one positive torque per motor")
        if len(self.centre) != 3 or len(self.scale) != 3 or not all(s > 0 for s in self.scale):
            raise ValueError("leg torque fit: centre and scale need three numbers (scale > 0)")

    @classmethod
    def from_config(cls, cfg) -> "LegTorqueFit":
        keys = {f for f in cls.__dataclass_fields__}
        data = {k: v for k, v in dict(cfg).items() if k in keys}
        missing = [k for k in ("hip", "motors", "limit_nm", "degree", "centre", "scale", "coefficients") if k not in data]
        if missing:
            raise ValueError(f"leg torque fit: missing {', '.join(missing)}")
        return cls(**data)

    def features(self, coords) -> list:
        """The monomials of the scaled coordinates (NumPy arrays or CasADi expressions)."""
        u = [(c - m) / s for c, m, s in zip(coords, self.centre, self.scale)]
        powers = [[ui ** 0 * 1.0] for ui in u]   # u^0 = 1 of the right type and shape
        for ui, row in zip(u, powers):
            for _ in range(self.degree):
                row.append(row[-1] * ui)
        return [powers[0][a] * powers[1][b] * powers[2][c] for a, b, c in monomial_powers(self.degree)]

    def moment_arms(self, r, side: float, **ops) -> list[list]:
        """``G`` as nested lists [motor][axis] of the left-frame moment arms at ``r`` (mirrored
        for ``side`` = -1); ``ops``: ``atan2``/``sqrt`` of the array library in use."""
        feats = self.features(leg_coordinates(r, side, **ops))
        return [[sum(c * f for c, f in zip(row, feats)) for row in motor] for motor in self.coefficients]

    def torques(self, r, force, side: float, **ops) -> list:
        """Each motor's torque (N m; the mirrored leg's sign convention) holding body-frame foot
        force ``force`` with the foot at hip-to-foot ``r``."""
        g = self.moment_arms(r, side, **ops)
        f = (force[0], side * force[1], force[2])
        return [gm[0] * f[0] + gm[1] * f[1] + gm[2] * f[2] for gm in g]

    def ratios(self, r, force, side: float) -> np.ndarray:
        """|tau| / limit per motor (NumPy)."""
        return np.abs(np.array(self.torques(np.asarray(r, float), np.asarray(force, float), side), float)) / \
            np.asarray(self.limit_nm)
