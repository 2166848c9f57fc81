"""LeKiwi: the drive and the reach as one timeline, and the drive's own replay.

The drive (:class:`~planner.placement.drive.DrivePlan`) comes first, the arm folded in
its travel pose and the gripper at its opening; the reach (the arm's approach planned
with mink, the base standing at its landing pose) starts from that pose when the base has
stopped. :func:`join_drive` lays both on one frame clock: frame k of the drive carries the
base's command (``x.vel``, ``y.vel`` [m/s], ``theta.vel`` [deg/s], base frame) that takes
it to frame k + 1, and the planned base pose (``base.x``, ``base.y`` [m], ``base.yaw``
[deg], world); the reach's frames follow with zero base velocity.

:func:`replay_drive` checks the drive as the robot would run it, independently of the
planner's own exponential: the commands are integrated in the world with Euler sub-steps
(each held for its frame, as LeRobot's driver does), and the integrated path is measured:
where it ends against the planned goal, the footprint's clearance from every floor
obstacle at every sub-step, the speeds and the accelerations against the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from planner.errors import InputError
from planner.trajectory.export import TrajectoryTable

if TYPE_CHECKING:  # the placement package (cvxpy, Clarabel) only when a drive is planned
    from planner.placement.drive import DrivePlan, FloorObstacles

__all__ = ["DriveReplay", "join_drive", "replay_drive", "DRIVE_END_TOL_M", "DRIVE_END_TOL_DEG"]

DRIVE_END_TOL_M = 1e-3
DRIVE_END_TOL_DEG = 0.1
_SPEED_TOL = 1e-6  # relative
_ACCEL_TOL = 0.02  # relative: a frame's average twist against the profile's limit
_SUB = 20


@dataclass(frozen=True)
class DriveReplay:
    """The drive run from its commands.

    Attributes:
        final_position_error_m, final_yaw_error_deg: where the integrated commands end,
            against the planned goal.
        min_clearance_m: the footprint's smallest clearance from the floor obstacles
            along the integrated path (inf without obstacles); nearest: which obstacle.
        required_clearance_m: what it must keep (the margin, or less where the start or
            the goal stands closer).
        max_speed_m_s, max_yaw_rate_deg_s, max_accel_m_s2, max_yaw_accel_deg_s2: the
            largest commanded values.
        failures: what is out of bounds, in words (empty: passed).
    """

    final_position_error_m: float
    final_yaw_error_deg: float
    min_clearance_m: float
    nearest: str
    required_clearance_m: float
    max_speed_m_s: float
    max_yaw_rate_deg_s: float
    max_accel_m_s2: float
    max_yaw_accel_deg_s2: float
    failures: tuple[str, ...] = field(default=())

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_dict(self) -> dict:
        def r(v, nd=4):
            return round(float(v), nd) if math.isfinite(v) else None

        return {
            "status": "ok" if self.passed else "failed",
            "final_position_error_mm": r(1000 * self.final_position_error_m, 6),
            "final_yaw_error_deg": r(self.final_yaw_error_deg, 6),
            "min_clearance_mm": r(1000 * self.min_clearance_m, 3),
            "nearest_obstacle": self.nearest or None,
            "required_clearance_mm": r(1000 * self.required_clearance_m, 3),
            "max_speed_m_s": r(self.max_speed_m_s, 6),
            "max_yaw_rate_deg_s": r(self.max_yaw_rate_deg_s, 4),
            "max_accel_m_s2": r(self.max_accel_m_s2, 4),
            "max_yaw_accel_deg_s2": r(self.max_yaw_accel_deg_s2, 4),
            "failures": list(self.failures),
        }


def replay_drive(drive: DrivePlan, obstacles: FloorObstacles, fps: float) -> DriveReplay:
    """Integrate the drive's commands at ``fps`` and measure the path they give."""
    if not drive.feasible:
        raise InputError(f"no drive to replay: {drive.reason}")
    t, poses, tw = drive.commands(fps)
    dt = 1.0 / fps
    x, y, th = (float(v) for v in drive.start)
    pts = [(x, y)]
    h = dt / _SUB
    for vx, vy, w in tw[:-1]:
        for _ in range(_SUB):
            # midpoint rule on the heading: second order, so the end is exact to ~1e-9 m
            thm = th + 0.5 * h * w
            c, s = math.cos(thm), math.sin(thm)
            x += h * (c * vx - s * vy)
            y += h * (s * vx + c * vy)
            th += h * w
            pts.append((x, y))
    gx, gy, gth = drive.goal
    end_m = math.hypot(x - gx, y - gy)
    end_deg = abs(math.degrees(math.remainder(th - gth, 2 * math.pi)))
    R = drive.footprint_radius_m
    clear, nearest = math.inf, ""
    need = drive.margin_m
    if len(obstacles.pieces):
        P = np.array(pts)
        d = obstacles.pieces.point_distances(P, np.arange(len(obstacles.pieces)))
        k = np.unravel_index(int(np.argmin(d)), d.shape)
        clear = float(d[k]) - R
        nearest = obstacles.names[int(obstacles.pieces.owner[k[1]])]
        ends = obstacles.clearance(np.array([drive.start[:2], drive.goal[:2]])) - R
        need = min(need, float(ends.min()))
    speed = np.hypot(tw[:, 0], tw[:, 1])
    # accelerations in the world (the body frame turns with the base): each frame's
    # velocity along its chord, the heading halfway through the frame
    head = poses[:, 2] + 0.5 * tw[:, 2] * dt
    vw = np.column_stack(
        [
            np.cos(head) * tw[:, 0] - np.sin(head) * tw[:, 1],
            np.sin(head) * tw[:, 0] + np.cos(head) * tw[:, 1],
            tw[:, 2],
        ]
    )
    acc = np.diff(vw, axis=0) / dt if len(tw) > 1 else np.zeros((1, 3))
    lim = drive.limits
    fails = []
    if end_m > DRIVE_END_TOL_M or end_deg > DRIVE_END_TOL_DEG:
        fails.append(
            f"the commands end {1000 * end_m:.2f} mm and {end_deg:.3f} deg from the goal "
            f"(at most {1000 * DRIVE_END_TOL_M:g} mm and {DRIVE_END_TOL_DEG:g} deg)"
        )
    if clear < need - 1e-6:
        fails.append(
            f"the footprint passes {1000 * clear:.1f} mm from {nearest} (it must keep "
            f"{1000 * need:.1f} mm)"
        )
    if speed.max() > lim.speed_m_s * (1 + _SPEED_TOL):
        fails.append(f"speed {speed.max():.4f} m/s over the limit {lim.speed_m_s:g} m/s")
    if np.abs(tw[:, 2]).max() > lim.yaw_rate_rad_s * (1 + _SPEED_TOL):
        fails.append(
            f"turn rate {math.degrees(np.abs(tw[:, 2]).max()):.2f} deg/s over the limit "
            f"{math.degrees(lim.yaw_rate_rad_s):g} deg/s"
        )
    a_lin = float(np.hypot(acc[:, 0], acc[:, 1]).max())
    a_yaw = float(np.abs(acc[:, 2]).max())
    # a frame's average speed changes by at most the limit per frame
    if a_lin > lim.accel_m_s2 * (1 + _ACCEL_TOL):
        fails.append(f"acceleration {a_lin:.3f} m/s^2 over the limit {lim.accel_m_s2:g} m/s^2")
    if a_yaw > lim.yaw_accel_rad_s2 * (1 + _ACCEL_TOL):
        fails.append(
            f"turn acceleration {math.degrees(a_yaw):.1f} deg/s^2 over the limit "
            f"{math.degrees(lim.yaw_accel_rad_s2):g} deg/s^2"
        )
    return DriveReplay(
        end_m,
        end_deg,
        clear,
        nearest,
        need,
        float(speed.max()),
        math.degrees(float(np.abs(tw[:, 2]).max())),
        a_lin,
        math.degrees(a_yaw),
        tuple(fails),
    )


def join_drive(reach: TrajectoryTable, drive: DrivePlan) -> TrajectoryTable:
    """The drive's frames, then the reach's, on one clock (see the module docstring).

    The reach must start from the arm's travel pose with the base at the drive's goal:
    its first frame is where the drive ends.

    Raises:
        InputError: a table of a fixed arm, or a drive that is not feasible.
    """
    if reach.base_velocity is None:
        raise InputError(f"robot {reach.robot!r} has no mobile base to drive")
    if not drive.feasible:
        raise InputError(f"no drive to join: {drive.reason}")
    fps = reach.fps
    t, poses, tw = drive.commands(fps)
    n = len(t) - 1  # the drive's last frame is the reach's first
    gx, gy, gyaw = drive.goal
    if not np.allclose(reach.base_pose[0], [gx, gy, math.degrees(gyaw)], atol=1e-6):
        raise InputError("the reach does not stand where the drive ends")
    K = n + len(reach.timestamp)
    times = np.arange(K) / fps
    q = np.vstack([np.repeat(reach.q[:1], n, axis=0), reach.q])
    grip = np.concatenate([np.full(n, reach.gripper[0]), reach.gripper])
    pos = np.vstack([np.repeat(reach.tool_position[:1], n, axis=0), reach.tool_position])
    quat = np.vstack([np.repeat(reach.tool_quat[:1], n, axis=0), reach.tool_quat])
    phase = np.concatenate([np.full(n, "drive"), reach.phase.astype(object)]).astype(str)
    vel = np.vstack([np.column_stack([tw[:n, :2], np.degrees(tw[:n, 2])]), reach.base_velocity])
    pose = np.vstack([np.column_stack([poses[:n, :2], np.degrees(poses[:n, 2])]), reach.base_pose])
    shift = n / fps
    sched = reach.gripper_schedule
    sched = replace(
        sched,
        close_start_s=None if sched.close_start_s is None else sched.close_start_s + shift,
        close_stop_s=None if sched.close_stop_s is None else sched.close_stop_s + shift,
    )
    return replace(
        reach,
        timestamp=times,
        q=q,
        gripper=grip,
        gripper_schedule=sched,
        tool_position=pos,
        tool_quat=quat,
        phase=phase,
        base_velocity=vel,
        base_pose=pose,
    )
