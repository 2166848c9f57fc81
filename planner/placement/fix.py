"""The fix for a problem file: what to move so that its targets become exact.

:func:`fix_for` looks at what the file allows (a workpiece with a placement table, a
turntable, a LeKiwi base) and runs the matching solver. ``planner check`` calls it to
print the fix next to a marginal or impossible verdict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from planner.model import Robot
from planner.placement.base import place_base
from planner.placement.fixture import place_fixture
from planner.placement.report import pose_dict, residual_dict
from planner.placement.results import (
    BasePlacement,
    FixturePlacement,
    TurntableSolution,
    heading_deg,
)
from planner.placement.turntable import choose_turntable_angle
from planner.problem import Problem, fix_kinds, robot_for

__all__ = ["Fix", "fix_for", "fixes_for", "fix_record"]


@dataclass(frozen=True)
class Fix:
    """One fix: what kind, the solver's result, and its summary in words.

    Attributes:
        kind: "fixture", "turntable", "base" or "handover" (a helper arm holds the part:
            :func:`planner.handover.plan_handover`).
        result: the solver's result object.
    """

    kind: str
    result: Any

    @property
    def feasible(self) -> bool:
        return self.result.feasible

    @property
    def status(self) -> str:
        return self.result.status

    def targets(self) -> tuple:
        return self.result.targets

    def to_dict(self) -> dict:
        """The fix as data beside its words: kind, status, feasible, text (:meth:`summary`),
        workpiece (fixture, handover: the held one), pose (fixture, base: x_m, y_m,
        yaw_deg; null for a hand-over, whose part pose is in ``planner handover``), angle_deg and
        rotation_deg (turntable), residuals (the worst approach_error_deg and
        position_error_mm after it, checked with exact IK, and all_within_tolerance)."""
        r = self.result
        if self.kind == "handover":  # the part's pose is not planar: see planner handover
            after = [t for t in r.targets if t.moved]
            residuals = None
            if r.feasible and after:
                jaws = [t.after.jaw_error_rad for t in after if t.after.jaw_error_rad is not None]
                residuals = {
                    "approach_error_deg": _finite(
                        max(math.degrees(t.after.approach_error_rad) for t in after)
                    ),
                    "jaw_error_deg": _finite(math.degrees(max(jaws))) if jaws else None,
                    "position_error_mm": _finite(
                        max(1000 * t.after.position_error_m for t in after)
                    ),
                    "all_within_tolerance": all(t.within_tolerance for t in after),
                }
            return fix_record(
                self.kind,
                r.status,
                bool(r.feasible),
                self.summary(),
                workpiece=r.workpiece,
                residuals=residuals,
            )
        turntable = isinstance(r, TurntableSolution)
        return fix_record(
            self.kind,
            r.status,
            bool(r.feasible),
            self.summary(),
            workpiece=r.workpiece if isinstance(r, FixturePlacement) else None,
            pose=None if turntable else pose_dict(r.pose),
            angle_deg=_finite(r.angle_deg) if turntable and r.feasible else None,
            rotation_deg=_finite(r.rotation_deg) if turntable and r.feasible else None,
            residuals=residual_dict(r.targets),
        )

    def summary(self) -> str:
        """One line: the move, and the worst residual error after it."""
        r = self.result
        if not r.feasible:
            return r.reason
        if self.kind == "handover":
            return _handover_summary(r)
        after = _residual(r.targets)
        if isinstance(r, FixturePlacement) and r.pose is not None:
            x, y, yaw = r.pose
            what = (
                f"put {r.workpiece!r} at x {x:.3f} m, y {y:.3f} m, yaw {heading_deg(yaw, 1):.1f} deg "
                f"(move {1000 * r.move_m:.0f} mm, turn {math.degrees(r.turn_rad):+.1f} deg)"
            )
        elif isinstance(r, TurntableSolution):
            what = (
                f"turn the turntable to {r.angle_deg:.1f} deg ({r.rotation_deg:+.1f} deg from "
                f"{r.current_deg:g} deg)"
            )
        elif isinstance(r, BasePlacement) and r.pose is not None:
            x, y, yaw = r.pose
            what = (
                f"drive the base to x {x:.3f} m, y {y:.3f} m, yaw {heading_deg(yaw, 1):.1f} deg "
                f"(travel {r.travel_m:.2f} m)"
            )
        else:
            return r.reason
        text = f"{what}; then {after}"
        if isinstance(r, BasePlacement) and r.landing is not None:
            s = r.landing
            if s.reliable:
                text += f"; {s.works_text()}"
            else:
                text += f"; but {s.shortfall_text()}"
                if s.suggestions:
                    text += "; try: " + "; or ".join(s.suggestions)
        return text

    def landing(self) -> dict | None:
        """The base fix's landing figures (:meth:`LandingStats.to_dict`), else None."""
        r = self.result
        if isinstance(r, BasePlacement) and r.landing is not None:
            return r.landing.to_dict()
        return None


def fix_record(
    kind: str | None,
    status: str,
    feasible: bool,
    text: str,
    *,
    workpiece: str | None = None,
    pose: dict | None = None,
    angle_deg: float | None = None,
    rotation_deg: float | None = None,
    residuals: dict | None = None,
) -> dict:
    """One fix as JSON-ready data (the shape :meth:`Fix.to_dict` gives; ``status`` "error"
    and ``kind`` None or the kind tried when the solver failed before any result)."""
    return {
        "kind": kind,
        "status": status,
        "feasible": feasible,
        "text": text,
        "workpiece": workpiece,
        "pose": pose,
        "angle_deg": angle_deg,
        "rotation_deg": rotation_deg,
        "residuals": residuals,
    }


def _finite(v) -> float | None:
    return round(float(v), 4) if v is not None and math.isfinite(v) else None


def _handover_summary(r) -> str:
    d = r.to_dict()
    joints = ", ".join(f"{k} {v:.1f}" for k, v in d["helper"]["q_deg"].items())
    pp = d["part_pose"]
    after = d["residual_after"]
    jaw = (
        ""
        if after.get("jaw_error_deg") is None
        else f"jaw error {after['jaw_error_deg']:.2f} deg, "
    )
    note = f" ({r.reason})" if r.reason else ""
    return (
        f"hold {r.workpiece!r} with the {r.helper_side} arm at {joints} deg (the part at "
        f"x {pp['x_m']:.3f} m, y {pp['y_m']:.3f} m, z {pp['z_m']:.3f} m); then approach "
        f"error {after['approach_error_deg']:.2f} deg, {jaw}position error "
        f"{after['position_error_mm']:.2f} mm (exact IK){note}"
    )


def _residual(checks) -> str:
    if not checks:
        return "(not verified)"
    a = max(math.degrees(t.approach_error_rad) for t in checks)
    p = max(1000 * t.position_error_m for t in checks)
    jaws = [math.degrees(t.jaw_error_rad) for t in checks if t.jaw_error_rad is not None]
    jaw = f"jaw error {max(jaws):.2f} deg, " if jaws else ""
    return f"approach error {a:.2f} deg, {jaw}position error {p:.2f} mm (exact IK)"


def fixes_for(problem: Problem, robot: Robot | None = None) -> list[Fix]:
    """Every fix the file allows (one per movable workpiece, turntable, base)."""
    kinds = fix_kinds(problem)
    if not kinds:
        return []
    robot = robot or robot_for(problem)
    out = []
    if "fixture" in kinds:
        for name, w in problem.workpieces.items():
            if w.placement is not None:
                out.append(Fix("fixture", place_fixture(problem, name, robot)))
    if "turntable" in kinds:
        out.append(Fix("turntable", choose_turntable_angle(problem, robot)))
    if "base" in kinds:
        out.append(Fix("base", place_base(problem, robot)))
    if "handover" in kinds:
        from planner.handover import handover_setup, plan_handover

        out.append(Fix("handover", plan_handover(handover_setup(problem, robot))))
    return out


def fix_for(problem: Problem, robot: Robot | None = None) -> Fix | None:
    """The fix the file allows, or None when it allows none.

    With several (say a movable workpiece and a turntable), the first feasible one in the
    order fixture, turntable, base; if none is feasible, the first (its ``reason`` says
    why it fails).
    """
    fixes = fixes_for(problem, robot)
    if not fixes:
        return None
    for f in fixes:
        if f.feasible:
            return f
    return fixes[0]
