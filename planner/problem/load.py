"""Loading problem files: read, parse as TOML and validate into a :class:`Problem`; load
its robot with the file's limits and base pose."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import (
    ValidationError,
)

from planner.errors import (
    ConventionError,
    InputError,
    NoToolFrame,
    PlannerError,
    ProblemFileError,
    ToolAxisError,
    require_loaded,
)
from planner.io import DocumentError, check_tree, decode_utf8, parse_toml, path_kind, read_bounded
from planner.model import Robot, load_robot
from planner.problem.messages import describe_error, primary_errors
from planner.problem.schema import MAX_FILE_BYTES, Problem

__all__ = ["load_problem", "parse_problem", "require_problem", "robot_for"]


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file.

    Args:
        path: a ``.toml`` file; paths inside it (``robot.urdf``) are relative to it.

    Raises:
        InputError: ``path`` is no path (None, a number, a loaded problem).
        ProblemFileError: the file is missing, unreadable, not TOML, or not a valid
            problem; the one-line message names the file and the key.
    """
    if isinstance(path, Problem):
        raise InputError(
            f"load_problem reads a problem file's path; {path.source} is loaded already: "
            "pass the Problem itself where it is read"
        )
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(
            f"load_problem takes a problem file's path (a str or a Path), got {type(path).__name__}"
        )
    where = str(path)
    p = Path(path)
    kind, detail = path_kind(p)
    if kind == "missing":
        raise ProblemFileError(where, "", "no such file")
    if kind == "bad_name":
        raise ProblemFileError(where[:200], "", f"cannot be opened ({detail})")
    if kind != "file":
        raise ProblemFileError(where, "", "not a regular file")
    try:
        data = parse_toml(decode_utf8(read_bounded(p, MAX_FILE_BYTES, "a problem file")))
    except DocumentError as exc:
        raise ProblemFileError(where, "", str(exc)) from None
    except OSError as exc:
        raise ProblemFileError(where, "", f"cannot be read ({exc.strerror})") from None
    return parse_problem(data, source=where, base_dir=p.parent)


def _plain(v: Any) -> Any:
    """A document with numpy's scalars and arrays as Python's (what tomllib gives): a
    numpy bool was taken for the number 1 (a tolerance of 1 mm) where True is refused, an
    array point was refused where a list is read. (Called after check_tree bounds the
    nesting.)"""
    import numpy as np

    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    return v


def parse_problem(
    data: Mapping[str, Any], source: str = "<problem>", base_dir: str | Path | None = None
) -> Problem:
    """Validate a problem given as a mapping (what ``tomllib`` returns).

    Args:
        data: the parsed TOML document.
        source: the name errors are reported under.
        base_dir: the folder relative paths are resolved against (default: the current one).

    Raises:
        ProblemFileError: one line, the first thing wrong (and how many more there are);
            nesting and integer sizes are bounded as in :func:`planner.io.check_tree`.
    """
    if not isinstance(data, Mapping):  # None, a list, the TOML text itself
        raise InputError(
            f"a problem is a mapping (what tomllib.loads returns), got {type(data).__name__}; "
            "for a file or its text use load_problem or tomllib.loads"
        )
    if base_dir is not None and not isinstance(base_dir, (str, os.PathLike)):
        raise InputError(f"base_dir must be a folder's path, got {base_dir!r:.60}")
    context = {"base_dir": Path(base_dir) if base_dir is not None else Path.cwd()}
    try:
        check_tree(data)  # a document parsed elsewhere gets the same bounds
    except DocumentError as exc:
        raise ProblemFileError(source, "", str(exc)) from None
    data = _plain(data)
    try:
        problem = Problem.model_validate(dict(data), context=context)
    except ValidationError as exc:
        errors = primary_errors(exc.errors())
        key, message = describe_error(errors[0], Problem)
        if len(errors) > 1:
            message += f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
        raise ProblemFileError(source, key, message) from None
    problem._source = source
    _radian_looking_angles(problem)
    _angle_looking_axes(data, source)
    return problem


def _angle_looking_axes(data: Mapping[str, Any], source: str) -> None:
    """A :class:`~planner.model.UnitsWarning` for each target's approach direction (axis,
    jaw, about) as written that looks like angles in degrees
    (:func:`planner.model.axis_angles_hint`): ``axis = [0, 90, 0]`` was read as +y without
    a word (the file is valid: the directions are normalised)."""
    import warnings

    from planner.model import UnitsWarning, axis_angles_hint

    for i, t in enumerate(data.get("targets") or ()):
        approach = t.get("approach") if isinstance(t, Mapping) else None
        if not isinstance(approach, Mapping):
            continue
        for key in ("axis", "jaw", "about"):
            v = approach.get(key)
            if isinstance(v, (list, tuple)) and len(v) == 3:
                hint = axis_angles_hint(v, f"{source}: targets[{i}].approach.{key}")
                if hint is not None:
                    warnings.warn(UnitsWarning(hint), stacklevel=4)


def _radian_looking_angles(problem: Problem) -> None:
    """A :class:`~planner.model.UnitsWarning` for each angle of the file read in degrees
    that looks like radians (:func:`planner.model.radian_angles_hint`): every ``*_deg`` key
    that is no joint value (yaws, the turntable's range and angle, obstacle orientations,
    a cone's half angle, the targets' tolerances, placement and grasp errors, the odometry's
    yaw deviations, a robot file's zero offsets). Joint values (limits, the helper's start)
    have their own rule (:func:`planner.model.radians_hint`)."""
    import warnings

    from planner.model import UnitsWarning, radian_angles_hint

    fields: list[tuple[str, tuple[float, ...]]] = []

    def robot_offsets(spec, key: str) -> None:
        if spec.zero_offsets_deg:
            fields.append((key, tuple(spec.zero_offsets_deg.values())))

    robot_offsets(problem.robot, "robot.zero_offsets_deg")
    for i, t in enumerate(problem.targets):
        if t.approach.half_angle_deg is not None:
            fields.append((f"targets[{i}].approach.half_angle_deg", (t.approach.half_angle_deg,)))
        fields.append((f"targets[{i}].tolerance_deg", (t.tolerance_deg,)))
    for name, w in problem.workpieces.items():
        fields.append((f"workpieces.{name}.yaw_deg", (w.yaw_deg,)))
        if w.placement is not None:
            if w.placement.yaw_range_deg is not None:
                fields.append(
                    (f"workpieces.{name}.placement.yaw_range_deg", w.placement.yaw_range_deg)
                )
            fields.append((f"workpieces.{name}.placement.error_deg", (w.placement.error_deg,)))
        if w.held_by_helper is not None:
            fields.append(
                (f"workpieces.{name}.held_by_helper.error_deg", (w.held_by_helper.error_deg,))
            )
    sc = problem.scene
    if sc.turntable is not None:
        fields.append(("scene.turntable.range_deg", sc.turntable.range_deg))
        fields.append(("scene.turntable.angle_deg", (sc.turntable.angle_deg,)))
    if sc.mobile_base is not None:
        fields.append(("scene.mobile_base.yaw_deg", (sc.mobile_base.yaw_deg,)))
        odo = sc.mobile_base.odometry_std
        if odo is not None:
            for key in ("yaw_deg", "yaw_deg_per_m", "yaw_deg_per_rad"):
                fields.append((f"scene.mobile_base.odometry_std.{key}", (getattr(odo, key),)))
    for i, o in enumerate(sc.obstacles):
        fields.append((f"scene.obstacles[{i}].rpy_deg", o.rpy_deg))
    if problem.helper_arm is not None:
        fields.append(("helper_arm.base.yaw_deg", (problem.helper_arm.base.yaw_deg,)))
        robot_offsets(problem.helper_arm.robot, "helper_arm.robot.zero_offsets_deg")
    for key, values in fields:
        hint = radian_angles_hint(values, f"{problem.source}: {key}")
        if hint is not None:
            warnings.warn(UnitsWarning(hint), stacklevel=3)


def require_problem(problem) -> Problem:
    """``problem`` if it is a :class:`Problem`, else a one-line :class:`InputError` (a
    file's path given where a loaded problem is read: ``load_problem`` it first)."""
    return require_loaded(problem, Problem, "load_problem")


def robot_for(problem: Problem, *, table: str = "") -> Robot:
    """Load the problem's robot with its joint-limit overrides and mobile-base pose, and a
    user's file with the conventions of its robot table (``tool_axis``, ``joint_names``,
    ``zero``, ``zero_offsets_deg``; see :func:`planner.model.load_robot`).

    Args:
        table: the key path of the table these keys sit in, for the messages (the helper
            arm's ``"helper_arm"``); "" for the file's top level.

    Raises:
        InputError: ``problem`` is no loaded :class:`Problem` (a file's path: pass the
            loaded problem, ``load_problem(path)``).
        ProblemFileError: the robot file does not load, a limit is invalid for its joints,
            or a mobile base is given for a robot without one.
    """
    problem = require_problem(problem)

    def key(k: str) -> str:
        return f"{table}.{k}" if table else k

    spec = problem.robot
    source = spec.name if spec.name is not None else spec.urdf
    if source is None:  # only a model built without validation gets here
        raise ProblemFileError(problem.source, key("robot"), "give a built-in name or a urdf file")
    try:
        robot = load_robot(
            source,
            tool_frame=spec.tool_frame,
            base_frame=spec.base_frame,
            tool_axis=spec.tool_axis,
            joint_names=spec.joint_names,
            zero=spec.zero,
            zero_offsets_deg=spec.zero_offsets_deg,
        )
    except ToolAxisError as exc:
        raise ProblemFileError(
            problem.source, key("robot.tool_axis"), f'{exc}; give tool_axis = "{exc.suggested}"'
        ) from None
    except NoToolFrame as exc:
        raise ProblemFileError(
            problem.source,
            key("robot.tool_frame"),
            f"no tool frame given, and none has a known tool-frame name "
            f'({", ".join(exc.guesses)}); give tool_frame = "NAME"; frames in {exc.where}: '
            f"{', '.join(exc.known) or '(none)'}",
        ) from None
    except ConventionError as exc:
        raise ProblemFileError(problem.source, key(f"robot.{exc.option}"), str(exc)) from None
    except PlannerError as exc:
        raise ProblemFileError(problem.source, key("robot"), str(exc)) from None
    if problem.joint_limits_deg:
        try:
            robot = robot.with_limits(
                problem.joint_limits_deg, f"{problem.source}: {key('joint_limits_deg')}"
            )
        except PlannerError as exc:
            raise ProblemFileError(problem.source, key("joint_limits_deg"), str(exc)) from None
    mb = problem.scene.mobile_base
    if mb is not None:
        try:
            robot = robot.with_base_pose(mb.x, mb.y, math.radians(mb.yaw_deg))
        except PlannerError as exc:
            raise ProblemFileError(problem.source, key("scene.mobile_base"), str(exc)) from None
    return robot
