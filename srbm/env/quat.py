"""Vectorised quaternion helpers, scalar first (w, x, y, z), on arrays of shape (..., 4)."""

from __future__ import annotations

import numpy as np


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conj(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def _parts(q: np.ndarray):
    q = np.asarray(q, float)
    return q[..., 0], q[..., 1], q[..., 2], q[..., 3]


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (body -> world)."""
    w, x, y, z = _parts(q)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """d(a, b): the angle (rad, in [0, pi]) of the rotation between two orientations."""
    dot = np.abs(np.sum(np.asarray(a, float) * np.asarray(b, float), axis=-1))
    na = np.linalg.norm(a, axis=-1)
    nb = np.linalg.norm(b, axis=-1)
    return 2.0 * np.arccos(np.clip(dot / (na * nb), 0.0, 1.0))


def yaw(q: np.ndarray) -> np.ndarray:
    w, x, y, z = _parts(q)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def from_yaw(psi: np.ndarray) -> np.ndarray:
    psi = np.asarray(psi, float)
    zero = np.zeros_like(psi)
    return np.stack([np.cos(psi / 2), zero, zero, np.sin(psi / 2)], axis=-1)


def from_rotvec(r: np.ndarray) -> np.ndarray:
    r = np.asarray(r, float)
    theta = np.linalg.norm(r, axis=-1, keepdims=True)
    half = 0.5 * theta
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = np.where(theta > 1e-12, r / np.where(theta > 1e-12, theta, 1.0), 0.0)
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def canonical(q: np.ndarray) -> np.ndarray:
    """The same orientations with w >= 0 (q and -q are one rotation)."""
    q = np.asarray(q, float)
    return np.where(q[..., :1] < 0, -q, q)
