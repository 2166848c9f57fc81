"""The page's 'fix' button: the placement planner's fix as a move of the scene.

:func:`find_fix` runs :func:`planner.placement.fix_for` (move the workpiece, turn the
turntable, or park the LeKiwi base, whichever the problem allows) and returns a
:class:`SceneMove`: where every moved workpiece and the base stand at a fraction ``s`` of
the way from now (0) to the fix (1), so that the page can animate it. Plain data, no
viewer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from planner.errors import InputError
from planner.model import Robot
from planner.placement.results import heading_deg

__all__ = ["SceneMove", "find_fix", "fix_markdown", "scene_move"]

Pose = tuple[float, float, float]  # x [m], y [m], yaw [rad] in the world


def _lerp_pose(a: Pose, b: Pose, s: float) -> Pose:
    dyaw = math.remainder(b[2] - a[2], 2 * math.pi)  # the short way round
    return (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * dyaw)


@dataclass(frozen=True)
class SceneMove:
    """A fix as a path of the scene.

    Attributes:
        kind: "fixture", "turntable", "base" or "handover" (no move on the page: the
            summary says how the helper holds the part).
        feasible: whether the planner found a fix (if not, ``summary`` says why and the
            move is empty).
        summary: the planner's one line (the move and the residual errors after it).
        workpieces: name -> (start, goal) poses for a moved workpiece.
        turntable: (the problem's turntable, the names it carries, the angle now and the
            goal angle [deg]) for a turntable turn, or None.
        base: (start, goal) poses of the mobile base, or None.
        drive: the base's planned drive (:class:`~planner.placement.drive.DrivePlan`)
            when the move starts where the drive does: the base then follows it.
    """

    kind: str
    feasible: bool
    summary: str
    workpieces: dict[str, tuple[Pose, Pose]] = field(default_factory=dict)
    turntable: tuple | None = None
    base: tuple[Pose, Pose] | None = None
    file_poses: dict[str, Pose] = field(default_factory=dict, repr=False)
    drive: object | None = field(default=None, repr=False)

    def workpiece_poses(self, s: float) -> dict[str, Pose]:
        """Workpiece poses at fraction s (0..1) of the move (only those that move)."""
        out = {n: _lerp_pose(a, b, s) for n, (a, b) in self.workpieces.items()}
        if self.turntable is not None:
            tt, names, a0, a1 = self.turntable
            angle = a0 + s * (a1 - a0)
            for n in names:  # carried about the centre from where the file puts them
                x, y, yaw = tt.carry(*self.file_poses[n], angle)
                out[n] = (float(x), float(y), float(yaw))
        return out

    @property
    def turntable_deg(self) -> float | None:
        """The turntable's angle at the end of the move, or None."""
        return None if self.turntable is None else float(self.turntable[3])

    def goal_lines(self) -> list[str]:
        """Where the fix puts things, in numbers: one line per moved workpiece, the
        turntable's angle, the base's pose (empty when there is no fix)."""
        if not self.feasible:
            return []
        lines = [
            f"{name!r} to x {x:.3f} m, y {y:.3f} m, yaw {heading_deg(yaw, 1):.1f} deg"
            for name, (_, (x, y, yaw)) in self.workpieces.items()
        ]
        if self.turntable is not None:
            _, names, a0, a1 = self.turntable
            carried = f" (carrying {', '.join(map(repr, names))})" if names else ""
            lines.append(
                f"turntable to {a1:.2f} deg, {a1 - a0:+.2f} deg from {a0:.2f} deg{carried}"
            )
        if self.base is not None:
            x, y, yaw = self.base[1]
            lines.append(f"base to x {x:.3f} m, y {y:.3f} m, yaw {heading_deg(yaw, 1):.1f} deg")
        return lines

    def base_pose(self, s: float) -> Pose | None:
        """The base pose at fraction s of the move, or None when the base does not move."""
        if self.base is None:
            return None
        d = self.drive
        if d is not None and d.pieces:  # along the drive, at the fraction s of its time
            x, y, yaw = d.pose_at(min(max(s, 0.0), 1.0) * d.duration_s)[0]
            return (float(x), float(y), float(yaw))
        return _lerp_pose(self.base[0], self.base[1], s)


def scene_move(
    problem,
    fix,
    *,
    workpiece_poses: dict[str, Pose] | None = None,
    turntable_deg: float | None = None,
    base_pose: Pose | None = None,
) -> SceneMove:
    """The move of a :class:`planner.placement.Fix` for ``problem``, from the scene as it
    stands now to the fix's poses (which are absolute: where things go, not by how much).

    Args:
        problem: the problem the fix was found for.
        fix: the fix (``fix.kind``, ``fix.result``, ``fix.summary()``).
        workpiece_poses: where workpieces stand now, if not where the file puts them.
        turntable_deg: the turntable's angle now, if not the file's.
        base_pose: the base's pose now, if not the file's.
    """
    file_poses = {
        n: (float(w.x), float(w.y), math.radians(w.yaw_deg))
        for n, w in problem.workpieces.items()
        if getattr(w, "held_by_helper", None) is None  # a held part has no planar pose
    }
    now = dict(file_poses)
    now.update(workpiece_poses or {})
    r = fix.result
    summary = fix.summary()
    if not fix.feasible:
        return SceneMove(fix.kind, False, summary)
    if fix.kind == "fixture":
        return SceneMove(
            "fixture",
            True,
            summary,
            workpieces={r.workpiece: (now[r.workpiece], tuple(float(v) for v in r.pose))},  # type: ignore[dict-item]
        )
    if fix.kind == "turntable":
        tt = problem.scene.turntable
        names = tuple(n for n in tt.carries if n in file_poses)
        a_now = float(r.current_deg if turntable_deg is None else turntable_deg)
        return SceneMove(
            "turntable",
            True,
            summary,
            turntable=(tt, names, a_now, float(r.angle_deg)),
            file_poses=file_poses,
        )
    if fix.kind == "handover":  # both arms move: the page says where the helper holds it
        return SceneMove("handover", True, summary)
    if fix.kind == "base":
        x0, y0, yaw0 = r.current if base_pose is None else base_pose
        x1, y1, yaw1 = r.pose
        drive = getattr(r, "drive", None)
        if drive is not None and not (
            drive.feasible
            and math.hypot(drive.start[0] - x0, drive.start[1] - y0) < 1e-9
            and abs(math.remainder(drive.start[2] - yaw0, 2 * math.pi)) < 1e-9
        ):
            drive = None  # the base stands elsewhere now: a straight move
        return SceneMove(
            "base",
            True,
            summary,
            base=((float(x0), float(y0), float(yaw0)), (float(x1), float(y1), float(yaw1))),
            drive=drive,
        )
    raise InputError(f"unknown fix kind {fix.kind!r}; kinds are fixture, turntable, base, handover")


def find_fix(problem, robot: Robot, **now) -> SceneMove:
    """The fix the problem allows, as a scene move from the scene as it stands now
    (``now``: the keyword arguments of :func:`scene_move`).

    Raises:
        InputError: the problem allows no fix (no workpiece placement, turntable or mobile
            base in the file).
    """
    from planner.placement import fix_for  # cvxpy and the placement solvers, only when asked

    fix = fix_for(problem, robot)
    if fix is None:
        raise InputError(
            f"{problem.source}: nothing may move: give a workpiece a [workpieces.NAME.placement] "
            "table, a [scene.turntable] or a [scene.mobile_base] to let the planner fix it"
        )
    return scene_move(problem, fix, **now)


def fix_markdown(move: SceneMove) -> str:
    """The panel's account of a fix: the goal poses in numbers, then the planner's line."""
    if not move.feasible:
        return f"**no {move.kind} fix**: {move.summary}"
    lines = [f"**{move.kind} fix**:"] + [f"- {line}" for line in move.goal_lines()]
    return "\n".join([*lines, "", move.summary])
