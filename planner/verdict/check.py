"""Checking problem files: a verdict per target."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from planner.analytic import planar_arm
from planner.approach import best_approaches
from planner.errors import SolverError
from planner.problem import Problem, load_problem, resolve_targets, robot_for
from planner.settings import TargetVerdict
from planner.verdict.judge import Verdict, judge_target

__all__ = ["CheckRow", "check_problem", "inside_scene"]


@dataclass(frozen=True)
class CheckRow:
    """One row of ``planner check``."""

    file: str
    target: str
    verdict: Verdict
    tolerance_deg: float
    tolerance_mm: float
    fix: str | None = None
    fix_data: dict | None = None
    fix_landing: dict | None = None

    def to_dict(self) -> dict:
        """JSON-ready; ``fix`` is the fix as data (kind, status, feasible, text, pose,
        residuals, ...: :meth:`planner.placement.Fix.to_dict`), or None."""
        v = self.verdict
        lb = math.degrees(v.lower_bound_rad) if math.isfinite(v.lower_bound_rad) else None
        return {
            "file": self.file,
            "target": self.target,
            "verdict": v.verdict,
            "approach_error_deg": v.approach_error_deg,
            "jaw_error_deg": v.jaw_error_deg,
            "position_error_mm": 1000.0 * v.position_error_m,
            "lower_bound_deg": lb,
            "reason": v.reason_text,
            "tolerance_deg": self.tolerance_deg,
            "tolerance_mm": self.tolerance_mm,
            "fix": self.fix_data,
            "fix_landing": self.fix_landing,
            "status": v.status,
            "q_deg": dict(zip(v.ik.joint_names, (math.degrees(x) for x in v.q), strict=True)),
        }


def check_problem(path: str | Path | Problem, fix: bool = True, limits=None) -> list[CheckRow]:
    """Load a problem file (or take one loaded already) and judge every target in it (file
    order); with ``fix``, the file's fix (workpiece placement, turntable angle or LeKiwi
    base pose, when the file allows one) goes next to every marginal or impossible
    verdict."""
    problem = path if isinstance(path, Problem) else load_problem(path)
    robot = robot_for(problem)
    if limits is not None:  # measured joint limits (planner.lerobot.load_limits)
        robot = limits.apply(robot)
    targets = resolve_targets(problem, robot)
    sets = [t.approach for t in targets]
    import numpy as np

    exact = best_approaches(planar_arm(robot), np.array([t.point for t in targets]), sets)
    out = []
    for t, s, ex in zip(targets, sets, exact, strict=True):
        v = judge_target(robot, t.point, s, t.tolerance_deg, t.tolerance_mm, exact=ex)
        if inside_scene(problem, robot, t) is not None:  # no arm can put the tool there
            v = dataclasses.replace(v, verdict=TargetVerdict.IMPOSSIBLE, reason="inside")
        out.append(CheckRow(problem.source, t.name, v, t.tolerance_deg, t.tolerance_mm))
    if fix and any(r.verdict.verdict != TargetVerdict.WORKS for r in out):
        from dataclasses import replace

        from planner.placement import fix_for, fix_kinds, fix_record

        try:
            f = fix_for(problem, robot)
            data = f.to_dict() if f is not None else None
            landing = f.landing() if f is not None else None
        except SolverError as exc:  # the verdicts stand; the fix is not known
            kinds = fix_kinds(problem)
            data = fix_record(kinds[0] if kinds else None, "error", False, f"no fix found: {exc}")
            landing = None
        if data is not None:
            out = [
                r
                if r.verdict.verdict == TargetVerdict.WORKS
                else replace(r, fix=data["text"], fix_data=data, fix_landing=landing)
                for r in out
            ]
    return out


def inside_scene(problem: Problem, robot, t) -> str | None:
    """Where target t's point lies deeper than its position tolerance inside the table
    (below its top, over its region) or inside an obstacle, in words ("the table, 570 mm
    below its top", "obstacle 'box'"); None where it does not. An obstacle given in the
    frame of the target's own workpiece is a part of it, which the gripper may enter; one
    in the frame of another workpiece is as solid as one in the world or base frame (it
    was skipped, and a target inside a box written in a bin's frame "worked").

    The verdict (impossible), the LeKiwi base placement (no base pose helps a target
    fixed in the world) and the trajectory (refused) read this one rule: the trajectory's
    3 cm table top had let the arm reach under a LeKiwi's table to a target ``check``
    called inside it.

    Args:
        robot: the robot at the base pose the target was resolved for.
        t: a resolved target (:func:`planner.problem.resolve_targets`).
    """
    import numpy as np

    from planner.problem.polygon import point_in_polygon

    tol = t.tolerance_mm / 1000.0
    T = np.asarray(robot.T_world_base)
    p = T[:3, :3] @ np.asarray(t.point, dtype=float) + T[:3, 3]
    table = problem.scene.table
    if table is not None and p[2] < table.height - tol:
        if table.region is None or point_in_polygon(p[:2], np.asarray(table.region, dtype=float)):
            return f"the table, {1000 * (table.height - p[2]):.0f} mm below its top"
    for o in problem.scene.obstacles:
        if o.frame == t.frame and o.frame not in ("world", "base"):
            continue
        T_wo = problem.T_world_frame(o.frame, T) @ o.T_frame_obstacle()
        local = T_wo[:3, :3].T @ (p - T_wo[:3, 3])
        if o.shape == "box":
            if np.all(np.abs(local) < 0.5 * np.asarray(o.size, dtype=float) - tol):
                return f"obstacle {o.name!r}"
        elif np.hypot(local[0], local[1]) < o.radius - tol and abs(local[2]) < 0.5 * o.length - tol:
            return f"obstacle {o.name!r}"
    return None
