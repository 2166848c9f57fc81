"""Closed-form structure of the pan + planar three-link + roll arm.

The chain is ``T_base_tool = A0 Rz(q0) A1 Rz(q1) A2 Rz(q2) A3 Rz(q3) A4 Rz(q4) A5``. Call J1
the shoulder_lift frame before its rotation, ``T_base_J1(q0) = A0 Rz(q0) A1``. The three
flex axes are parallel (the z axis of J1, up to sign), so in J1 coordinates

    R_J1_J4 = Rz(beta) M,          beta = q1 + s2 q2 + s3 q3
    tool point  p1 = W + Rz(beta) g(q4),   W = Rz(q1) u + Rz(q1 + s2 q2) v
    tool axis   a1 = Rz(beta) h(q4)

with constant vectors u (lift to elbow), v (elbow to wrist_flex), the constant rotation M,
``g(q4) = w + M Rz(q4) t5`` (wrist_flex to tool point) and ``h(q4) = M Rz(q4) b5`` (the tool
axis). A turn about z keeps z components, so the lateral (z) parts give two scalar equations
that involve only the pan and roll angles:

    lateral position:  p1_z(q0) - (u_z + v_z) = g_z(q4)      (sinusoids in q0 and in q4)
    lateral axis:      a1_z(q0) = h_z(q4)

The in-plane parts then give beta in closed form and (q1, q2) from a two-link solve (elbow up
and down), and q3 from beta. Nothing here assumes the roll axis or the tool axis lies
exactly in the arm plane, or that the tool point lies on the roll axis: the tool point's
7.9 mm offset from the roll axis on the SO-101, which lets wrist_roll shift the tool point
out of the arm plane, is in g(q4) exactly (and an arm whose tool point lies on the roll
axis, where it is zero, is solved too). The one assumption is the topology itself: the
three flex axes parallel to each other (checked when the structure is built).

The lateral equations have one implementation, compiled: :func:`planner.analytic.kernels.
lateral_terms` (their coefficients), ``lateral_solve`` (pan and roll), ``pan_pieces``
(the pan intervals that reach a point laterally) and ``roll_for_lateral`` (the roll that
gives a lateral offset); :func:`pan_intervals` and :func:`roll_roots` here are their
numpy faces.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.errors import TopologyError
from planner.model import KinematicChain, Robot

__all__ = [
    "PlanarArm",
    "planar_arm",
    "pan_intervals",
    "rot_z",
    "roll_roots",
    "solve_planar",
    "analytic_ik",
    "analytic_ik_many",
]

TWO_PI = 2.0 * math.pi
_PARALLEL_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class PlanarArm:
    """The constants of the decomposition above, read off a kinematic chain.

    Vectors are in J1 coordinates unless named otherwise; ``lower``/``upper`` are the joint
    limits [rad].
    """

    A0: np.ndarray  # (4, 4) pan joint frame in the base frame
    A1: np.ndarray  # (4, 4) J1 in the rotating pan frame
    A1inv: np.ndarray
    u: np.ndarray  # (3,) lift -> elbow
    v: np.ndarray  # (3,) elbow -> wrist_flex
    w: np.ndarray  # (3,) wrist_flex -> roll frame origin
    M: np.ndarray  # (3, 3) R_J1_J4 at beta = 0
    t5: np.ndarray  # (3,) tool point in the roll frame (before the roll rotation)
    b5: np.ndarray  # (3,) tool axis in the roll frame (before the roll rotation)
    s2: float
    s3: float
    lower: np.ndarray
    upper: np.ndarray

    @cached_property
    def packed(self) -> np.ndarray:
        """The constants as one flat array for the compiled kernels."""
        from planner.analytic.kernels import pack_arm

        return pack_arm(self)

    @cached_property
    def _planar_constants(self) -> tuple[float, ...]:
        """(lu^2 + lv^2, 1 / (2 lu lv), angle(v) - angle(u), ux, uy, vx, vy) of the
        two-link part."""
        ux, uy, vx, vy = (float(x) for x in (self.u[0], self.u[1], self.v[0], self.v[1]))
        lu, lv = math.hypot(ux, uy), math.hypot(vx, vy)
        return (
            lu * lu + lv * lv,
            1.0 / (2 * lu * lv),
            math.atan2(vy, vx) - math.atan2(uy, ux),
            ux,
            uy,
            vx,
            vy,
        )

    @cached_property
    def flex_corners(self) -> np.ndarray:
        """(8, 7, 3) the arm with shoulder_lift, elbow_flex and wrist_flex each at a limit
        (the eight corners of their box), for :func:`planner.analytic.kernels.
        flex_corners_many`: per corner, the tool point ``K + Pc cos q4 + Ps sin q4`` in the
        pan frame after the pan's rotation (rows 0-2), the tool axis ``Ak + Ac cos q4 + As
        sin q4`` in J1 coordinates (rows 3-5), then the three joint angles (row 6).

        There the flex joints cannot move, so the tool points the arm reaches form a
        surface (pan and roll), which no sampling of the arm plane meets: the analysis
        solves it in closed form."""
        R1, t1 = self.A1[:3, :3], self.A1[:3, 3]
        out = np.empty((8, 7, 3))
        for k in range(8):
            c = [self.lower[1 + j] if (k >> j) & 1 == 0 else self.upper[1 + j] for j in range(3)]
            beta = c[0] + self.s2 * c[1] + self.s3 * c[2]
            W = rot_z(c[0]) @ self.u + rot_z(c[0] + self.s2 * c[1]) @ self.v
            N1 = rot_z(beta) @ self.M  # the roll frame at roll 0, J1 coordinates
            out[k, 0:3] = _rz_terms(R1 @ N1, self.t5)
            out[k, 0] = R1 @ (W + rot_z(beta) @ self.w) + t1 + out[k, 0]
            out[k, 3:6] = _rz_terms(N1, self.b5)
            out[k, 6] = c
        out.setflags(write=False)
        return out

    # g_z(q4) = K0 + Kc cos q4 + Ks sin q4 ; h_z(q4) = H0 + Hc cos q4 + Hs sin q4
    @property
    def lateral_coeffs(self) -> tuple[float, float, float]:
        m, t = self.M[2], self.t5
        return (
            float(self.w[2] + m[2] * t[2]),
            float(m[0] * t[0] + m[1] * t[1]),
            float(m[1] * t[0] - m[0] * t[1]),
        )

    @property
    def axis_lateral_coeffs(self) -> tuple[float, float, float]:
        m, b = self.M[2], self.b5
        return (
            float(m[2] * b[2]),
            float(m[0] * b[0] + m[1] * b[1]),
            float(m[1] * b[0] - m[0] * b[1]),
        )

    def _M_rz(self, q4: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(n, 3) M Rz(q4) v for a constant vector v."""
        c, s = np.cos(q4), np.sin(q4)
        x = c * v[0] - s * v[1]
        y = s * v[0] + c * v[1]
        M = self.M
        return np.outer(x, M[:, 0]) + np.outer(y, M[:, 1]) + v[2] * M[:, 2]

    def g(self, q4: np.ndarray) -> np.ndarray:
        """(n, 3) wrist_flex -> tool point at beta = 0."""
        return self.w + self._M_rz(np.asarray(q4, dtype=float).reshape(-1), self.t5)

    def h(self, q4: np.ndarray) -> np.ndarray:
        """(n, 3) tool axis at beta = 0."""
        return self._M_rz(np.asarray(q4, dtype=float).reshape(-1), self.b5)

    def J1_point(self, q0: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(n, 3) base-frame point(s) p ((3,) or (n, 3)) in J1 coordinates for pan angles
        q0 (n,)."""
        x0 = (np.asarray(p, dtype=float) - self.A0[:3, 3]) @ self.A0[:3, :3]
        c, s = np.cos(q0), np.sin(q0)
        x, y = x0[..., 0], x0[..., 1]
        z = np.broadcast_to(x0[..., 2], np.shape(c))
        xr = np.stack([c * x + s * y, -s * x + c * y, z], -1)
        return xr @ self.A1inv[:3, :3].T + self.A1inv[:3, 3]

    def J1_vector(self, q0: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(n, 3) base-frame direction(s) a ((3,) or (n, 3)) in J1 coordinates."""
        x0 = np.asarray(a) @ self.A0[:3, :3]  # R0^T a
        x0 = np.broadcast_to(x0, np.shape(q0) + (3,))
        c, s = np.cos(q0), np.sin(q0)
        xr = np.stack(
            [c * x0[..., 0] + s * x0[..., 1], -s * x0[..., 0] + c * x0[..., 1], x0[..., 2]], -1
        )
        return xr @ self.A1inv[:3, :3].T


def _rz_terms(N: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3) the rows (constant, cos, sin) of ``N Rz(q4) v`` as a sinusoid in q4."""
    return np.array(
        [N[:, 2] * v[2], N[:, 0] * v[0] + N[:, 1] * v[1], -N[:, 0] * v[1] + N[:, 1] * v[0]]
    )


def rot_z(t: float) -> np.ndarray:
    """(3, 3) the rotation by t [rad] about z (every joint of the chain turns so)."""
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_ARMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def planar_arm(robot: Robot | KinematicChain) -> PlanarArm:
    """Read the decomposition's constants from a robot's chain (once per robot: the
    result is cached while the robot lives).

    Raises:
        TopologyError: the three flex axes are not parallel (to 1e-9).
    """
    if isinstance(robot, Robot):
        arm = _ARMS.get(robot)
        if arm is None:
            arm = _planar_arm(robot)
            _ARMS[robot] = arm
        return arm
    return _planar_arm(robot)


def _planar_arm(robot: Robot | KinematicChain) -> PlanarArm:
    chain = robot.chain if isinstance(robot, Robot) else robot
    A = chain.A
    A2r, A3r, A4r = A[2, :3, :3], A[3, :3, :3], A[4, :3, :3]
    z2 = A2r[:, 2]
    z3 = (A2r @ A3r)[:, 2]
    if abs(abs(z2[2]) - 1.0) > _PARALLEL_TOL or abs(abs(z3[2]) - 1.0) > _PARALLEL_TOL:
        raise TopologyError(
            "the shoulder_lift, elbow_flex and wrist_flex axes are not parallel; the "
            "analytic structure needs them parallel (see planner describe)"
        )
    lower = robot.lower if isinstance(robot, Robot) else np.full(5, -math.pi)
    upper = robot.upper if isinstance(robot, Robot) else np.full(5, math.pi)
    return PlanarArm(
        A0=A[0].copy(),
        A1=A[1].copy(),
        A1inv=np.linalg.inv(A[1]),
        u=A[2, :3, 3].copy(),
        v=A2r @ A[3, :3, 3],
        w=A2r @ A3r @ A[4, :3, 3],
        M=A2r @ A3r @ A4r,
        t5=A[5, :3, 3].copy(),
        b5=A[5, :3, 2].copy(),
        s2=float(np.sign(z2[2])),
        s3=float(np.sign(z3[2])),
        lower=np.array(lower, dtype=float),
        upper=np.array(upper, dtype=float),
    )


# ------------------------------------------------------------------------------ helpers


def wrap_into(x: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The representative of angle x (mod 2 pi) that is >= lo, and whether it is <= hi."""
    k = np.ceil((lo - x) / TWO_PI - 1e-12)
    y = x + k * TWO_PI
    return y, y <= hi + 1e-12


def pan_intervals(arm: PlanarArm, p: np.ndarray) -> list[tuple[float, float]]:
    """Pan angles (inside the pan limits) at which the tool point can reach the lateral
    position of p, i.e. ``|p1_z(q0) - u_z - v_z - K0| <= hypot(Kc, Ks)`` (the compiled
    :func:`planner.analytic.kernels.pan_pieces`, touching pieces merged). On an arm whose
    tool point lies on the roll axis the amplitude is clamped to 1e-12 m, so the pan
    angles that put p in the arm plane come back as intervals about 1e-12 rad wide."""
    from planner.analytic import kernels as K

    p = np.asarray(p, dtype=float)
    buf = np.empty((6, 2))
    n = K.pan_pieces(arm.packed, float(p[0]), float(p[1]), float(p[2]), buf)
    merged: list[tuple[float, float]] = []
    for a, b in sorted((float(a), float(b)) for a, b in buf[:n]):
        if merged and a <= merged[-1][1] + 1e-15:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return merged


def roll_roots(arm: PlanarArm, p: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two roll angles (n, 2) that put the tool point at p's lateral position for pan
    angles q0 (n,), wrapped into the roll limits, and a validity mask (n, 2) (real root
    inside the roll limits); compiled: :func:`planner.analytic.kernels.roll_roots_many`."""
    from planner.analytic import kernels as K

    p = np.asarray(p, dtype=float)
    q0 = np.ascontiguousarray(np.asarray(q0, dtype=float).reshape(-1))
    return K.roll_roots_many(arm.packed, float(p[0]), float(p[1]), float(p[2]), q0)


def solve_planar(
    arm: PlanarArm,
    p: np.ndarray,
    q0: np.ndarray,
    q4: np.ndarray,
    beta: np.ndarray,
    elbow: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (n, 5) putting the tool point on p, given pan, roll, the planar angle
    beta and the elbow branch (+1 or -1), all (n,). Returns (q, ok) where ok says the
    two-link solve is real and every joint is inside its limits."""
    n = np.shape(q0)[0]
    p1 = arm.J1_point(q0, p)
    g = arm.g(q4)
    cb, sb = np.cos(beta), np.sin(beta)
    gx = cb * g[:, 0] - sb * g[:, 1]
    gy = sb * g[:, 0] + cb * g[:, 1]
    Wx, Wy = p1[:, 0] - gx, p1[:, 1] - gy
    ux, uy, vx, vy = arm.u[0], arm.u[1], arm.v[0], arm.v[1]
    lu, lv = math.hypot(ux, uy), math.hypot(vx, vy)
    c = (Wx * Wx + Wy * Wy - lu * lu - lv * lv) / (2.0 * lu * lv)
    real = np.abs(c) <= 1.0 + 1e-12
    # u . Rz(phi) v = lu lv cos(phi + ang_v - ang_u)
    delta = math.atan2(vy, vx) - math.atan2(uy, ux)
    phi = elbow * np.arccos(np.clip(c, -1.0, 1.0)) - delta
    cp, sp = np.cos(phi), np.sin(phi)
    ex = ux + cp * vx - sp * vy
    ey = uy + sp * vx + cp * vy
    q1 = np.arctan2(Wy, Wx) - np.arctan2(ey, ex)
    q2 = arm.s2 * phi
    q3 = arm.s3 * (beta - q1 - phi)
    q = np.empty((n, 5))
    ok = real.copy()
    for i, qi in ((0, q0), (1, q1), (2, q2), (3, q3), (4, q4)):
        q[:, i], inside = wrap_into(qi, float(arm.lower[i]), float(arm.upper[i]))
        ok &= inside
    return q, ok


def _beta_for_axis(arm: PlanarArm, q0: np.ndarray, q4: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The planar angle that turns h(q4) onto the in-plane part of a (n, 3)."""
    a1 = arm.J1_vector(q0, a)
    h = arm.h(q4)
    return np.arctan2(a1[:, 1], a1[:, 0]) - np.arctan2(h[:, 1], h[:, 0])


def analytic_ik(arm: PlanarArm, p: np.ndarray, a: np.ndarray, iters: int = 8) -> np.ndarray:
    """Every configuration inside the limits that puts the tool point on p with tool axis a.

    a must lie in an achievable arm plane (to within what the wrist_roll offset allows);
    otherwise the result is empty. Solves the lateral equations for (pan, roll)
    (:func:`planner.analytic.kernels.lateral_solve`), then the planar part in closed form
    (compiled: :func:`planner.analytic.kernels.analytic_query`).

    Args:
        p: (3,) tool point [m], base frame.
        a: (3,) unit tool axis, base frame.

    Returns:
        (k, 5) joint configurations [rad], k <= 8 (pan front/back x roll x elbow), whose
        tool axes are within 1e-9 of a. For an axis along the pan axis (vertical)
        the solutions form a family over pan; members of it are returned, and their axes
        are within the arm's out-of-plane residual (about 1e-5 rad) of a.
    """
    from planner.analytic import kernels as K

    p = np.asarray(p, dtype=float)
    a = np.asarray(a, dtype=float)
    a = a / np.linalg.norm(a)
    out, count = K.analytic_many(arm.packed, p[None, :], a[None, :], iters)
    if count[0] >= 0:  # the general case: the compiled solve (planner.analytic.kernels)
        return out[0, : count[0]].copy()
    # a along the pan axis: every arm plane contains it, so the solutions form a
    # one-parameter family over the pan interval. Sample it (densely near the ends,
    # where the roll moves fastest) and return, per pan interval, roll root and elbow,
    # the feasible member nearest the interval's middle.
    t = 0.5 * (1.0 - np.cos(np.pi * np.linspace(0.0, 1.0, 33)))
    fam_q0, fam_q4, fam_key, fam_mid = [], [], [], []
    for k, (lo, hi) in enumerate(pan_intervals(arm, p)):
        q0s_k = lo + (hi - lo) * t
        roots, valid = roll_roots(arm, p, q0s_k)
        for root in (0, 1):
            sel = valid[:, root]
            fam_q0.extend(q0s_k[sel])
            fam_q4.extend(roots[sel, root])
            fam_key.extend([2 * k + root] * int(sel.sum()))
            fam_mid.extend(np.abs(q0s_k[sel] - 0.5 * (lo + hi)))
    if fam_q0:
        q0v, q4v = np.array(fam_q0), np.array(fam_q4)
        key, mid = np.array(fam_key), np.array(fam_mid)
        picked = []
        for elbow in (1.0, -1.0):
            beta = _beta_for_axis(arm, q0v, q4v, np.broadcast_to(a, (len(q0v), 3)))
            q, ok = solve_planar(arm, p, q0v, q4v, beta, np.full(len(q0v), elbow))
            for kk in np.unique(key[ok]):
                rows = np.nonzero(ok & (key == kk))[0]
                picked.append(q[rows[int(np.argmin(mid[rows]))]])
        if picked:
            return _dedupe(np.array(picked))
    return np.zeros((0, 5))


def analytic_ik_many(arm: PlanarArm, P: np.ndarray, A: np.ndarray, iters: int = 8):
    """:func:`analytic_ik` for many queries at once (compiled).

    Args:
        P: (Q, 3) tool points [m]; A: (Q, 3) tool axes (normalised here).

    Returns:
        (Q, 8, 5) configurations [rad], NaN beyond each query's solutions, and the number
        of solutions per query (Q,). Axes along the pan axis (the one-parameter family)
        are solved by :func:`analytic_ik` one at a time.
    """
    from planner.analytic import kernels as K

    P = np.ascontiguousarray(P, dtype=float)
    A = np.asarray(A, dtype=float)
    A = np.ascontiguousarray(A / np.linalg.norm(A, axis=1, keepdims=True))
    out, count = K.analytic_many(arm.packed, P, A, iters)
    for i in np.nonzero(count < 0)[0]:
        sols = analytic_ik(arm, P[i], A[i], iters)[:8]
        out[i] = np.nan
        out[i, : len(sols)] = sols
        count[i] = len(sols)
    return out, count


def _dedupe(q: np.ndarray) -> np.ndarray:
    """Drop configurations equal (1e-9 rad) to an earlier one."""
    if len(q) <= 1:
        return q
    keep = [0]
    for i in range(1, len(q)):
        if np.min(np.max(np.abs(q[keep] - q[i]), axis=1)) > 1e-9:
            keep.append(i)
    return q[keep]
