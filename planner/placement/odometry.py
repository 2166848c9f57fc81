"""How the base's odometry error spreads into the tool point and the approach.

A base that parks at ``(x + dx, y + dy, yaw + dyaw)`` instead of its planned pose, with
the arm at its planned joints, puts the tool point off by (to first order)

    dp = [dx, dy, 0] + dyaw * z x (p - b)

(b: the base centre, p: the tool point, world) and turns the approach axis by ``dyaw``
about the vertical, so a single-axis approach is off by ``|dyaw| |a_horizontal|`` while a
top-down one is not off at all (the predicted approach RMS is the expected squared
distance of the turned axis to the set, by quadrature over the yaw error: a planned axis
with a residual error adds to it in quadrature). With independent normal errors of standard deviations
(sx, sy, syaw) the covariance of dp is ``J diag(s^2) J^T``.

The Monte Carlo check draws seeded samples of the pose error, re-poses the robot through
the model (``Robot.with_base_pose`` for the first samples; the rest reuse the transform
those establish, checked equal to 1e-9), runs forward kinematics at the planned joints
and measures the tool point's distance from the target and the approach's distance from
the required set.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from planner.errors import InputError
from planner.model import Robot
from planner.placement.results import OdometrySpread

_GH_NODES, _GH_WEIGHTS = np.polynomial.hermite.hermgauss(16)
_SQRT2 = math.sqrt(2.0)

__all__ = ["odometry_spread", "MC_SAMPLES", "MC_MODEL_CHECKS"]

MC_SAMPLES = 2000
MC_MODEL_CHECKS = 20


def _planar(x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = (x, y)
    return T


def _rotz(a: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations about z."""
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((len(a), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def odometry_spread(
    robot: Robot,
    targets,
    q: Sequence[np.ndarray | None],
    std: tuple[float, float, float],
    *,
    samples: int = MC_SAMPLES,
    seed: int = 0,
) -> OdometrySpread:
    """Predicted and sampled spread of tool point and approach for odometry errors.

    Args:
        robot: the robot posed at the planned base pose (``robot.base_pose`` set).
        targets: the resolved targets at that pose (base frame), one per q.
        q: the planned joints (5,) [rad] per target.
        std: (x [m], y [m], yaw [rad]) standard deviations, each >= 0.
        samples: Monte Carlo samples; seed: the generator's seed.

    Returns:
        :class:`~planner.placement.results.OdometrySpread` with the worst target's figures.
    """
    sx, sy, syaw = (float(v) for v in std)
    if not all(math.isfinite(v) and v >= 0 for v in (sx, sy, syaw)):
        raise InputError(f"odometry standard deviations must be finite and >= 0, got {std!r}")
    if robot.base_pose is None:
        raise InputError(f"robot {robot.name!r} has no mobile base")
    bx, by, byaw = robot.base_pose
    T_wbody = _planar(bx, by, byaw)
    T_body_base = np.linalg.inv(T_wbody) @ robot.T_world_base
    rng = np.random.default_rng(seed)
    E = rng.standard_normal((samples, 3)) * np.array([sx, sy, syaw])
    # the transform for every sample; the first few through the model itself
    Rz = _rotz(byaw + E[:, 2])
    T = np.zeros((samples, 4, 4))
    T[:, :3, :3] = Rz
    T[:, 0, 3] = bx + E[:, 0]
    T[:, 1, 3] = by + E[:, 1]
    T[:, 2, 2] = 1.0
    T[:, 3, 3] = 1.0
    T = T @ T_body_base
    checks = min(MC_MODEL_CHECKS, samples)
    for i in range(checks):
        moved = robot.with_base_pose(bx + E[i, 0], by + E[i, 1], byaw + E[i, 2])
        if not np.allclose(moved.T_world_base, T[i], atol=1e-9, rtol=0):
            raise AssertionError("the composed base transform disagrees with the model's")
        T[i] = moved.T_world_base
    worst = None
    for t, qi in zip(targets, q, strict=True):
        if qi is None:
            continue
        if t.frame == "base":
            # a target given in the base frame rides along: an odometry error moves it
            # with the arm, so the tool point stays on it
            fig = (0.0, (0.0, 0.0), 0.0, 0.0, 0.0, 0.0, 0.0)
            if worst is None:
                worst = fig
            continue
        aset = t.approach
        Tt = robot.fk(np.asarray(qi, dtype=float)[None])[0]  # base frame
        p_b, a_b = Tt[:3, 3], Tt[:3, 2]
        p_w = T[:, :3, :3] @ p_b + T[:, :3, 3]
        a_w = T[:, :3, :3] @ a_b
        # the target and the set in the world, as planned
        Tw = robot.T_world_base
        target_w = Tw[:3, :3] @ t.point + Tw[:3, 3]
        pos_err = np.linalg.norm(p_w - target_w, axis=1)
        a_base = a_w @ Tw[:3, :3]  # back into the planned base frame, where the set is
        app_err = aset.distance(a_base)
        # linearised prediction
        p_plan = Tw[:3, :3] @ p_b + Tw[:3, 3]
        rx, ry = p_plan[0] - bx, p_plan[1] - by
        Jp = np.array([[1.0, 0.0, -ry], [0.0, 1.0, rx]])
        S = np.diag([sx * sx, sy * sy, syaw * syaw])
        cov = Jp @ S @ Jp.T
        # the axis turns with the yaw error alone: its expected squared distance to the
        # set, by Gauss-Hermite quadrature over the yaw's normal law (a planned axis with
        # a residual error, as where a jaw line is required too, adds to it in quadrature)
        a_plan_w = Tw[:3, :3] @ a_b
        turn = _SQRT2 * syaw * _GH_NODES
        c, s = np.cos(turn), np.sin(turn)
        ar = np.column_stack(
            [c * a_plan_w[0] - s * a_plan_w[1], s * a_plan_w[0] + c * a_plan_w[1]]
            + [np.full(len(turn), a_plan_w[2])]
        )
        d = aset.distance(ar @ Tw[:3, :3])
        approach_rms = math.sqrt(float(_GH_WEIGHTS @ (d * d)) / math.sqrt(math.pi))
        fig = (
            math.sqrt(max(0.0, float(np.trace(cov)))),
            (math.sqrt(max(cov[0, 0], 0.0)), math.sqrt(max(cov[1, 1], 0.0))),
            approach_rms,
            float(np.sqrt(np.mean(pos_err**2))),
            float(np.sqrt(np.mean(app_err**2))),
            float(np.percentile(pos_err, 95)),
            float(np.percentile(app_err, 95)),
        )
        if worst is None or fig[3] > worst[3]:
            worst = fig
    if worst is None:
        worst = (math.nan, (math.nan, math.nan), math.nan, math.nan, math.nan, math.nan, math.nan)
    return OdometrySpread(
        std=(sx, sy, syaw),
        position_rms_m=worst[0],
        position_std_m=worst[1],
        approach_rms_rad=worst[2],
        mc_position_rms_m=worst[3],
        mc_approach_rms_rad=worst[4],
        mc_position_p95_m=worst[5],
        mc_approach_p95_rad=worst[6],
        samples=samples,
        seed=seed,
        checked_with_model=checks,
    )
