"""Small motion helpers of the planner: minimum-jerk time law, joint-space segments,
rotations between axes."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["angle", "cross", "min_jerk", "rotation_onto", "segment"]


def min_jerk(s: float) -> float:
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def segment(q0: np.ndarray, q1: np.ndarray, m: int) -> np.ndarray:
    """(m, 5) the points 1/m, ..., (m - 1)/m of the straight segment q0 -> q1, then q1."""
    if m == 1:
        return q1[None]
    out = q0[None, :] + (np.arange(1, m + 1)[:, None] / m) * (q1 - q0)[None, :]
    out[-1] = q1
    return out


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # np.cross costs ~10 us on 3-vectors; this is called a few times per mink step.
    return np.array(
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    )


def rotation_onto(z: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) that turns unit z onto unit a (Rodrigues)."""
    axis = cross(z, a)
    s = math.sqrt(float(axis @ axis))
    c = max(-1.0, min(1.0, float(z @ a)))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # Opposite: turn by pi about any axis perpendicular to z.
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        axis = cross(z, helper)
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    k = axis / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def angle(u: np.ndarray, v: np.ndarray) -> float:
    w = cross(u, v)
    return math.atan2(math.sqrt(float(w @ w)), float(u @ v))
