"""Targets resolved into the robot base frame: :func:`resolve_targets`."""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.approach import ApproachSet
from planner.errors import InputError, ProblemFileError
from planner.model import MAX_WORLD_DISTANCE_M, Robot, millimetres_hint, require_robot

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - exercised on 3.10 only
    pass

from planner.problem.load import require_problem, robot_for
from planner.problem.schema import Approach, Problem

__all__ = ["ResolvedTarget", "resolve_targets"]

_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class ResolvedTarget:
    """A target in the robot base frame, ready for IK.

    Attributes:
        name: the target's name.
        index: its position in the file's ``targets``.
        frame: the frame it was given in.
        point: (3,) tool point [m], base frame.
        approach: the accepted approach axes, base frame.
        tolerance_deg: approach-axis tolerance [deg].
        tolerance_mm: position tolerance [mm].
        action: "grasp" or "contact".
        T_base_frame: (4, 4) pose of the frame it was given in, in the base frame.
    """

    name: str
    index: int
    frame: str
    point: np.ndarray
    approach: ApproachSet
    tolerance_deg: float
    tolerance_mm: float
    action: str
    T_base_frame: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        for attr in ("point", "T_base_frame"):
            a = np.array(getattr(self, attr), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, attr, a)

    @property
    def tolerance_rad(self) -> float:
        return math.radians(self.tolerance_deg)

    @property
    def tolerance_m(self) -> float:
        return self.tolerance_mm / 1000.0


def _check_robot(problem: Problem, robot: Robot) -> None:
    """A one-line error where a built-in robot other than the problem's is given: an SO-101
    file resolved against the LeKiwi (its base at the world origin) or the Koch, without a
    word."""
    want = problem.robot.name
    if want is None or not robot.source.startswith("builtin:"):
        return  # a user's robot file: its own name
    if robot.name != want:
        raise InputError(
            f"{problem.source} is for the {want}, but the robot given is the {robot.name} "
            "(robot_for(problem) loads the problem's own)"
        )


def _planar_pose(name: str, v) -> tuple[float, float, float]:
    """A workpiece pose (x [m], y [m], yaw [rad]) as three floats, or a one-line error."""
    try:
        x, y, yaw = (float(c) for c in np.asarray(v, dtype=float).reshape(-1))
    except (TypeError, ValueError):
        raise InputError(
            f"workpiece_poses[{name!r}] must be (x [m], y [m], yaw [rad]), got {v!r:.60}"
        ) from None
    if not all(math.isfinite(c) for c in (x, y, yaw)):
        raise InputError(f"workpiece_poses[{name!r}] must be finite numbers, got {v!r:.60}")
    far = millimetres_hint(
        (x, y),
        math.hypot(x, y),
        f"workpiece_poses[{name!r}]",
        origin="the world origin",
        bound_m=MAX_WORLD_DISTANCE_M,  # (160, 170, 30) put a target 160 m out
    )
    if far is not None:
        raise InputError(far)
    if abs(yaw) > 4 * math.pi:  # two turns (a search's yaws pass a turn)
        import warnings

        from planner.model import UnitsWarning

        warnings.warn(
            UnitsWarning(
                f"workpiece_poses[{name!r}]: a yaw of {yaw:g} rad is more than two turns: is it "
                "degrees? (the yaw is read in radians)"
            ),
            stacklevel=3,
        )
    return x, y, yaw


def _rigid(name: str, v) -> np.ndarray:
    """A workpiece transform as a (4, 4) rigid transform (a rotation and a translation), or
    a one-line error."""
    try:
        T = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"workpiece_transforms[{name!r}] must be a (4, 4) array") from None
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise InputError(
            f"workpiece_transforms[{name!r}] must be a finite (4, 4) transform, got shape {T.shape}"
        )
    R = T[:3, :3]
    if (
        not np.allclose(R.T @ R, np.eye(3), atol=1e-6)
        or np.linalg.det(R) < 0
        or not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0])
    ):
        raise InputError(
            f"workpiece_transforms[{name!r}] is not a rigid transform (a rotation and a "
            "translation, last row 0 0 0 1)"
        )
    return T


def _mapping(value, name: str) -> list[tuple[str, Any]]:
    """The items of an optional ``{workpiece name: value}`` mapping, or a one-line error
    (a list of poses has no names to say which workpiece each one is for)."""
    if value is None:
        return []
    if not isinstance(value, Mapping):
        raise InputError(
            f"{name} must be a mapping {{workpiece name: value}}, got {type(value).__name__}"
        )
    return list(value.items())


def resolve_targets(
    problem: Problem,
    robot: Robot | None = None,
    *,
    workpiece_poses: Mapping[str, tuple[float, float, float]] | None = None,
    workpiece_transforms: Mapping[str, np.ndarray] | None = None,
) -> list[ResolvedTarget]:
    """Every target of the problem in the robot base frame, in file order.

    ``p_base = T_base_world @ T_world_frame @ p_frame`` and the same rotation for the
    approach vectors; "straight down" is the world's -z.

    Args:
        problem: a validated problem.
        robot: the robot whose ``T_world_base`` to use (default: :func:`robot_for`, which
            puts a mobile base at the problem's current pose; pass
            ``robot.with_base_pose(...)`` to try another).
        workpiece_poses: ``{name: (x [m], y [m], yaw [rad])}`` to use instead of the
            workpieces' current poses (for placement and turntable searches).
        workpiece_transforms: ``{name: T_world_workpiece (4, 4)}``, full poses to use
            instead (a workpiece held by the helper arm, whose pose is not planar).

    Raises:
        InputError: ``problem`` is not a loaded :class:`Problem` or ``robot`` not a loaded
            :class:`Robot` (a path or a name: ``load_problem`` / ``load_robot`` it first),
            the poses or transforms are not mappings, or a workpiece in them that the
            problem does not have.
        ProblemFileError: the robot does not load (see :func:`robot_for`), or a target
            point is farther than 5 m from the robot base (millimetres, most likely:
            :func:`planner.model.millimetres_hint`).
    """
    problem = require_problem(problem)
    if robot is not None:
        robot = require_robot(robot)
    poses = {k: _planar_pose(k, v) for k, v in _mapping(workpiece_poses, "workpiece_poses")}
    transforms = {
        k: _rigid(k, v) for k, v in _mapping(workpiece_transforms, "workpiece_transforms")
    }
    both = sorted(set(poses) & set(transforms))
    if both:  # the pose was dropped without a word
        raise InputError(f"workpiece {both[0]!r} has both a pose and a transform; give one of them")
    for name in (*poses, *transforms):
        if name not in problem.workpieces:
            raise InputError(
                f"workpiece_poses: {problem.source} has no workpiece {name!r}; workpieces "
                f"are: {', '.join(problem.workpieces) or '(none)'}"
            )
    if robot is None:
        robot = robot_for(problem)
    _check_robot(problem, robot)
    _check_table_under_base(problem, robot)
    T_base_world = np.linalg.inv(robot.T_world_base)
    R_base_world = T_base_world[:3, :3]
    out = []
    for i, t in enumerate(problem.targets):
        if t.frame == "base":
            T_base_frame = np.eye(4)
        elif t.frame == "world":
            T_base_frame = T_base_world
        elif t.frame in transforms:
            T_base_frame = T_base_world @ transforms[t.frame]
        else:
            T_base_frame = T_base_world @ problem.T_world_workpiece(t.frame, poses.get(t.frame))
        R = T_base_frame[:3, :3]
        point = T_base_frame[:3, :3] @ np.array(t.point) + T_base_frame[:3, 3]
        # as the file has it (not at a search's trial pose): beyond 5 m, likely millimetres
        far = None if poses else millimetres_hint(t.point, float(np.linalg.norm(point)), "point")
        if far is not None:
            _far_workpiece(problem, t.frame, T_base_world)  # its own pose, when that is why
            raise ProblemFileError(problem.source, f"targets[{i}].point", far)
        out.append(
            ResolvedTarget(
                name=t.name,
                index=i,
                frame=t.frame,
                point=point,
                approach=_resolve_approach(t.approach, R, R_base_world),
                tolerance_deg=t.tolerance_deg,
                tolerance_mm=t.tolerance_mm,
                action=t.action,
                T_base_frame=T_base_frame,
            )
        )
    return out


_TABLE_ABOVE_BASE_M = 0.10
"""[m] How far a table top may lie above the base plate of a fixed arm standing on it (a
board of a few centimetres under the workpieces is a table top too; a desk's height
above the floor, 0.4-0.8 m, is the mix-up)."""


def _check_table_under_base(problem: Problem, robot: Robot) -> None:
    """A one-line error where the table top lies above the base plate of a fixed arm that
    stands on it (over the table's region, or with no region): the arm would be inside the
    table. It is the table's height above the floor given in the world frame, most likely,
    where the built-in arms' base plate is at z = 0 (``planner check`` found every target
    inside the table, while the trajectory's 3 cm table top let the arm move under it)."""
    from planner.problem.polygon import point_in_polygon

    table = problem.scene.table
    if table is None or robot.base_pose is not None:  # a mobile base drives beside it
        return
    base = np.asarray(robot.T_world_base, dtype=float)[:3, 3]
    above = float(table.height) - float(base[2])
    if above <= _TABLE_ABOVE_BASE_M:
        return
    if table.region is not None and not point_in_polygon(
        base[:2], np.asarray(table.region, dtype=float)
    ):
        return
    raise ProblemFileError(
        problem.source,
        "scene.table.height",
        f"the table top at z = {float(table.height):g} m is {above * 1000:.0f} mm above the "
        f"base plate of the arm, which stands on the table (z = {float(base[2]):g} m in the "
        "world): the height is the top's z in the world frame, not its height above the "
        f"floor ({float(base[2]):g} for an arm standing on the table)",
    )


def _resolve_approach(a: Approach, R: np.ndarray, R_base_world: np.ndarray) -> ApproachSet:
    """The approach set of a target, turned from its frame (rotation ``R``) into the base
    frame; "straight down" is the world's -z."""

    def turn(v: tuple[float, float, float] | None) -> np.ndarray | None:
        return None if v is None else R @ np.array(v, dtype=float)

    def needed(v: Any, key: str) -> Any:
        if v is None:  # only a model built without validation gets here
            raise InputError(f"approach kind {a.kind!r} needs {key}")
        return v

    if a.kind == "vertical_any_yaw":
        down = R_base_world @ _DOWN
        return ApproachSet(a.kind, down, down)
    axis = needed(turn(a.axis), "axis")
    if a.kind == "symmetric":
        about = needed(turn(a.about), "about")
        return ApproachSet.symmetric_about(axis, about, jaw=turn(a.jaw))
    if a.kind == "cone":
        return ApproachSet.within_cone(axis, needed(a.half_angle_deg, "half_angle_deg"))
    if a.kind == "axis_free_roll":
        return ApproachSet.free_roll(axis)
    return ApproachSet.single(axis, jaw=turn(a.jaw))


def _far_workpiece(problem: Problem, frame: str, T_base_world: np.ndarray) -> None:
    """Raise the millimetres hint at a workpiece's own x, y (and z) where its origin is
    farther than 5 m from the robot base: a target in its frame is then far because of it,
    not because of its own point."""
    w = problem.workpieces.get(frame)
    if w is None or w.held_by_helper is not None:
        return
    origin = problem.T_world_workpiece(frame)[:3, 3]
    in_base = T_base_world[:3, :3] @ origin + T_base_world[:3, 3]
    if w.z is None:  # its height is the turntable's top or the table's: is that the cause?
        tt = problem.scene.turntable
        if tt is not None and frame in tt.carries and tt.height is not None:
            key, z = "scene.turntable.height", float(tt.height)
        else:
            key, z = "scene.table.height", float(problem.table_height)
        flat = in_base.copy()
        flat[2] -= z
        if abs(z) > 1.0 and float(np.linalg.norm(flat)) <= 5.0:
            raise ProblemFileError(
                problem.source,
                key,
                f"{z:g} m puts workpiece {frame!r} {abs(z):.1f} m up, beyond any reach; "
                f"heights are in metres: is this millimetres? ({z / 1000:g} in metres)",
            )
    d = float(np.linalg.norm(in_base))
    given = [v for v in (w.x, w.y, w.z) if v is not None]
    hint = millimetres_hint(given, d, f"workpiece {frame!r} at")
    if hint is not None:
        raise ProblemFileError(problem.source, f"workpieces.{frame}", hint)
