"""The description of a work cell: a table and obstacles (boxes and cylinders).

Everything here is plain data, validated where it is made, in the robot base frame
(metres, radians). :func:`planner.trajectory.assembly.build_scene` turns it into a MuJoCo
model together with the robot.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from planner.errors import InputError

__all__ = ["Table", "Obstacle", "Scene", "rpy_to_matrix"]

ObstacleShape = Literal["box", "cylinder"]
ObstacleRole = Literal["obstacle", "workpiece"]


def _finite_vector(values: Iterable[float], n: int, what: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be {n} numbers, got {values!r}") from None
    if len(out) != n:
        raise InputError(f"{what} must be {n} numbers, got {len(out)}: {out}")
    if not all(math.isfinite(v) for v in out):
        raise InputError(f"{what} must be finite, got {out}")
    return out


def rpy_to_matrix(rpy: Sequence[float]) -> np.ndarray:
    """(3, 3) rotation of roll-pitch-yaw about the fixed X, Y, Z axes (URDF convention):
    ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True)
class Table:
    """A table top as a box whose upper face is at height ``top_z``.

    Attributes:
        top_z: height of the table's upper face in the base frame [m]; 0 when the arm is
            clamped to the table it works on.
        size: (length along x, width along y) of the top [m].
        center: (x, y) of the top's centre in the base frame [m].
        thickness: thickness of the top [m].
    """

    top_z: float = 0.0
    size: tuple[float, float] = (1.2, 0.8)
    center: tuple[float, float] = (0.2, 0.0)
    thickness: float = 0.03

    def __post_init__(self) -> None:
        object.__setattr__(self, "top_z", _finite_vector([self.top_z], 1, "table top_z")[0])
        size = _finite_vector(self.size, 2, "table size")
        if min(size) <= 0:
            raise InputError(f"table size must be positive [m], got {size}")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "center", _finite_vector(self.center, 2, "table center"))
        t = _finite_vector([self.thickness], 1, "table thickness")[0]
        if t <= 0:
            raise InputError(f"table thickness must be positive [m], got {t}")
        object.__setattr__(self, "thickness", t)

    def as_obstacle(self) -> Obstacle:
        """The table as a box obstacle named ``table``."""
        cx, cy = self.center
        return Obstacle(
            "table",
            "box",
            (self.size[0], self.size[1], self.thickness),
            (cx, cy, self.top_z - self.thickness / 2),
        )


@dataclass(frozen=True)
class Obstacle:
    """A box or a vertical-by-default cylinder in the robot base frame.

    Attributes:
        name: unique name; error messages and reports use it.
        shape: "box" or "cylinder".
        size: box: full edge lengths (x, y, z) [m]; cylinder: (radius, height) [m], the
            cylinder's axis along its local z.
        position: (3,) centre in the base frame [m].
        rpy: (3,) orientation, roll-pitch-yaw about fixed X, Y, Z [rad].
        role: "obstacle", or "workpiece" for the part being grasped: the gripper (the
            bodies from the wrist_roll link on) may touch a workpiece at the goal, on the
            straight approach, in the dwell and on the retreat
            (:data:`~planner.trajectory.assembly.CONTACT_PHASES`), and must keep the
            clearance from it everywhere else; the rest of the arm always.
    """

    name: str
    shape: ObstacleShape
    size: tuple[float, ...]
    position: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    role: ObstacleRole = "obstacle"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InputError(f"an obstacle needs a non-empty name, got {self.name!r}")
        if self.shape not in ("box", "cylinder"):
            raise InputError(
                f"obstacle {self.name!r}: shape must be 'box' or 'cylinder', got {self.shape!r}"
            )
        n = 3 if self.shape == "box" else 2
        what = "size (x, y, z) [m]" if self.shape == "box" else "size (radius, height) [m]"
        size = _finite_vector(self.size, n, f"obstacle {self.name!r} {what}")
        if min(size) <= 0:
            raise InputError(f"obstacle {self.name!r}: {what} must be positive, got {size}")
        object.__setattr__(self, "size", size)
        object.__setattr__(
            self, "position", _finite_vector(self.position, 3, f"obstacle {self.name!r} position")
        )
        object.__setattr__(self, "rpy", _finite_vector(self.rpy, 3, f"obstacle {self.name!r} rpy"))
        if self.role not in ("obstacle", "workpiece"):
            raise InputError(
                f"obstacle {self.name!r}: role must be 'obstacle' or 'workpiece', got {self.role!r}"
            )

    @property
    def T_base_obstacle(self) -> np.ndarray:
        """(4, 4) pose of the obstacle's centre frame in the base frame."""
        T = np.eye(4)
        T[:3, :3] = rpy_to_matrix(self.rpy)
        T[:3, 3] = self.position
        return T

    @classmethod
    def box(cls, name: str, size, position, rpy=(0.0, 0.0, 0.0), role: ObstacleRole = "obstacle"):
        return cls(name, "box", tuple(size), tuple(position), tuple(rpy), role)

    @classmethod
    def cylinder(
        cls, name: str, radius: float, height: float, position, rpy=(0.0, 0.0, 0.0), role="obstacle"
    ):
        return cls(name, "cylinder", (radius, height), tuple(position), tuple(rpy), role)


@dataclass(frozen=True)
class Scene:
    """A table (optional) and obstacles around the arm, all in the robot base frame.

    Attributes:
        table: the table, or None for an arm in free space.
        obstacles: boxes and cylinders, names unique and different from ``table``.
    """

    table: Table | None = field(default_factory=Table)
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        obstacles = tuple(self.obstacles)
        for o in obstacles:
            if not isinstance(o, Obstacle):
                raise InputError(f"scene obstacles must be Obstacle objects, got {o!r}")
        names = [o.name for o in obstacles] + (["table"] if self.table is not None else [])
        seen: set[str] = set()
        for n in names:
            if n in seen:
                raise InputError(f"scene object name {n!r} is used twice; names must be unique")
            seen.add(n)
        object.__setattr__(self, "obstacles", obstacles)

    def objects(self) -> tuple[Obstacle, ...]:
        """The table (as a box) and the obstacles, in that order."""
        head = (self.table.as_obstacle(),) if self.table is not None else ()
        return head + self.obstacles

    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects())

    def with_obstacles(self, *extra: Obstacle) -> Scene:
        return Scene(self.table, self.obstacles + tuple(extra))
