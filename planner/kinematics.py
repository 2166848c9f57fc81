"""Forward kinematics of a :class:`~planner.chain.KinematicChain`: batched numpy and CasADi.

The chain is ``T_base_tool(q) = A0 Rz(q0) A1 Rz(q1) ... A4 Rz(q4) A5``. The numpy version
works on the rotation's columns (a turn about z mixes only the first two), so a joint costs
two scaled sums and one (3 x 3) product per configuration, done for a whole batch at once.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .chain import KinematicChain

__all__ = ["fk", "fk_position_axis", "joint_frames", "fk_casadi"]

_CHUNK = 1 << 15  # configurations per block: keeps the working set in cache


def _as_batch(q: np.ndarray) -> tuple[np.ndarray, bool]:
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q2 = q.reshape(1, -1) if single else q
    if q2.ndim != 2 or q2.shape[1] != 5:
        raise ValueError(f"joint angles must have shape (5,) or (N, 5), got {q.shape}")
    return q2, single


def _chain_block(
    A: np.ndarray, q: np.ndarray, frames: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (n, 3, 3) and position (n, 3) of the tool for one block of configurations."""
    n = q.shape[0]
    c, s = np.cos(q), np.sin(q)
    R = np.broadcast_to(A[0, :3, :3], (n, 3, 3))
    p = np.broadcast_to(A[0, :3, 3], (n, 3))
    for i in range(5):
        ci, si = c[:, i, None], s[:, i, None]
        col0, col1 = R[:, :, 0], R[:, :, 1]
        Rq = np.empty((n, 3, 3))
        Rq[:, :, 0] = ci * col0 + si * col1
        Rq[:, :, 1] = ci * col1 - si * col0
        Rq[:, :, 2] = R[:, :, 2]
        if frames is not None:
            frames[:, i, :3, :3] = Rq
            frames[:, i, :3, 3] = p
        # (n, 3, 3) @ (3, 3) as one (3n, 3) @ (3, 3) product; likewise for the offset.
        R = (Rq.reshape(-1, 3) @ A[i + 1, :3, :3]).reshape(n, 3, 3)
        p = p + (Rq.reshape(-1, 3) @ A[i + 1, :3, 3]).reshape(n, 3)
    return R, p


def fk(chain: KinematicChain, q: np.ndarray) -> np.ndarray:
    """Tool poses for a batch of joint configurations.

    Args:
        chain: the arm's kinematic chain.
        q: (N, 5) or (5,) joint angles [rad], LeRobot motor order.

    Returns:
        (N, 4, 4) or (4, 4) homogeneous transforms ``T_base_tool``.
    """
    q2, single = _as_batch(q)
    N = q2.shape[0]
    T = np.zeros((N, 4, 4))
    T[:, 3, 3] = 1.0
    for start in range(0, N, _CHUNK):
        sl = slice(start, start + _CHUNK)
        R, p = _chain_block(chain.A, q2[sl], None)
        T[sl, :3, :3] = R
        T[sl, :3, 3] = p
    return T[0] if single else T


def fk_position_axis(chain: KinematicChain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tool-point positions (N, 3) [m] and approach axes (N, 3) (tool z) in the base frame."""
    q2, single = _as_batch(q)
    N = q2.shape[0]
    pos = np.empty((N, 3))
    axis = np.empty((N, 3))
    for start in range(0, N, _CHUNK):
        sl = slice(start, start + _CHUNK)
        R, p = _chain_block(chain.A, q2[sl], None)
        pos[sl] = p
        axis[sl] = R[:, :, 2]
    return (pos[0], axis[0]) if single else (pos, axis)


def joint_frames(chain: KinematicChain, q: np.ndarray) -> np.ndarray:
    """Frames of the five joints and the tool for a batch of configurations.

    Returns:
        (N, 6, 4, 4) or (6, 4, 4): ``[:, i]`` for i < 5 is the frame of joint i after its
        rotation (z is the joint axis, the origin lies on it), ``[:, 5]`` the tool frame,
        all in the base frame.
    """
    q2, single = _as_batch(q)
    N = q2.shape[0]
    F = np.zeros((N, 6, 4, 4))
    F[:, :, 3, 3] = 1.0
    for start in range(0, N, _CHUNK):
        sl = slice(start, start + _CHUNK)
        block = F[sl]
        R, p = _chain_block(chain.A, q2[sl], block)
        block[:, 5, :3, :3] = R
        block[:, 5, :3, 3] = p
    return F[0] if single else F


def fk_casadi(chain: KinematicChain, name: str = "fk") -> ca.Function:
    """The same chain as a CasADi function ``q (5,) -> T_base_tool (4, 4)`` over SX."""
    q = ca.SX.sym("q", 5)
    T = ca.SX(chain.A[0])
    for i in range(5):
        c, s = ca.cos(q[i]), ca.sin(q[i])
        Rz = ca.SX.eye(4)
        Rz[0, 0], Rz[0, 1], Rz[1, 0], Rz[1, 1] = c, -s, s, c
        T = T @ Rz @ ca.SX(chain.A[i + 1])
    return ca.Function(name, [q], [T], ["q"], ["T_base_tool"])
