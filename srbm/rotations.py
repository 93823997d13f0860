"""Rotations in NumPy: unit quaternions scalar first (w, x, y, z), body -> world.

The one numeric rotation module of the package. Every function takes arrays of shape (..., 4)
(or (..., 3) rotation vectors, (..., 3, 3) matrices) and broadcasts; a single quaternion is the
``(4,)`` case. The CasADi-symbolic counterparts the NLP is built from live in
:mod:`srbm.to.quaternion` (same formulas, symbolic expressions), so the independent re-check
(:mod:`srbm.to.verify`) and the simulators never share code with the transcription.
"""

from __future__ import annotations

import numpy as np


def _parts(q):
    q = np.asarray(q, float)
    return q[..., 0], q[..., 1], q[..., 2], q[..., 3]


def mul(a, b) -> np.ndarray:
    """Hamilton product a ⊗ b (apply b, then a)."""
    aw, ax, ay, az = _parts(a)
    bw, bx, by, bz = _parts(b)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conj(q) -> np.ndarray:
    """Conjugate: the inverse rotation of a unit quaternion."""
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def to_matrix(q) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (body -> world)."""
    w, x, y, z = _parts(q)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def from_matrix(r) -> np.ndarray:
    """The unit quaternion (w >= 0) of rotation matrices (..., 3, 3) (Shepperd's method)."""
    r = np.asarray(r, float)
    shape = r.shape[:-2]
    m = r.reshape(-1, 3, 3)
    out = np.empty((m.shape[0], 4))
    for i, R in enumerate(m):
        trace = R[0, 0] + R[1, 1] + R[2, 2]
        diag = (trace, R[0, 0], R[1, 1], R[2, 2])
        k = int(np.argmax(diag))
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + trace)
            q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
        elif k == 1:
            s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
            q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
        elif k == 2:
            s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
            q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
            q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
        out[i] = q
    return canonical(out / np.linalg.norm(out, axis=-1, keepdims=True)).reshape(shape + (4,))


def angle(a, b) -> np.ndarray:
    """d(a, b): the angle (rad, in [0, pi]) of the rotation between two orientations."""
    dot = np.abs(np.sum(np.asarray(a, float) * np.asarray(b, float), axis=-1))
    na = np.linalg.norm(a, axis=-1)
    nb = np.linalg.norm(b, axis=-1)
    return 2.0 * np.arccos(np.clip(dot / (na * nb), 0.0, 1.0))


def misalignment(q, q_ref) -> np.ndarray:
    """1 - (q · q_ref)^2 = sin^2(d / 2): zero when aligned, sign-free (the NLP's measure)."""
    d = np.sum(np.asarray(q, float) * np.asarray(q_ref, float), axis=-1)
    return 1.0 - d * d


def yaw(q) -> np.ndarray:
    """Heading: the angle of the body x axis projected on the ground plane, rad."""
    w, x, y, z = _parts(q)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def from_yaw(psi) -> np.ndarray:
    """The rotation by ``psi`` rad about the world z axis."""
    psi = np.asarray(psi, float)
    zero = np.zeros_like(psi)
    return np.stack([np.cos(psi / 2), zero, zero, np.sin(psi / 2)], axis=-1)


def yaw_matrix(psi) -> np.ndarray:
    """3x3 rotation matrices about the world z axis."""
    psi = np.asarray(psi, float)
    c, s, zero, one = np.cos(psi), np.sin(psi), np.zeros_like(psi), np.ones_like(psi)
    return np.stack([np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1),
                     np.stack([zero, zero, one], -1)], -2)


def planar(psi) -> np.ndarray:
    """2x2 rotation matrices of the ground plane (a heading's frame to the world)."""
    return yaw_matrix(psi)[..., :2, :2]


def wrap_angle(a):
    """Angles ``a`` (rad) wrapped to [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def rotate_z(v, psi) -> np.ndarray:
    """Vectors ``v`` (..., 3) turned by ``psi`` (rad, broadcast against ``v[..., 0]``) about the
    world z axis."""
    v = np.asarray(v, float)
    c, s = np.cos(psi), np.sin(psi)
    x, y = v[..., 0], v[..., 1]
    return np.stack([c * x - s * y, s * x + c * y, v[..., 2]], axis=-1)


def from_rotvec(r) -> np.ndarray:
    """exp of rotation vectors (axis * angle, rad) as unit quaternions, exact and safe at zero."""
    r = np.asarray(r, float)
    theta = np.linalg.norm(r, axis=-1, keepdims=True)
    small = theta < 1e-6
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(small, 0.5 - theta * theta / 48.0, np.sin(0.5 * theta) / np.where(small, 1.0, theta))
    return np.concatenate([np.cos(0.5 * theta), scale * r], axis=-1)


def cayley(g) -> np.ndarray:
    """The unit quaternion [1, g] / sqrt(1 + |g|^2) (the NLP's attitude step with g = h ω / 4)."""
    g = np.asarray(g, float)
    one = np.ones(g.shape[:-1] + (1,))
    return np.concatenate([one, g], axis=-1) / np.sqrt(1.0 + np.sum(g * g, axis=-1, keepdims=True))


def sagittal_mirror(q) -> np.ndarray:
    """Reflection of orientations through the x-z plane (roll and yaw change sign)."""
    return np.asarray(q, float) * np.array([1.0, -1.0, 1.0, -1.0])


def canonical(q) -> np.ndarray:
    """The same orientations with w >= 0 (q and -q are one rotation)."""
    q = np.asarray(q, float)
    return np.where(q[..., :1] < 0, -q, q)


def xyzw(q) -> np.ndarray:
    """Scalar-last order (x, y, z, w), as Rerun and SciPy want it."""
    return np.asarray(q, float)[..., [1, 2, 3, 0]]


def slerp(q0, q1, s) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (..., 4) at fraction ``s`` (a scalar or
    broadcastable to the leading shape), along the shortest arc; vectorized over leading axes."""
    q0 = np.asarray(q0, float)
    q1 = np.asarray(q1, float)
    s = np.asarray(s, float)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    near = dot > 1 - 1e-10
    theta = np.arccos(np.minimum(dot, 1.0))
    sin_theta = np.where(near, 1.0, np.sin(theta))
    arc = (np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / sin_theta
    line = (1 - s) * q0 + s * q1
    line = line / np.linalg.norm(line, axis=-1, keepdims=True)
    return np.where(near, line, arc)