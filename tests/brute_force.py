"""Brute-force references for the IK tests, independent of the planner's kinematics code.

The forward kinematics here is a product of exponentials read from MuJoCo's own FK at the
zero pose: for each of the five arm joints its world axis and anchor (``xaxis``,
``xanchor``), and the tool frame's pose, all taken to the robot's base frame through
MuJoCo's pose of the base body. Only names come from the planner's :class:`Robot` (which
MuJoCo joints, site and body to read); no planner numbers or FK code are used.

    T_base_tool(q) = exp([w1, r1] q1) ... exp([w5, r5] q5) T_base_tool(0)

where exp([w, r] q) turns by q about the line through r along w. The tool point is
p(q), the approach axis a(q) the tool frame's z, and dp/dq_i = w_i' x (p - r_i'),
da/dq_i = w_i' x a with (w_i', r_i') joint i's line moved by joints 1..i-1.

The references are the "common practice": scipy's L-BFGS-B from many random starts inside
the joint limits on ``w_p |p - p*|^2 + w_a |a - a*|^2``, and SLSQP with p = p* as an
equality constraint for the exact-position problem.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import minimize

__all__ = [
    "PoeArm",
    "poe_arm",
    "weighted_multistart",
    "exact_multistart",
    "reach_multistart",
    "single_blas_thread",
]


_BLAS_SET: list[str] | None = None


def single_blas_thread() -> list[str]:
    """Limit the OpenBLAS libraries numpy and scipy loaded to one thread each.

    scipy's L-BFGS-B calls BLAS on vectors of five numbers; with OpenBLAS's thread pool on a
    loaded shared machine each call waits for idle threads (measured: 6.5 ms per iteration
    instead of 0.01 ms). The environment variables come too late once numpy is imported,
    so this calls OpenBLAS's own setter (what threadpoolctl does). Returns the libraries
    set.
    """
    global _BLAS_SET
    if _BLAS_SET is not None:
        return _BLAS_SET
    done: list[str] = []
    try:
        with open("/proc/self/maps") as f:
            paths = {line.split()[-1] for line in f if "openblas" in line.lower()}
    except OSError:
        return done
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in (
            "scipy_openblas_set_num_threads64_",
            "scipy_openblas_set_num_threads",
            "openblas_set_num_threads64_",
            "openblas_set_num_threads",
        ):
            setter = getattr(lib, symbol, None)
            if setter is not None:
                setter(1)
                done.append(path)
                break
    _BLAS_SET = done
    return done


def _pose_of(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """World pose (4, 4) of a site or body called ``name``."""
    T = np.eye(4)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    if sid >= 0:
        T[:3, :3] = data.site_xmat[sid].reshape(3, 3)
        T[:3, 3] = data.site_xpos[sid]
        return T
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if bid < 0:
        raise KeyError(name)
    T[:3, :3] = data.xmat[bid].reshape(3, 3)
    T[:3, 3] = data.xpos[bid]
    return T


@dataclass(frozen=True)
class PoeArm:
    """Product-of-exponentials constants in the robot base frame.

    Attributes:
        w: (5, 3) unit joint axes at q = 0.
        r: (5, 3) a point on each joint axis at q = 0 [m].
        T0: (4, 4) tool pose at q = 0.
        lower, upper: (5,) joint limits [rad] (MuJoCo's ``jnt_range``).
    """

    w: np.ndarray
    r: np.ndarray
    T0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        # plain-float copies for :meth:`jacobians`
        object.__setattr__(self, "_w", [tuple(map(float, v)) for v in self.w])
        object.__setattr__(self, "_r", [tuple(map(float, v)) for v in self.r])
        object.__setattr__(self, "_tool_point", tuple(map(float, self.T0[:3, 3])))
        object.__setattr__(self, "_tool_axis", tuple(map(float, self.T0[:3, 2])))

    def _rot(self, k: int, angle: float) -> np.ndarray:
        x, y, z = self.w[k]
        c, s = math.cos(angle), math.sin(angle)
        v = 1.0 - c
        return np.array(
            [
                [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
                [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
                [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
            ]
        )

    def pose(self, q: np.ndarray) -> np.ndarray:
        """(4, 4) tool pose for one configuration q (5,) [rad]."""
        R = np.eye(3)
        t = np.zeros(3)
        for k in range(5):
            Rk = self._rot(k, q[k])
            tk = self.r[k] - Rk @ self.r[k]
            t = t + R @ tk
            R = R @ Rk
        T = np.eye(4)
        T[:3, :3] = R @ self.T0[:3, :3]
        T[:3, 3] = R @ self.T0[:3, 3] + t
        return T

    def position_axis(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        T = self.pose(q)
        return T[:3, 3], T[:3, 2]

    def jacobians(self, q):
        """p (3,), a (3,), Jp (5, 3) and Ja (5, 3) (row i: derivative by q_i).

        Plain Python floats: for one configuration this is several times faster than
        small numpy arrays, and the brute-force references call it a million times.
        """
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        t0 = t1 = t2 = 0.0
        ws, rs = [], []
        for (x, y, z), (px, py, pz), angle in zip(self._w, self._r, q, strict=True):
            # joint line in the base frame, moved by the joints before it
            ws.append(
                (
                    r00 * x + r01 * y + r02 * z,
                    r10 * x + r11 * y + r12 * z,
                    r20 * x + r21 * y + r22 * z,
                )
            )
            rs.append(
                (
                    r00 * px + r01 * py + r02 * pz + t0,
                    r10 * px + r11 * py + r12 * pz + t1,
                    r20 * px + r21 * py + r22 * pz + t2,
                )
            )
            c, s = math.cos(angle), math.sin(angle)
            v = 1.0 - c
            k00, k01, k02 = c + x * x * v, x * y * v - z * s, x * z * v + y * s
            k10, k11, k12 = y * x * v + z * s, c + y * y * v, y * z * v - x * s
            k20, k21, k22 = z * x * v - y * s, z * y * v + x * s, c + z * z * v
            # offset of the turn about a line through (px, py, pz): (I - K) r
            ox = px - (k00 * px + k01 * py + k02 * pz)
            oy = py - (k10 * px + k11 * py + k12 * pz)
            oz = pz - (k20 * px + k21 * py + k22 * pz)
            t0 += r00 * ox + r01 * oy + r02 * oz
            t1 += r10 * ox + r11 * oy + r12 * oz
            t2 += r20 * ox + r21 * oy + r22 * oz
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
                r00 * k00 + r01 * k10 + r02 * k20,
                r00 * k01 + r01 * k11 + r02 * k21,
                r00 * k02 + r01 * k12 + r02 * k22,
                r10 * k00 + r11 * k10 + r12 * k20,
                r10 * k01 + r11 * k11 + r12 * k21,
                r10 * k02 + r11 * k12 + r12 * k22,
                r20 * k00 + r21 * k10 + r22 * k20,
                r20 * k01 + r21 * k11 + r22 * k21,
                r20 * k02 + r21 * k12 + r22 * k22,
            )
        (bx, by, bz), (ax, ay, az) = self._tool_point, self._tool_axis
        p = (
            r00 * bx + r01 * by + r02 * bz + t0,
            r10 * bx + r11 * by + r12 * bz + t1,
            r20 * bx + r21 * by + r22 * bz + t2,
        )
        a = (
            r00 * ax + r01 * ay + r02 * az,
            r10 * ax + r11 * ay + r12 * az,
            r20 * ax + r21 * ay + r22 * az,
        )
        Jp, Ja = [], []
        for (x, y, z), (px, py, pz) in zip(ws, rs, strict=True):
            dx, dy, dz = p[0] - px, p[1] - py, p[2] - pz
            Jp.append((y * dz - z * dy, z * dx - x * dz, x * dy - y * dx))
            Ja.append((y * a[2] - z * a[1], z * a[0] - x * a[2], x * a[1] - y * a[0]))
        return p, a, Jp, Ja


def poe_arm(robot) -> PoeArm:
    """Read the product-of-exponentials constants of ``robot``'s arm from MuJoCo."""
    model = robot.model
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    jids = [model.joint(name).id for name in robot.joint_names]
    for j in jids:
        data.qpos[model.jnt_qposadr[j]] = 0.0
    mujoco.mj_kinematics(model, data)
    T_world_base = _pose_of(model, data, robot.base_frame)
    T_base_world = np.linalg.inv(T_world_base)
    Rb, tb = T_base_world[:3, :3], T_base_world[:3, 3]
    w = np.array([Rb @ data.xaxis[j] for j in jids])
    r = np.array([Rb @ data.xanchor[j] + tb for j in jids])
    T0 = T_base_world @ _pose_of(model, data, robot.tool_frame)
    rng = model.jnt_range[jids]
    return PoeArm(w=w, r=r, T0=T0, lower=rng[:, 0].copy(), upper=rng[:, 1].copy())


def weighted_multistart(
    arm: PoeArm,
    p_star: np.ndarray,
    a_star: np.ndarray,
    weights=(1000.0, 1.0),
    starts: int = 120,
    seed: int = 0,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
):
    """scipy L-BFGS-B from ``starts`` uniform random starts inside the limits on
    ``w_p |p - p*|^2 + w_a |a - a*|^2`` (analytic gradient). Returns (cost, q) of the best."""
    single_blas_thread()
    wp, wa = weights
    lo = arm.lower if lower is None else lower
    hi = arm.upper if upper is None else upper

    ps0, ps1, ps2 = map(float, p_star)
    as0, as1, as2 = map(float, a_star)
    wp, wa = float(wp), float(wa)

    def fg(q):
        p, a, Jp, Ja = arm.jacobians(q.tolist())
        e0, e1, e2 = wp * (p[0] - ps0), wp * (p[1] - ps1), wp * (p[2] - ps2)
        f0, f1, f2 = wa * (a[0] - as0), wa * (a[1] - as1), wa * (a[2] - as2)
        cost = e0 * (p[0] - ps0) + e1 * (p[1] - ps1) + e2 * (p[2] - ps2)
        cost += f0 * (a[0] - as0) + f1 * (a[1] - as1) + f2 * (a[2] - as2)
        grad = [
            2.0 * (jp[0] * e0 + jp[1] * e1 + jp[2] * e2 + ja[0] * f0 + ja[1] * f1 + ja[2] * f2)
            for jp, ja in zip(Jp, Ja, strict=True)
        ]
        return cost, np.array(grad)

    rng = np.random.default_rng(seed)
    X0 = rng.uniform(lo, hi, size=(starts, 5))
    bounds = list(zip(lo, hi, strict=True))
    best_c, best_q = math.inf, None
    for x0 in X0:
        res = minimize(
            fg,
            x0,
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"ftol": 1e-13, "gtol": 1e-9, "maxiter": 500},
        )
        if res.fun < best_c:
            best_c, best_q = float(res.fun), res.x
    return best_c, best_q


def reach_multistart(arm: PoeArm, p_star: np.ndarray, starts: int = 60, seed: int = 0):
    """Smallest |p(q) - p*| over the limits (L-BFGS-B multi-start). Returns (distance, q)."""
    c, q = weighted_multistart(
        arm, p_star, np.zeros(3), weights=(1.0, 0.0), starts=starts, seed=seed
    )
    return math.sqrt(max(c, 0.0)), q


def exact_multistart(
    arm: PoeArm,
    p_star: np.ndarray,
    axis_cost,
    starts: int = 40,
    seed: int = 0,
    feas_tol: float = 1e-9,
):
    """SLSQP with p(q) = p* as an equality constraint, from random starts inside the limits.

    Args:
        axis_cost: a -> (value, d value / d a (3,)), the smooth objective of the tool axis.
        feas_tol: [m] a solution counts only if |p(q) - p*| <= feas_tol.

    Returns:
        (value, q, axis) of the best feasible solution, or (inf, None, None).
    """

    single_blas_thread()

    def f(q):
        _, a, _, Ja = arm.jacobians(q.tolist())
        v, dv = axis_cost(np.array(a))
        return v, np.array(Ja) @ dv

    def g(q):
        return np.array(arm.jacobians(q.tolist())[0]) - p_star

    def gj(q):
        return np.array(arm.jacobians(q.tolist())[2]).T

    rng = np.random.default_rng(seed)
    X0 = rng.uniform(arm.lower, arm.upper, size=(starts, 5))
    bounds = list(zip(arm.lower, arm.upper, strict=True))
    best = (math.inf, None, None)
    for x0 in X0:
        res = minimize(
            f,
            x0,
            jac=True,
            method="SLSQP",
            bounds=bounds,
            constraints=[{"type": "eq", "fun": g, "jac": gj}],
            options={"ftol": 1e-14, "maxiter": 300},
        )
        q = np.clip(res.x, arm.lower, arm.upper)
        p, a = arm.position_axis(q)
        if np.linalg.norm(p - p_star) <= feas_tol:
            v = axis_cost(a)[0]
            if v < best[0]:
                best = (float(v), q, a)
    return best
