"""Problem files: a task for the arm, declared in TOML and validated into frozen objects.

A problem names a robot, optional joint-limit overrides, one or more targets (a point, the
set of approach axes the task accepts, and tolerances), the workpieces whose frames the
targets may be given in, and the scene around them (table, obstacles, turntable, mobile
base). ``problems/README.md`` documents the format with an annotated example.

Building and solving stay apart: :func:`load_problem` only reads and validates,
:func:`resolve_targets` turns the targets into numpy vectors in the robot base frame, and
the solvers (``planner check``, placement, trajectories) take those.

Frames:

- ``base``: the robot base frame (the frame of the chain's base body). For the built-in
  fixed arms: x forward, y left, z up from the base plate, which stands on the table
  (table surface at z = 0).
- ``world``: the model's world frame. For the built-in fixed arms it is the base frame;
  for LeKiwi it is the floor frame in which ``scene.mobile_base`` gives the base pose.
  Workpiece poses, the table, the turntable and (by default) obstacles are in this frame.
- a workpiece name: the frame of that workpiece, at (x, y, z) with yaw ``yaw_deg`` about
  the vertical in the world.

Every error is a :class:`~planner.errors.ProblemFileError` with one line naming the file,
the key path and what was expected, e.g.
``problems/x.toml: targets[1].approach.axis: must not be the zero vector``.
"""

from __future__ import annotations

import math
import re
import sys
import warnings
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from planner.errors import InputError
from planner.io import path_kind
from planner.model import (
    BUILTIN_ROBOTS,
    JOINT_ROLES,
    MAX_WORLD_DISTANCE_M,
    ConventionNote,
    millimetres_hint,
    resolve_robot_name,
    unknown_robot_hint,
)
from planner.problem.polygon import MAX_POLYGON_VERTICES, point_in_polygon, validate_polygon

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - exercised on 3.10 only
    pass

from planner.problem.messages import show_value, suggest
from planner.problem.poses import angle_deg, planar_pose, rpy_matrix

__all__ = [
    "APPROACH_KINDS",
    "fix_kinds",
    "MAX_OBSTACLES",
    "MAX_TARGETS",
    "MIN_POSITIVE",
    "MIN_TOLERANCE_DEG",
    "MIN_TOLERANCE_MM",
    "Approach",
    "HeldByHelper",
    "HelperArm",
    "HelperBase",
    "MobileBase",
    "Obstacle",
    "OdometryStd",
    "Placement",
    "Problem",
    "RobotSpec",
    "Scene",
    "Table",
    "Target",
    "Turntable",
    "Workpiece",
]

APPROACH_KINDS = ("axis", "axis_free_roll", "vertical_any_yaw", "symmetric", "cone")
"""The kinds of approach set a target may require."""

RESERVED_FRAMES = ("base", "world")
MAX_FILE_BYTES = 1_000_000  # a problem file is at most this many bytes
_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")  # used with fullmatch: no "\n" at the end
_JAW_PERPENDICULAR_TOL_DEG = 2.0
_PARALLEL_TOL_DEG = 1.0
_DOWN = np.array([0.0, 0.0, -1.0])


# --------------------------------------------------------------------------- errors


def _fail(message: str, *at: str | int) -> PydanticCustomError:
    """An error for a validator to raise; ``at`` is the key path below the current table."""
    return PydanticCustomError("problem", "{message}", {"message": message, "at": at})


# --------------------------------------------------------------------------- field types


def _array_of(n: int, what: str):
    def check(v: Any) -> Any:
        if not isinstance(v, (list, tuple)):
            raise _fail(f"expected {what}, got {show_value(v)}")
        if len(v) != n:
            raise _fail(f"expected {what}, got {len(v)} value{'s' if len(v) != 1 else ''}")
        return v

    return BeforeValidator(check)


def _array(what: str):
    def check(v: Any) -> Any:
        if not isinstance(v, (list, tuple)):
            raise _fail(f"expected {what}, got {show_value(v)}")
        return v

    return BeforeValidator(check)


def _unit(v: tuple[float, float, float]) -> tuple[float, float, float]:
    n = math.sqrt(sum(c * c for c in v))
    if n < 1e-9:
        raise _fail("must not be the zero vector: a direction needs a non-zero length")
    return (v[0] / n, v[1] / n, v[2] / n)


def _increasing(v: tuple[float, float]) -> tuple[float, float]:
    if not v[0] < v[1]:
        raise _fail(f"expected [min, max] with min < max, got [{v[0]:g}, {v[1]:g}]")
    return v


def _polygon(v: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
    try:
        ccw = validate_polygon(v)
    except InputError as exc:
        raise _fail(str(exc)) from None
    return tuple((float(x), float(y)) for x, y in ccw)


MAX_NAME_LENGTH = 100
"""Most characters of a name (target, workpiece, obstacle, ...): names are printed in
tables and wrapped lines, whose layout of one unbreakable word grew with the square of its
length (a name of 40,000 letters took 32 s to print)."""


def _name(v: str) -> str:
    if len(v) > MAX_NAME_LENGTH:
        raise _fail(
            f"a name is at most {MAX_NAME_LENGTH} characters, got one of {len(v):,} "
            f"({show_value(v)})"
        )
    if not _NAME_RE.fullmatch(v):
        raise _fail(f"expected a name of letters, digits, '_', '-' or '.', got {show_value(v)}")
    return v


_MAX_MAGNITUDE = 1e6
"""Largest size of any number in a problem file (metres, millimetres, degrees): beyond it
the arithmetic of the solvers overflows (a workpiece at x = 1e300 gave inf errors)."""


def _sane(v: float) -> float:
    if abs(v) > _MAX_MAGNITUDE:
        raise _fail(
            f"{show_value(v)} is too large: numbers in a problem file (metres, millimetres, "
            f"degrees) are at most {_MAX_MAGNITUDE:g} in size"
        )
    return v


MAX_TARGETS = 100
"""Most targets a problem file may hold (``planner check`` solves each: about 50 ms)."""
MAX_OBSTACLES = 200
"""Most obstacles a problem file may hold (each is a collision body of the trajectory)."""
MIN_POSITIVE = 1e-6
"""Smallest value of a number that must be positive (a length [m], a radius): smaller ones
(5e-324, say) underflow the solvers' arithmetic into NaN."""
MIN_TOLERANCE_DEG = 1e-3
"""Smallest approach tolerance [deg] a target may ask for (the solvers converge to about
1e-6 deg; a tolerance of 5e-324 gave NaN warnings from the NLP)."""
MIN_TOLERANCE_MM = 1e-3
"""Smallest position tolerance [mm] a target may ask for (1 micrometre)."""

Finite = Annotated[float, Strict(), AllowInfNan(False), AfterValidator(_sane)]
Positive = Annotated[Finite, Field(ge=MIN_POSITIVE)]
NonNegative = Annotated[Finite, Field(ge=0)]
Text = Annotated[str, Strict()]
Name = Annotated[str, Strict(), AfterValidator(_name)]
Vec3 = Annotated[tuple[Finite, Finite, Finite], _array_of(3, "3 numbers [x, y, z]")]
PositiveVec3 = Annotated[
    tuple[Positive, Positive, Positive], _array_of(3, "3 positive numbers [x, y, z]")
]
Direction = Annotated[
    tuple[Finite, Finite, Finite],
    _array_of(3, "a direction of 3 numbers [x, y, z]"),
    AfterValidator(_unit),
]
XY = Annotated[tuple[Finite, Finite], _array_of(2, "2 numbers [x, y]")]
Range = Annotated[
    tuple[Finite, Finite], _array_of(2, "2 numbers [min, max]"), AfterValidator(_increasing)
]


def _polygon_size(v: Any) -> Any:
    if isinstance(v, (list, tuple)) and len(v) > MAX_POLYGON_VERTICES + 1:
        raise _fail(f"a polygon has at most {MAX_POLYGON_VERTICES} vertices, got {len(v)}")
    return v


Polygon = Annotated[
    tuple[XY, ...],
    BeforeValidator(_polygon_size),
    _array("a polygon: an array of [x, y] vertices"),
    AfterValidator(_polygon),
]
"""A simple polygon, stored counter-clockwise without a repeated closing vertex [m]."""

MAX_PLACEMENT_VERTICES = 64
"""Vertices of one placement polygon at most (a placement region, a keep-out, a
footprint): the placement cuts each into convex pieces and runs programs per piece."""
MAX_KEEP_OUTS = 1000
"""Keep-outs of one placement table or mobile base at most."""
MAX_KEEP_OUT_VERTICES = 8000
"""Vertices of all the keep-outs of one placement table or mobile base at most."""


def _at_most(n: int, what: str):
    def check(v: Any) -> Any:
        if isinstance(v, (list, tuple)) and len(v) > n:
            raise _fail(f"has {len(v)} {what}; a placement takes at most {n}")
        return v

    return BeforeValidator(check)


def _keep_out_vertices(v: tuple) -> tuple:
    total = sum(len(K) for K in v)
    if total > MAX_KEEP_OUT_VERTICES:
        raise _fail(
            f"have {total} vertices in all; a placement takes at most {MAX_KEEP_OUT_VERTICES}"
        )
    return v


PlacementPolygon = Annotated[Polygon, _at_most(MAX_PLACEMENT_VERTICES, "vertices")]
"""A polygon a placement uses: at most MAX_PLACEMENT_VERTICES vertices."""
KeepOuts = Annotated[
    tuple[PlacementPolygon, ...],
    _at_most(MAX_KEEP_OUTS, "keep-outs"),
    AfterValidator(_keep_out_vertices),
]
"""Keep-out polygons: at most MAX_KEEP_OUTS, MAX_KEEP_OUT_VERTICES vertices in all."""


MAX_ERROR_DEG = 180.0
"""Largest placement or grasp yaw error [deg] (``error_deg``): a half turn is already
any yaw at all."""
MAX_ODOMETRY_MM = 1000.0
"""Largest odometry standard deviation in x or y [mm] (and per metre driven): a metre,
beyond which the base has no idea where it stands."""
MAX_ODOMETRY_DEG = 90.0
"""Largest odometry standard deviation in yaw [deg] (and per metre driven, per radian
turned): a quarter turn, beyond which the heading is unknown."""

MAX_ERROR_MM = 500.0
"""Largest placement or grasp position error [mm] (``error_mm``): half a metre, beyond
which the part could be anywhere within the arm's reach."""
MAX_HELPER_M = 5.0
"""Farthest a helper arm's base, or its grasp point on a part, may lie [m]: beyond it the
numbers were most likely given in millimetres."""

ErrorDeg = Annotated[NonNegative, Field(le=MAX_ERROR_DEG)]
ErrorMm = Annotated[NonNegative, Field(le=MAX_ERROR_MM)]
OdometryMm = Annotated[NonNegative, Field(le=MAX_ODOMETRY_MM)]
OdometryDeg = Annotated[NonNegative, Field(le=MAX_ODOMETRY_DEG)]


class _Table(BaseModel):
    """A TOML table: frozen, and unknown keys are rejected with a suggestion."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            allowed = [f.alias or n for n, f in cls.model_fields.items()]
            for key in data:
                if key not in allowed:
                    raise PydanticCustomError(
                        "unknown_key",
                        "{message}",
                        {
                            "message": f"unknown key{suggest(key, allowed)}; "
                            f"keys here: {', '.join(allowed)}",
                            "at": (key,),
                        },
                    )
        return data


def _deg_in_range(value_deg: float, lo: float, hi: float) -> bool:
    """True when the angle lies in [lo, hi] [deg], up to whole turns."""
    k = math.ceil((lo - value_deg) / 360.0 - 1e-12)
    return value_deg + 360.0 * k <= hi + 1e-9


# --------------------------------------------------------------------------- schema


class Approach(_Table):
    """The set of approach axes a target accepts, in the target's frame.

    The approach axis is the unit direction the gripper travels along into the part at
    contact (the tool frame's z axis). Vectors are normalised when read.

    Kinds:
        axis: exactly ``axis``; with ``jaw``, also the jaw line (the direction the two
            fingertips close along; its sign does not matter), which fixes the roll.
            Without ``jaw`` the roll is free.
        axis_free_roll: exactly ``axis``, any roll about it.
        vertical_any_yaw: straight down, (0, 0, -1) in the world, any jaw yaw.
        symmetric: the part is symmetric about ``about``: the accepted poses are the
            reference pose (``axis``, and ``jaw`` if given) turned about ``about`` by any
            angle, so every axis at the same angle from ``about`` as ``axis``.
        cone: any axis within ``half_angle_deg`` of ``axis``, any roll.
    """

    kind: Literal["axis", "axis_free_roll", "vertical_any_yaw", "symmetric", "cone"] = Field(
        description="one of " + ", ".join(APPROACH_KINDS)
    )
    axis: Direction | None = Field(
        None, description="the approach direction [x, y, z] the gripper travels into the part"
    )
    jaw: Direction | None = Field(
        None, description="the jaw closing direction [x, y, z], perpendicular to axis"
    )
    about: Direction | None = Field(None, description="the symmetry axis [x, y, z] of the part")
    half_angle_deg: Annotated[Finite, Field(ge=MIN_TOLERANCE_DEG, lt=180)] | None = Field(
        None,
        description=f"the cone's half angle in degrees, {MIN_TOLERANCE_DEG:g} <= half_angle_deg < 180",
    )

    @model_validator(mode="after")
    def _per_kind(self) -> Approach:
        needs = {
            "axis": ("axis",),
            "axis_free_roll": ("axis",),
            "vertical_any_yaw": (),
            "symmetric": ("axis", "about"),
            "cone": ("axis", "half_angle_deg"),
        }[self.kind]
        takes = {
            "axis": ("axis", "jaw"),
            "axis_free_roll": ("axis",),
            "vertical_any_yaw": (),
            "symmetric": ("axis", "about", "jaw"),
            "cone": ("axis", "half_angle_deg"),
        }[self.kind]
        for key in ("axis", "jaw", "about", "half_angle_deg"):
            given = getattr(self, key) is not None
            if key in needs and not given:
                raise _fail(
                    f"missing; approach kind {self.kind!r} needs {' and '.join(needs)}", key
                )
            if given and key not in takes:
                extra = (
                    " (it is always straight down; use kind = 'axis' for another direction)"
                    if self.kind == "vertical_any_yaw"
                    else ""
                )
                uses = ", ".join(takes) if takes else "nothing else"
                raise _fail(
                    f"not used by approach kind {self.kind!r}, which takes {uses}{extra}", key
                )
        if self.jaw is not None and self.axis is not None:
            off = abs(90.0 - angle_deg(self.axis, self.jaw))
            if off > _JAW_PERPENDICULAR_TOL_DEG:
                raise _fail(
                    f"must be perpendicular to axis (within {_JAW_PERPENDICULAR_TOL_DEG:g} "
                    f"deg); it is {off:.1f} deg off",
                    "jaw",
                )
        if self.kind == "symmetric" and self.axis is not None and self.about is not None:
            a = angle_deg(self.axis, self.about)
            if a < _PARALLEL_TOL_DEG or a > 180.0 - _PARALLEL_TOL_DEG:
                raise _fail(
                    "is parallel to about, so the set is a single axis; "
                    "use kind = 'axis_free_roll' instead",
                    "axis",
                )
        return self


class Target(_Table):
    """A grasp or contact target: a tool point, the approach set and the tolerances."""

    name: Name = Field(description="a name for the target")
    point: Vec3 = Field(description="the tool point [x, y, z] in metres, in `frame`")
    frame: Name = Field(
        "base", description="the frame of point and approach: base, world or a workpiece name"
    )
    approach: Approach = Field(description='an approach table such as {kind = "vertical_any_yaw"}')
    tolerance_deg: Annotated[Finite, Field(ge=MIN_TOLERANCE_DEG, lt=180)] = Field(
        description=f"the approach-axis tolerance in degrees, {MIN_TOLERANCE_DEG:g} <= "
        "tolerance_deg < 180"
    )
    tolerance_mm: Annotated[Finite, Field(ge=MIN_TOLERANCE_MM)] = Field(
        description=f"the position tolerance in millimetres, >= {MIN_TOLERANCE_MM:g}"
    )
    action: Literal["grasp", "contact"] = Field(
        "grasp",
        description="grasp (the gripper closes on the part) or contact (push, turn, wipe)",
    )
    description: Text = ""


class Placement(_Table):
    """Where a workpiece may be moved to (filled in by the placement optimiser)."""

    region: PlacementPolygon = Field(
        description="a polygon of [x, y] vertices in metres (world) for the workpiece origin"
    )
    keep_outs: KeepOuts = Field(
        (), description="polygons [m] (world) that the workpiece footprint must stay out of"
    )
    yaw_range_deg: Range | None = Field(
        None, description="the allowed yaw [min, max] in degrees (any yaw if absent)"
    )
    error_mm: ErrorMm = Field(
        0.0, description=f"the placement error in millimetres, 0 to {MAX_ERROR_MM:g}"
    )
    error_deg: ErrorDeg = Field(
        0.0, description=f"the placement yaw error in degrees, 0 to {MAX_ERROR_DEG:g}"
    )

    @field_validator("yaw_range_deg")
    @classmethod
    def _span(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        if v is not None and v[1] - v[0] > 360.0 + 1e-9:
            raise _fail(f"spans {v[1] - v[0]:g} deg; a range covers at most 360 deg")
        return v


class HeldByHelper(_Table):
    """How a workpiece sits in the helper arm's gripper, in the workpiece frame.

    The workpiece's pose in the world is then ``T_world_helper_tool @ T_tool_workpiece``,
    with the tool frame at ``point``, its z axis along ``approach`` and its x axis (the jaw
    line) along ``jaw``.
    """

    point: Vec3 = Field(description="the helper's tool point [x, y, z] in metres, workpiece frame")
    approach: Direction = Field(
        description="the helper's approach axis [x, y, z] in the workpiece frame"
    )
    jaw: Direction = Field(
        description="the helper's jaw line [x, y, z] in the workpiece frame, perpendicular "
        "to approach"
    )
    error_mm: ErrorMm = Field(
        0.0,
        description="how far the part may sit off the stated grasp, in millimetres, 0 to "
        f"{MAX_ERROR_MM:g}",
    )
    error_deg: ErrorDeg = Field(
        0.0,
        description="how far the part may be turned off the stated grasp, in degrees, "
        f"0 to {MAX_ERROR_DEG:g}",
    )

    @field_validator("point")
    @classmethod
    def _near(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        _within_helper_reach(v, "the grasp point", "the part's origin")
        return v

    def T_part_tool(self, jaw_sign: float = 1.0) -> np.ndarray:
        """(4, 4) the helper's tool frame in the workpiece frame: origin at ``point``, z along
        ``approach``, x along ``jaw`` (times ``jaw_sign``: the jaw line has no sign, and -1
        gives the other way the part can sit), made exactly perpendicular to z."""
        z = np.array(self.approach, dtype=float)
        z /= np.linalg.norm(z)
        x = float(jaw_sign) * np.array(self.jaw, dtype=float)
        x -= (x @ z) * z
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = self.point
        return T

    @model_validator(mode="after")
    def _jaw_perpendicular(self) -> HeldByHelper:
        off = abs(90.0 - angle_deg(self.approach, self.jaw))
        if off > _JAW_PERPENDICULAR_TOL_DEG:
            raise _fail(
                f"must be perpendicular to approach (within {_JAW_PERPENDICULAR_TOL_DEG:g} "
                f"deg); it is {off:.1f} deg off",
                "jaw",
            )
        return self


class Workpiece(_Table):
    """A part or fixture on the table; targets may be given in its frame."""

    x: Finite | None = Field(
        None, description="the current x of the workpiece origin in metres (world)"
    )
    y: Finite | None = Field(
        None, description="the current y of the workpiece origin in metres (world)"
    )
    yaw_deg: Finite = Field(0.0, description="the current yaw about the vertical in degrees")
    z: Finite | None = Field(
        None, description="the height of the origin in metres (default: the table height)"
    )
    footprint: PlacementPolygon | None = Field(
        None, description="the outline [m] in the workpiece frame (default: its origin only)"
    )
    placement: Placement | None = None
    held_by_helper: HeldByHelper | None = None
    description: Text = ""

    @model_validator(mode="after")
    def _current_pose_allowed(self) -> Workpiece:
        if self.held_by_helper is not None:
            for key in ("x", "y", "z", "footprint"):
                if getattr(self, key) is not None:
                    raise _fail(
                        "not used by a workpiece held by the helper arm: its pose comes from "
                        "the helper's configuration and the grasp",
                        key,
                    )
            if self.yaw_deg != 0.0:
                raise _fail(
                    "not used by a workpiece held by the helper arm: its pose comes from "
                    "the helper's configuration and the grasp",
                    "yaw_deg",
                )
            if self.placement is not None:
                raise _fail(
                    "a workpiece held by the helper arm cannot also have a placement table; "
                    "give one or the other",
                    "placement",
                )
            return self
        for key in ("x", "y"):
            if getattr(self, key) is None:
                raise _fail(
                    f"missing required key; expected the current {key} of the workpiece origin "
                    "in metres (world), or a held_by_helper table",
                    key,
                )
        p = self.placement
        if p is None:
            return self
        if not point_in_polygon((self.x, self.y), np.array(p.region)):
            raise _fail(
                f"does not contain the workpiece's current position "
                f"({self.x:g}, {self.y:g}); the region must include where it stands now",
                "placement",
                "region",
            )
        if p.yaw_range_deg is not None and not _deg_in_range(self.yaw_deg, *p.yaw_range_deg):
            lo, hi = p.yaw_range_deg
            raise _fail(
                f"[{lo:g}, {hi:g}] does not contain the current yaw_deg {self.yaw_deg:g}",
                "placement",
                "yaw_range_deg",
            )
        return self


_SCENE_FAR_M = 10.0
"""[m] A point of the scene (a table-region vertex, the turntable's centre, an obstacle's
centre in its frame) farther than this from its origin is refused (millimetres, most
likely: a table region of [[-100, -450], [600, -450], ...] was a table 700 m long)."""
_ROOM_M = 10.0
"""[m] A length of the scene (an obstacle's, the turntable's diameter) above this is
refused (millimetres, most likely)."""


def _room_sized(values: tuple[float, ...], bound_m: float, key: str) -> None:
    """A one-line error, at ``key``, for lengths [m] above ``bound_m``."""
    if values and max(values) > bound_m:
        shown = " ".join(f"{x:g}" for x in values)
        metres = " ".join(f"{x / 1000:g}" for x in values)
        raise _fail(
            f"{shown} m is larger than a room (at most {bound_m:g} m here); lengths are in "
            f"metres: are these millimetres? ({metres} in metres)",
            key,
        )


def _region_in_metres(region, bound_m: float) -> None:
    """A one-line error, at ``region``, for a vertex [m] farther than ``bound_m`` from the
    world origin (millimetres, most likely)."""
    for i, v in enumerate(region or ()):
        far = millimetres_hint(
            v, math.hypot(*v), f"vertex {i}", origin="the world origin", bound_m=bound_m
        )
        if far is not None:
            raise _fail(far, "region")


class Table(_Table):
    """The table top: a horizontal surface at ``height`` in the world."""

    height: Finite = Field(0.0, description="the z of the table surface in metres (world)")
    region: Polygon | None = Field(
        None, description="the outline of the table top, [x, y] vertices in metres (world)"
    )

    @model_validator(mode="after")
    def _in_metres(self) -> Table:
        _region_in_metres(self.region, _SCENE_FAR_M)
        return self


class Obstacle(_Table):
    """A box or cylinder the arm must not touch, named so that reports can say which."""

    name: Name = Field(description="a name for the obstacle")
    shape: Literal["box", "cylinder"] = Field(description="box or cylinder")
    position: Vec3 = Field(description="the centre [x, y, z] in metres, in `frame`")
    rpy_deg: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="the orientation [roll, pitch, yaw] in degrees (URDF convention)",
    )
    frame: Name = Field(
        "world", description="the frame of position and rpy_deg: world, base or a workpiece"
    )
    size: PositiveVec3 | None = Field(
        None, description="the box's full lengths [x, y, z] in metres"
    )
    radius: Positive | None = Field(None, description="the cylinder's radius in metres")
    length: Positive | None = Field(
        None, description="the cylinder's full length along its z axis in metres"
    )

    @model_validator(mode="after")
    def _per_shape(self) -> Obstacle:
        needs = {"box": ("size",), "cylinder": ("radius", "length")}[self.shape]
        for key in ("size", "radius", "length"):
            given = getattr(self, key) is not None
            if key in needs and not given:
                raise _fail(f"missing; a {self.shape} needs {' and '.join(needs)}", key)
            if given and key not in needs:
                raise _fail(f"not used by a {self.shape}, which takes {', '.join(needs)}", key)
        # millimetres for metres: an obstacle that far away or that big is in no arm's way
        # (and would be silently ignored, or fill the room)
        far = millimetres_hint(
            self.position,
            math.sqrt(sum(v * v for v in self.position)),
            "the centre",
            origin="the origin of its frame",
            bound_m=_SCENE_FAR_M,
        )
        if far is not None:
            raise _fail(far, "position")
        for key in ("size", "radius", "length"):
            v = getattr(self, key)
            values = () if v is None else (v if isinstance(v, tuple) else (v,))
            _room_sized(values, _ROOM_M, key)
        return self

    def T_frame_obstacle(self) -> np.ndarray:
        """(4, 4) pose of the obstacle (centre, its own axes) in its ``frame``."""
        T = np.eye(4)
        T[:3, :3] = rpy_matrix(*(math.radians(a) for a in self.rpy_deg))
        T[:3, 3] = self.position
        return T


class Turntable(_Table):
    """A turntable on the table that carries workpieces about a vertical axis."""

    centre: XY = Field(description="the centre [x, y] of the turntable in metres (world)")
    radius: Positive = Field(description="the radius of the turntable top in metres")
    height: Finite | None = Field(
        None, description="the z of the top surface in metres (default: the table height)"
    )
    angle_deg: Finite = Field(0.0, description="the angle it shows now, in degrees")
    range_deg: Range = Field(
        (-180.0, 180.0), description="the angles it may be turned to [min, max] in degrees"
    )
    carries: tuple[Name, ...] = Field(
        min_length=1, description="the names of the workpieces standing on it"
    )

    @model_validator(mode="after")
    def _angle_in_range(self) -> Turntable:
        far = millimetres_hint(
            self.centre,
            math.hypot(*self.centre),
            "the centre",
            origin="the world origin",
            bound_m=_SCENE_FAR_M,
        )
        if far is not None:
            raise _fail(far, "centre")
        _room_sized((self.radius,), 0.5 * _ROOM_M, "radius")
        lo, hi = self.range_deg
        if hi - lo > 360.0 + 1e-9:
            raise _fail(f"spans {hi - lo:g} deg; a range covers at most 360 deg", "range_deg")
        if not lo - 1e-9 <= self.angle_deg <= hi + 1e-9:
            raise _fail(
                f"{self.angle_deg:g} deg is outside range_deg [{lo:g}, {hi:g}]", "angle_deg"
            )
        return self

    def carry(self, x: float, y: float, yaw: float, angle_deg: float) -> tuple[float, float, float]:
        """Where a carried pose (x [m], y [m], yaw [rad]), as it stands now, goes when the
        turntable is turned from ``angle_deg`` now to ``angle_deg`` given [deg]."""
        d = math.radians(angle_deg - self.angle_deg)
        cx, cy = self.centre
        c, s = math.cos(d), math.sin(d)
        return (cx + c * (x - cx) - s * (y - cy), cy + s * (x - cx) + c * (y - cy), yaw + d)


class OdometryStd(_Table):
    """Standard deviations of the mobile base's pose error after driving, each from 0 to
    :data:`MAX_ODOMETRY_MM` (lengths) or :data:`MAX_ODOMETRY_DEG` (yaw)."""

    x_mm: OdometryMm = Field(
        0.0, description=f"the standard deviation in x, mm, 0 to {MAX_ODOMETRY_MM:g}"
    )
    y_mm: OdometryMm = Field(
        0.0, description=f"the standard deviation in y, mm, 0 to {MAX_ODOMETRY_MM:g}"
    )
    yaw_deg: OdometryDeg = Field(
        0.0, description=f"the standard deviation in yaw, deg, 0 to {MAX_ODOMETRY_DEG:g}"
    )
    mm_per_m: OdometryMm = Field(
        0.0,
        description="added standard deviation in x and in y per metre driven, mm, "
        f"0 to {MAX_ODOMETRY_MM:g}",
    )
    yaw_deg_per_m: OdometryDeg = Field(
        0.0,
        description="added standard deviation in yaw per metre driven, deg, "
        f"0 to {MAX_ODOMETRY_DEG:g}",
    )
    yaw_deg_per_rad: OdometryDeg = Field(
        0.0,
        description="added standard deviation in yaw per radian turned, deg, "
        f"0 to {MAX_ODOMETRY_DEG:g}",
    )

    def for_drive(self, distance_m: float, turn_rad: float) -> tuple[float, float, float]:
        """(x [m], y [m], yaw [rad]) standard deviations after a drive of ``distance_m``
        along the path that turns the base by ``turn_rad`` in all: each constant part and
        its drift (linear in the distance and the turn) added in quadrature,
        ``s_x = sqrt(x_mm^2 + (mm_per_m d)^2)`` (y alike) and
        ``s_yaw = sqrt(yaw_deg^2 + (yaw_deg_per_m d)^2 + (yaw_deg_per_rad |turn|)^2)``."""
        d, t = abs(float(distance_m)), abs(float(turn_rad))
        sx = math.hypot(self.x_mm, self.mm_per_m * d) / 1000.0
        sy = math.hypot(self.y_mm, self.mm_per_m * d) / 1000.0
        syaw = math.hypot(self.yaw_deg, self.yaw_deg_per_m * d, self.yaw_deg_per_rad * t)
        return sx, sy, math.radians(syaw)


class MobileBase(_Table):
    """The LeKiwi base: where it stands now and where it may drive."""

    x: Finite = Field(0.0, description="the current x of the base centre in metres (world)")
    y: Finite = Field(0.0, description="the current y of the base centre in metres (world)")
    yaw_deg: Finite = Field(0.0, description="the current heading in degrees (world)")
    region: PlacementPolygon | None = Field(
        None, description="the floor area [m] (world) the base centre may drive in"
    )
    keep_outs: KeepOuts = Field(
        (), description="floor polygons [m] (world) the base footprint must stay out of"
    )
    odometry_std: OdometryStd | None = None

    @model_validator(mode="after")
    def _current_pose_allowed(self) -> MobileBase:
        far = millimetres_hint(
            (self.x, self.y),
            math.hypot(self.x, self.y),
            "the base's position",
            origin="the world origin",
            bound_m=MAX_WORLD_DISTANCE_M,
        )
        if far is not None:  # (383, 280) was blamed on the region
            raise _fail(far, "x")
        _region_in_metres(self.region, MAX_WORLD_DISTANCE_M)
        if self.region is not None and not point_in_polygon(
            (self.x, self.y), np.array(self.region)
        ):
            raise _fail(
                f"does not contain the base's current position ({self.x:g}, {self.y:g})",
                "region",
            )
        return self


class Scene(_Table):
    """Everything around the arm. All optional; later planners read what they need."""

    table: Table | None = None
    obstacles: tuple[Obstacle, ...] = Field(
        (),
        max_length=MAX_OBSTACLES,
        description=f"[[scene.obstacles]] tables (at most {MAX_OBSTACLES})",
    )
    turntable: Turntable | None = None
    mobile_base: MobileBase | None = None


class HelperBase(_Table):
    """Where the helper arm's base stands, in the working arm's base frame."""

    x: Finite = Field(description="the x of the helper's base in metres (working arm's base frame)")
    y: Finite = Field(description="the y of the helper's base in metres (working arm's base frame)")
    z: Finite = Field(0.0, description="the z of the helper's base in metres (default 0)")
    yaw_deg: Finite = Field(0.0, description="the helper base's heading in degrees")

    @model_validator(mode="after")
    def _near(self) -> HelperBase:
        _within_helper_reach((self.x, self.y, self.z), "the helper's base", "the robot base")
        return self


def _within_helper_reach(v, what: str, origin: str) -> None:
    """A one-line error for a helper position farther than MAX_HELPER_M from ``origin``
    (millimetres, most likely)."""
    far = millimetres_hint(
        v, math.sqrt(sum(float(x) ** 2 for x in v)), what, origin=origin, bound_m=MAX_HELPER_M
    )
    if far is not None:
        raise _fail(far)


_FILE_KEYS = ("tool_frame", "base_frame", "tool_axis", "joint_names", "zero", "zero_offsets_deg")


class RobotSpec(_Table):
    """The robot: a built-in by name, or a user's URDF/MJCF file with its tool frame."""

    name: Text | None = Field(None, description="a built-in robot: " + ", ".join(BUILTIN_ROBOTS))
    urdf: Path | None = Field(None, description="a URDF or MJCF file, relative to the problem file")
    tool_frame: Text | None = Field(None, description="the tool site or link in urdf")
    base_frame: Text | None = Field(None, description="the base body or link in urdf")
    tool_axis: Literal["x", "y", "z", "-x", "-y", "-z"] | None = Field(
        None,
        description="the axis of tool_frame that is the approach axis: x, y, z (default), "
        "-x, -y or -z",
    )
    joint_names: dict[str, Text] | None = Field(
        None,
        description="a table {shoulder_pan = \"NAME\", ...}: the file's names of LeRobot's joints",
    )
    zero: Literal["auto", "file", "middle"] | None = Field(
        None, description="where LeRobot's zero lies in urdf: auto (default), file or middle"
    )
    zero_offsets_deg: dict[str, Finite] | None = Field(
        None,
        description="a table {joint = deg}: the file's joint angles at LeRobot's zero "
        "(q_deg = q_file_deg - offset)",
    )

    @field_validator("urdf", mode="before")
    @classmethod
    def _existing_file(cls, v: Any, info: ValidationInfo) -> Any:
        if v is None:
            return v
        if not isinstance(v, str):
            raise _fail(f"expected a path (a string), got {show_value(v)}")
        if not v.strip():  # Path("") is the problem file's own folder
            raise _fail("is empty: give the path of a URDF or MJCF file")
        base_dir = Path((info.context or {}).get("base_dir", "."))
        path = Path(v).expanduser()
        if not path.is_absolute():
            path = base_dir / path
        kind, detail = path_kind(path)
        if kind == "missing":
            raise _fail(f"no such file: {path} (paths are relative to the problem file)")
        if kind == "bad_name":
            raise _fail(f"cannot be opened: {str(path)[:200]!r} ({detail})")
        if kind != "file":
            raise _fail(f"not a regular file: {path}")
        return path

    @field_validator("name", mode="after")
    @classmethod
    def _lerobot_name(cls, v: str | None) -> str | None:
        """LeRobot's names (so101_follower) and spellings (SO-101) read as the built-in."""
        if v is None or v in BUILTIN_ROBOTS:
            return v
        builtin, note = resolve_robot_name(v)
        if builtin is None:
            return v
        warnings.warn(ConventionNote(note), stacklevel=2)
        return builtin

    @model_validator(mode="after")
    def _one_source(self) -> RobotSpec:
        if self.name is None and self.urdf is None:
            raise _fail(
                'give a built-in name (robot = "so101") or a file '
                '(robot = {urdf = "PATH", tool_frame = "NAME"})'
            )
        if self.name is not None and self.urdf is not None:
            raise _fail("give either name or urdf, not both", "urdf")
        if self.name is not None:
            if self.name not in BUILTIN_ROBOTS:
                raise _fail(
                    f"unknown robot {self.name!r}{unknown_robot_hint(self.name)}; "
                    f"built-in robots are: {', '.join(BUILTIN_ROBOTS)} "
                    "(or give {urdf = PATH, tool_frame = NAME})",
                )
            for key in _FILE_KEYS:
                if getattr(self, key) is not None:
                    raise _fail(f"goes with urdf; the built-in {self.name!r} has its own", key)
        for role in self.joint_names or {}:
            if role not in JOINT_ROLES:
                raise _fail(
                    f"{role!r} is not a LeRobot joint{suggest(role, JOINT_ROLES)}; LeRobot's "
                    f"joints are: {', '.join(JOINT_ROLES)}",
                    "joint_names",
                    role,
                )
        if self.zero is not None and self.zero_offsets_deg is not None:
            raise _fail("give zero or zero_offsets_deg, not both", "zero_offsets_deg")
        return self

    @property
    def is_builtin(self) -> bool:
        return self.name is not None


class HelperArm(_Table):
    """A second arm that holds a workpiece (``held_by_helper``) while the robot works on it.

    Attributes:
        robot: the helper's robot, as ``robot`` (a built-in name or a file table).
        side: its LeRobot bimanual prefix, "left" or "right"; the working arm takes the other.
        base: its base pose in the working arm's base frame.
        joint_limits_deg: limit overrides in LeRobot degrees, as for the working arm.
        start_deg: the helper's joint angles now, in LeRobot degrees (default: all 0).
    """

    robot: RobotSpec = Field(
        description=(
            f"a built-in robot name ({', '.join(BUILTIN_ROBOTS)}) or a table "
            "{urdf = PATH, tool_frame = NAME}"
        )
    )
    side: Literal["left", "right"] = Field(
        "left", description="the helper's LeRobot bimanual prefix: left or right"
    )
    base: HelperBase = Field(description="a table {x = ..., y = ..., yaw_deg = ...}")
    joint_limits_deg: dict[str, Range] = Field(
        default_factory=dict,
        description="a table {joint = [min_deg, max_deg]} in LeRobot degrees",
    )
    start_deg: dict[str, Finite] = Field(
        default_factory=dict,
        description="a table {joint = deg}: the helper's joint angles now (default 0)",
    )

    @field_validator("robot", mode="before")
    @classmethod
    def _name_to_table(cls, v: Any) -> Any:
        return {"name": v} if isinstance(v, str) else v

    @model_validator(mode="after")
    def _joints(self) -> HelperArm:
        if self.robot.name == "lekiwi":
            raise _fail(
                "the helper arm must be a fixed arm (so101, so100, koch or a file); "
                "the LeKiwi base is not supported as a helper",
                "robot",
            )
        if self.robot.name is not None:
            for table in ("joint_limits_deg", "start_deg"):
                for name in getattr(self, table):
                    if name not in JOINT_ROLES:
                        raise _fail(
                            f"unknown joint{suggest(name, JOINT_ROLES)}; joints are: "
                            f"{', '.join(JOINT_ROLES)}",
                            table,
                            name,
                        )
        for name, (lo, hi) in self.joint_limits_deg.items():
            if hi - lo > 360.0 + 1e-9:
                raise _fail(
                    f"spans {hi - lo:g} deg; a joint turns at most 360 deg",
                    "joint_limits_deg",
                    name,
                )
        return self


class Problem(_Table):
    """A whole problem file, validated. Load it with :func:`load_problem`.

    Attributes:
        robot: the robot to plan for.
        description: free text.
        joint_limits_deg: ``{joint: (min_deg, max_deg)}`` in LeRobot degrees, by LeRobot
            role (``shoulder_pan``...) or model joint name, replacing the model's limits.
        workpieces: named workpieces; their names are frames targets may be given in.
        targets: one or more targets, in file order.
        scene: table, obstacles, turntable, mobile base.
    """

    robot: RobotSpec = Field(
        description=(
            f"a built-in robot name ({', '.join(BUILTIN_ROBOTS)}) or a table "
            "{urdf = PATH, tool_frame = NAME}"
        )
    )
    description: Text = ""
    joint_limits_deg: dict[str, Range] = Field(
        default_factory=dict,
        description="a table {joint = [min_deg, max_deg]} in LeRobot degrees",
    )
    workpieces: dict[str, Workpiece] = Field(
        default_factory=dict, description="a table of named workpiece tables"
    )
    targets: tuple[Target, ...] = Field(
        min_length=1,
        max_length=MAX_TARGETS,
        description=f"one or more [[targets]] tables (at most {MAX_TARGETS})",
    )
    scene: Scene = Field(default_factory=Scene)
    helper_arm: HelperArm | None = None

    _source: str = PrivateAttr(default="<problem>")
    _held_pose: Any = PrivateAttr(default=None)

    @model_validator(mode="before")
    @classmethod
    def _vertex_budget(cls, data: Any) -> Any:
        """At most MAX_POLYGON_VERTICES polygon vertices in the whole file, counted before
        any polygon is checked (each check is O(n log n); the budget bounds their sum)."""
        total = 0
        for at, points in _polygons_in(data):
            total += len(points)
            if total > MAX_POLYGON_VERTICES:
                raise _fail(
                    f"the polygons of this file have more than {MAX_POLYGON_VERTICES} "
                    f"vertices in all ({total} up to here); a problem file holds at most "
                    f"{MAX_POLYGON_VERTICES}",
                    *at,
                )
        return data

    @field_validator("robot", mode="before")
    @classmethod
    def _name_to_table(cls, v: Any) -> Any:
        return {"name": v} if isinstance(v, str) else v

    @model_validator(mode="after")
    def _references(self) -> Problem:
        for name in self.workpieces:
            if name in RESERVED_FRAMES:
                raise _fail(
                    f"{name!r} is a reserved frame name; call the workpiece otherwise",
                    "workpieces",
                    name,
                )
            if not _NAME_RE.fullmatch(name):
                raise _fail(
                    "expected a name of letters, digits, '_', '-' or '.'", "workpieces", name
                )
        frames = (*RESERVED_FRAMES, *self.workpieces)
        seen: dict[str, int] = {}
        for i, t in enumerate(self.targets):
            if t.name in seen:
                raise _fail(
                    f"{t.name!r} is already the name of targets[{seen[t.name]}]",
                    "targets",
                    i,
                    "name",
                )
            seen[t.name] = i
            if t.frame not in frames:
                raise _fail(_unknown_frame(t.frame, frames), "targets", i, "frame")
        seen = {}
        for i, o in enumerate(self.scene.obstacles):
            if o.name in seen:
                raise _fail(
                    f"{o.name!r} is already the name of scene.obstacles[{seen[o.name]}]",
                    "scene",
                    "obstacles",
                    i,
                    "name",
                )
            seen[o.name] = i
            if o.frame not in frames:
                raise _fail(_unknown_frame(o.frame, frames), "scene", "obstacles", i, "frame")
        tt = self.scene.turntable
        if tt is not None:
            carried: dict[str, int] = {}
            for i, name in enumerate(tt.carries):
                if name in carried:
                    raise _fail(
                        f"{name!r} is already listed as carries[{carried[name]}]; name each "
                        "workpiece once",
                        "scene",
                        "turntable",
                        "carries",
                        i,
                    )
                carried[name] = i
                if name not in self.workpieces:
                    known = _names(self.workpieces) or "(none defined)"
                    raise _fail(
                        f"unknown workpiece {name!r}{suggest(name, tuple(self.workpieces))}; "
                        f"workpieces are: {known}",
                        "scene",
                        "turntable",
                        "carries",
                        i,
                    )
                if self.workpieces[name].placement is not None:
                    raise _fail(
                        f"workpiece {name!r} stands on the turntable, so it cannot also have "
                        "a placement table; give one or the other",
                        "scene",
                        "turntable",
                        "carries",
                        i,
                    )
        self._check_helper()
        if self.robot.name is not None:
            spec = BUILTIN_ROBOTS[self.robot.name]
            joints = (*JOINT_ROLES, *(spec.arm_prefix + r for r in JOINT_ROLES if spec.arm_prefix))
            for name, (lo, hi) in self.joint_limits_deg.items():
                if name not in joints:
                    raise _fail(
                        f"unknown joint{suggest(name, joints)}; joints are: "
                        f"{', '.join(JOINT_ROLES)}",
                        "joint_limits_deg",
                        name,
                    )
                if hi - lo > 360.0 + 1e-9:
                    raise _fail(
                        f"spans {hi - lo:g} deg; a joint turns at most 360 deg",
                        "joint_limits_deg",
                        name,
                    )
            if self.scene.mobile_base is not None and self.robot.name != "lekiwi":
                raise _fail(
                    f"robot {self.robot.name!r} has no mobile base; scene.mobile_base goes "
                    'with robot = "lekiwi"',
                    "scene",
                    "mobile_base",
                )
        return self

    def _check_helper(self) -> None:
        held = [n for n, w in self.workpieces.items() if w.held_by_helper is not None]
        if self.helper_arm is None:
            if held:
                raise _fail(
                    "a workpiece held by the helper arm needs a [helper_arm] table (its robot, "
                    "side and base)",
                    "workpieces",
                    held[0],
                    "held_by_helper",
                )
            return
        if not held:
            raise _fail(
                "no workpiece is held by it; give one a [workpieces.NAME.held_by_helper] table",
                "helper_arm",
            )
        if len(held) > 1:
            raise _fail(
                f"the helper arm holds one workpiece; {held[0]!r} is already held",
                "workpieces",
                held[1],
                "held_by_helper",
            )
        if self.robot.name == "lekiwi" or self.scene.mobile_base is not None:
            raise _fail(
                "a helper arm goes with a fixed working arm (so101, so100, koch or a file), "
                "not with the LeKiwi base",
                "helper_arm",
            )
        tt = self.scene.turntable
        if tt is not None and held[0] in tt.carries:
            raise _fail(
                f"workpiece {held[0]!r} is held by the helper arm, so it cannot also stand on "
                "the turntable; give one or the other",
                "scene",
                "turntable",
                "carries",
                tt.carries.index(held[0]),
            )
        if not any(t.frame == held[0] for t in self.targets):
            raise _fail(
                f"no target is given in the frame of the held workpiece {held[0]!r}; the "
                "helper arm moves only targets on it",
                "helper_arm",
            )

    @model_validator(mode="after")
    def _turntable_carries_within_radius(self) -> Problem:
        """What the turntable carries stands on its top: every carried workpiece's origin,
        footprint and targets lie within ``radius`` of its centre (1 um of slack)."""
        tt = self.scene.turntable
        if tt is None:
            return self
        cx, cy = tt.centre
        worst = (0.0, "")
        for name in tt.carries:
            w = self.workpieces[name]
            if w.x is None or w.y is None:  # a held workpiece: refused elsewhere
                continue
            c, s = math.cos(math.radians(w.yaw_deg)), math.sin(math.radians(w.yaw_deg))
            points = [((0.0, 0.0), f"workpiece {name!r}'s origin")]
            points += [(v, f"workpiece {name!r}'s footprint") for v in w.footprint or ()]
            points += [
                (t.point[:2], f"target {t.name!r} on workpiece {name!r}")
                for t in self.targets
                if t.frame == name
            ]
            for (px, py), what in points:
                d = math.hypot(w.x + c * px - s * py - cx, w.y + s * px + c * py - cy)
                if d > worst[0]:
                    worst = (d, what)
        d, what = worst
        if d > tt.radius + 1e-6:
            raise _fail(
                f"{1000 * tt.radius:g} mm, but {what} is {1000 * d:.1f} mm from the turntable's "
                "centre: what the turntable carries stands on its top; give its real radius "
                f"(at least {d:.4g} m), or carry the workpiece nearer the centre",
                "scene",
                "turntable",
                "radius",
            )
        return self

    @property
    def held_workpiece(self) -> str | None:
        """The name of the workpiece the helper arm holds, or None."""
        for n, w in self.workpieces.items():
            if w.held_by_helper is not None:
                return n
        return None

    # ---------------------------------------------------------------- conveniences

    @property
    def source(self) -> str:
        """The file it was loaded from, as the user named it (``<problem>`` otherwise)."""
        return self._source

    def target(self, name: str) -> Target:
        for t in self.targets:
            if t.name == name:
                return t
        raise InputError(
            f"{self.source}: no target {name!r}; targets are: "
            f"{', '.join(t.name for t in self.targets)}"
        )

    @property
    def table_height(self) -> float:
        """z of the table surface [m] in the world (0 without a table)."""
        return self.scene.table.height if self.scene.table is not None else 0.0

    def workpiece_z(self, name: str) -> float:
        """Height [m] of a workpiece's origin: its z, else the turntable top it stands on,
        else the table surface."""
        w = self.workpieces[name]
        if w.z is not None:
            return w.z
        tt = self.scene.turntable
        if tt is not None and tt.height is not None and name in tt.carries:
            return tt.height
        return self.table_height

    def T_world_frame(
        self,
        frame: str,
        T_world_base: np.ndarray,
        pose: tuple[float, float, float] | None = None,
    ) -> np.ndarray:
        """(4, 4) pose in the world of a frame positions may be given in: ``world``, the
        robot's ``base`` (at ``T_world_base``) or a workpiece (:meth:`T_world_workpiece`,
        at ``pose`` when given)."""
        if frame == "world":
            return np.eye(4)
        if frame == "base":
            return np.array(T_world_base, dtype=float)
        return self.T_world_workpiece(frame, pose)

    def T_world_workpiece(
        self, name: str, pose: tuple[float, float, float] | None = None
    ) -> np.ndarray:
        """(4, 4) pose of a workpiece frame in the world.

        A workpiece held by the helper arm is where the helper at its start configuration
        (``helper_arm.start_deg``) holds it with the stated grasp
        (:func:`planner.problem.held.held_pose`).

        Args:
            name: the workpiece.
            pose: (x [m], y [m], yaw [rad]) to use instead of its current pose.
        """
        if name not in self.workpieces:
            raise InputError(
                f"{self.source}: no workpiece {name!r}; workpieces are: "
                f"{', '.join(self.workpieces) or '(none)'}"
            )
        w = self.workpieces[name]
        if w.held_by_helper is not None:
            if pose is not None:
                raise InputError(
                    f"{self.source}: workpiece {name!r} is held by the helper arm: its pose "
                    "comes from the helper's configuration, not from a planar pose"
                )
            if self._held_pose is None:
                from planner.problem.held import held_pose  # loads the helper's model

                self._held_pose = held_pose(self)
            return self._held_pose.copy()
        x, y, yaw = pose if pose is not None else (w.x, w.y, math.radians(w.yaw_deg))
        return planar_pose(float(x), float(y), self.workpiece_z(name), float(yaw))


def _polygons_in(data: Any):
    """(key path, vertex list) of every polygon in a raw (unvalidated) problem mapping;
    entries of the wrong type are skipped (their own validators report them)."""

    def table(d: Any, *keys: str) -> Any:
        for k in keys:
            d = d.get(k) if isinstance(d, dict) else None
        return d

    def one(at: tuple, v: Any):
        if isinstance(v, (list, tuple)):
            yield at, v

    def many(at: tuple, v: Any):
        if isinstance(v, (list, tuple)):
            for i, poly in enumerate(v):
                yield from one((*at, i), poly)

    yield from one(("scene", "table", "region"), table(data, "scene", "table", "region"))
    base = table(data, "scene", "mobile_base")
    yield from one(("scene", "mobile_base", "region"), table(base, "region"))
    yield from many(("scene", "mobile_base", "keep_outs"), table(base, "keep_outs"))
    workpieces = table(data, "workpieces")
    if isinstance(workpieces, dict):
        for name, w in workpieces.items():
            yield from one(("workpieces", name, "footprint"), table(w, "footprint"))
            yield from one(
                ("workpieces", name, "placement", "region"), table(w, "placement", "region")
            )
            yield from many(
                ("workpieces", name, "placement", "keep_outs"), table(w, "placement", "keep_outs")
            )


def _names(names, limit: int = 20) -> str:
    """At most ``limit`` names for a message, then how many more."""
    names = list(names)
    shown = ", ".join(n[:60] for n in names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _unknown_frame(name: str, frames: tuple[str, ...]) -> str:
    return f"unknown frame {name[:60]!r}{suggest(name, frames)}; frames are: {_names(frames)}"


def fix_kinds(problem: Problem) -> list[str]:
    """What the file allows moving: any of "fixture", "turntable", "base", "handover"."""
    kinds = []
    if any(w.placement is not None for w in problem.workpieces.values()):
        kinds.append("fixture")
    if problem.scene.turntable is not None:
        kinds.append("turntable")
    if problem.scene.mobile_base is not None:
        kinds.append("base")
    if problem.helper_arm is not None:
        kinds.append("handover")
    return kinds
