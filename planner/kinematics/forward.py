"""Forward kinematics of a :class:`~planner.model.chain.KinematicChain`: batched numpy and CasADi.

The chain is ``T_base_tool(q) = A0 Rz(q0) A1 Rz(q1) ... A4 Rz(q4) A5``. The numpy version
works on the rotation's columns (a turn about z mixes only the first two), so a joint costs
two scaled sums and one (3 x 3) product per configuration, done for a whole batch at once
(``benchmarks/fk.py`` measures it).

Each function takes the chain or the loaded :class:`~planner.model.Robot` (its ``.chain``),
as ``solve_ik`` takes the robot; a robot's name or anything else is a one-line InputError.
"""

from __future__ import annotations

from numbers import Real
from typing import TYPE_CHECKING

import numpy as np

from planner.errors import InputError, require_loaded
from planner.model import KinematicChain

if TYPE_CHECKING:
    import casadi as ca

    from planner.model import Robot

__all__ = ["fk", "fk_position_axis", "joint_frames", "fk_casadi", "joint_frames_casadi"]

# Configurations per block: the working set stays in cache, and each block's
# (4, 3) @ (3, 3n) product (m n k = 36 n = 147,456) stays below OpenBLAS's threshold for
# going multi-threaded (65,536 x 4), whose thread hand-offs cost more than the product.
_CHUNK = 1 << 12


_ONE_TURN = 2.0 * np.pi + 0.1
"""[rad] No joint of these arms turns further from zero: larger angles are degrees."""


def _as_chain(chain: KinematicChain | Robot) -> KinematicChain:
    """The kinematic chain of ``chain``: a :class:`KinematicChain` as it is, a loaded
    :class:`~planner.model.Robot` its ``.chain`` (``solve_ik`` takes the robot, so
    ``fk(robot, q)`` is the natural call); a one-line InputError for anything else (a
    robot's name or path: ``load_robot`` it first)."""
    inner = getattr(chain, "chain", None)  # a Robot (read by duck type: no import cycle)
    if isinstance(inner, KinematicChain):
        return inner
    return require_loaded(
        chain, KinematicChain, "load_robot", what="chain", expected="a Robot or its KinematicChain"
    )


_NUMERIC_KINDS = "iuf"
"""numpy dtype kinds read as angles: integers and floats (strings, None, booleans and
complex numbers are refused, not converted: ``np.asarray(["0"] * 5, float)`` parses)."""


def _refuse_non_numbers(q) -> None:
    """A one-line InputError where ``q`` holds anything but real numbers (integers or
    floats): strings, None, booleans, complex numbers; ragged nesting is left to the
    conversion that follows."""
    try:
        a = np.asarray(q)
    except (TypeError, ValueError):  # ragged nesting: the caller's message
        return
    kind = a.dtype.kind
    if kind in _NUMERIC_KINDS:
        return
    flat = a.reshape(-1)
    if kind == "O":  # Python objects: every one a real number (not a bool)?
        bad = [v for v in flat if isinstance(v, bool) or not isinstance(v, Real)]
        if not bad:
            return
        shown = bad[0]
    elif flat.size:
        shown = flat[0].item() if kind != "U" and kind != "S" else str(flat[0])
    else:
        return  # an empty array of another dtype: the shape check speaks
    got = "None" if shown is None else f"the {type(shown).__name__} {str(shown)[:40]!r}"
    raise InputError(f"joint angles must be numbers, (5,) or (N, 5) [rad], got {got}")


def _as_batch(q: np.ndarray, finite: bool = False) -> tuple[np.ndarray, bool]:
    """q as (N, 5) floats and whether it was one configuration; a one-line InputError for
    values that are not real numbers (strings, None, booleans: ``["0"] * 5`` would parse)
    or another shape (and, with ``finite``, for values that are not finite numbers: the
    batched kernels below carry NaN rows through as NaN), a UnitsWarning for angles
    beyond a turn (LeRobot's degrees read as radians: 90 deg made a plausible pose)."""
    if not (isinstance(q, np.ndarray) and q.dtype.kind in _NUMERIC_KINDS):
        _refuse_non_numbers(q)
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise InputError("joint angles must be numbers, (5,) or (N, 5) [rad]") from None
    single = q.ndim == 1
    q2 = q.reshape(1, -1) if single else q
    if q2.ndim != 2 or q2.shape[1] != 5:
        raise InputError(f"joint angles must have shape (5,) or (N, 5), got {q.shape}")
    if q2.size:
        if finite and not np.isfinite(q2).all():
            raise InputError("joint angles must be finite numbers [rad]")
        top = float(np.fmax.reduce(np.abs(q2), axis=None))  # NaN rows left out
        if top > _ONE_TURN:
            import warnings

            from planner.model.mixups import UnitsWarning

            warnings.warn(
                UnitsWarning(
                    f"joint angles up to {top:g} rad are more than a turn: are these degrees? "
                    "(forward kinematics reads radians; np.radians converts)"
                ),
                stacklevel=3,
            )
    return q2, single


def _chain_block(
    A: np.ndarray, q: np.ndarray, frames: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (n, 3, 3) and position (n, 3) of the tool for one block of configurations.

    The block is held column-major: ``M[k]`` is column k of the rotation of every
    configuration, one contiguous (3, n) array. A turn about z mixes columns 0 and 1
    (``c col0 + s col1``, ``c col1 - s col0``); the fixed segment after it is then one
    (4, 3) @ (3, 3n) product that gives the three new columns and the position increment
    together (``col'_j = sum_k A[k, j] col_k``, ``dp = sum_k a[k] col_k``). Buffers are
    reused, so a joint costs six in-place vector operations and one BLAS call.

    Returns views into the block's buffers (callers copy them out).
    """
    n = q.shape[0]
    qT = np.ascontiguousarray(q.T)
    c, s = np.cos(qT), np.sin(qT)
    Y = np.empty((4, 3, n))  # the product's output: three columns and the increment
    M = Y[:3]
    M[:] = A[0, :3, :3].T[:, :, None]
    p = np.empty((3, n))
    p[:] = A[0, :3, 3, None]
    Rq = np.empty((3, 3, n))  # columns of R Rz(q_i)
    tmp = np.empty((3, n))
    G = np.empty((4, 3))
    for i in range(5):
        ci, si = c[i], s[i]
        np.multiply(M[0], ci, out=Rq[0])
        np.multiply(M[1], si, out=tmp)
        Rq[0] += tmp
        np.multiply(M[1], ci, out=Rq[1])
        np.multiply(M[0], si, out=tmp)
        Rq[1] -= tmp
        Rq[2] = M[2]
        if frames is not None:
            frames[:, i, :3, :3] = Rq.transpose(2, 1, 0)
            frames[:, i, :3, 3] = p.T
        G[:3] = A[i + 1, :3, :3].T
        G[3] = A[i + 1, :3, 3]
        np.matmul(G, Rq.reshape(3, 3 * n), out=Y.reshape(4, 3 * n))
        p += Y[3]
    return M.transpose(2, 1, 0), p.T


def fk(chain: KinematicChain | Robot, q: np.ndarray) -> np.ndarray:
    """Tool poses for a batch of joint configurations.

    Args:
        chain: the arm's kinematic chain, or the loaded robot (its ``.chain``).
        q: (N, 5) or (5,) joint angles [rad], LeRobot motor order: real numbers (a
            string or None is an InputError, not parsed).

    Returns:
        (N, 4, 4) or (4, 4) homogeneous transforms ``T_base_tool``.

    Raises:
        InputError: ``chain`` is neither a Robot nor a KinematicChain (a robot's name:
            ``load_robot`` it first), or ``q`` is not finite numbers of that shape.
    """
    chain = _as_chain(chain)
    q2, single = _as_batch(q, finite=True)
    N = q2.shape[0]
    T = np.empty((N, 4, 4))  # each block's pages are written once, while in cache
    for start in range(0, N, _CHUNK):
        sl = slice(start, start + _CHUNK)
        R, p = _chain_block(chain.A, q2[sl], None)
        block = T[sl]
        block[:, :3, :3] = R
        block[:, :3, 3] = p
        block[:, 3, :3] = 0.0
        block[:, 3, 3] = 1.0
    return T[0] if single else T


def fk_position_axis(chain: KinematicChain | Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tool-point positions (N, 3) [m] and approach axes (N, 3) (tool z) in the base frame;
    ``chain`` and ``q`` as for :func:`fk` (NaN rows give NaN rows)."""
    chain = _as_chain(chain)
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


def joint_frames(chain: KinematicChain | Robot, q: np.ndarray) -> np.ndarray:
    """Frames of the five joints and the tool for a batch of configurations; ``chain`` and
    ``q`` as for :func:`fk` (NaN rows give NaN rows).

    Returns:
        (N, 6, 4, 4) or (6, 4, 4): ``[:, i]`` for i < 5 is the frame of joint i after its
        rotation (z is the joint axis, the origin lies on it), ``[:, 5]`` the tool frame,
        all in the base frame.
    """
    chain = _as_chain(chain)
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


def fk_casadi(chain: KinematicChain | Robot, name: str = "fk") -> ca.Function:
    """The same chain as a CasADi function ``q (5,) -> T_base_tool (4, 4)`` over SX;
    ``chain`` as for :func:`fk`."""
    import casadi as ca  # CasADi only where its expressions are built

    chain = _as_chain(chain)

    q = ca.SX.sym("q", 5)
    T = ca.SX(chain.A[0])
    for i in range(5):
        c, s = ca.cos(q[i]), ca.sin(q[i])
        Rz = ca.SX.eye(4)
        Rz[0, 0], Rz[0, 1], Rz[1, 0], Rz[1, 1] = c, -s, s, c
        T = T @ Rz @ ca.SX(chain.A[i + 1])
    return ca.Function(name, [q], [T], ["q"], ["T_base_tool"])


def joint_frames_casadi(chain: KinematicChain | Robot, q: ca.SX) -> list[ca.SX]:
    """The frames of :func:`joint_frames` as CasADi expressions of ``q`` (5,): six (4, 4)
    SX matrices, the five joint frames after their rotations and the tool frame, in the
    base frame (the same product as :func:`fk_casadi`; ``chain`` as for :func:`fk`)."""
    import casadi as ca  # CasADi only where its expressions are built

    chain = _as_chain(chain)

    T = ca.SX(chain.A[0])
    frames = []
    for i in range(5):
        c, s = ca.cos(q[i]), ca.sin(q[i])
        Rz = ca.SX.eye(4)
        Rz[0, 0], Rz[0, 1], Rz[1, 0], Rz[1, 1] = c, -s, s, c
        T = T @ Rz
        frames.append(T)
        T = T @ ca.SX(chain.A[i + 1])
    frames.append(T)
    return frames
