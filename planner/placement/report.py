"""Results as JSON-ready dictionaries and as human-readable lines (units in the names)."""

from __future__ import annotations

import math

from planner.placement.results import (
    BasePlacement,
    FixturePlacement,
    TurntableSolution,
    heading_deg,
)

__all__ = ["base_drive_lines", "pose_dict", "residual_dict", "result_dict", "result_lines"]


def _r(v, nd=4):
    if v is None:
        return None
    v = float(v)
    return round(v, nd) if math.isfinite(v) else None


def _deg(v):
    return None if v is None or not math.isfinite(v) else round(math.degrees(v), 4) + 0.0


def _mm(v):
    return None if v is None or not math.isfinite(v) else round(1000 * v, 3) + 0.0  # no -0.0


def pose_dict(p) -> dict | None:
    """``(x [m], y [m], yaw [rad])`` as ``{"x_m", "y_m", "yaw_deg"}``, the yaw wrapped into
    (-180, 180] deg (None stays None)."""
    if p is None:
        return None
    yaw = heading_deg(p[2]) if math.isfinite(p[2]) else None
    return {"x_m": _r(p[0], 5), "y_m": _r(p[1], 5), "yaw_deg": yaw}


def residual_dict(checks) -> dict | None:
    """The worst approach, jaw (None where no target requires a jaw line) and position
    errors over target checks, and whether all are within their tolerances (None without
    checks)."""
    if not checks:
        return None
    jaws = [math.degrees(t.jaw_error_rad) for t in checks if t.jaw_error_rad is not None]
    return {
        "approach_error_deg": _r(max(math.degrees(t.approach_error_rad) for t in checks), 5),
        "jaw_error_deg": _r(max(jaws), 5) if jaws else None,
        "position_error_mm": _r(max(1000 * t.position_error_m for t in checks), 5),
        "all_within_tolerance": all(t.within_tolerance for t in checks),
    }


def _margins(m: dict) -> dict:
    out = {}
    for k, v in m.items():
        if k.endswith("_m"):
            out[k[:-2] + "_mm"] = _mm(v)
        elif k.endswith("_rad"):
            out[k[:-4] + "_deg"] = _deg(v)
        else:
            out[k] = v
    return out


def result_dict(result, joint_names, source: str = "") -> dict:
    """A fixture, turntable or base result as a dictionary (SI at the edges: mm, deg)."""
    from planner.placement.fix import Fix  # the fix module builds on this one

    kind = {FixturePlacement: "fixture", TurntableSolution: "turntable", BasePlacement: "base"}
    common = {
        "file": source,
        "status": result.status,
        "feasible": bool(result.feasible),
        "reason": result.reason,
        "text": Fix(kind.get(type(result), ""), result).summary(),
    }
    after = [t.to_dict(joint_names) for t in result.targets]
    before = [t.to_dict(joint_names) for t in result.before]
    log = result.log.to_dict() if result.log is not None else None
    if isinstance(result, FixturePlacement):
        return {
            **common,
            "kind": "fixture",
            "workpiece": result.workpiece,
            "current_pose": pose_dict(result.current),
            "pose": pose_dict(result.pose),
            "move_mm": _mm(result.move_m),
            "turn_deg": _deg(result.turn_rad),
            "placement_error": {"position_mm": result.error_mm, "yaw_deg": result.error_deg},
            "margins": _margins(result.margins),
            "residual_after": residual_dict(result.targets),
            "residual_before": residual_dict(result.before),
            "targets": after,
            "targets_before": before,
            "solver": log,
        }
    if isinstance(result, TurntableSolution):
        return {
            **common,
            "kind": "turntable",
            "current_angle_deg": result.current_deg,
            "angle_deg": _r(result.angle_deg),
            "rotation_deg": _r(result.rotation_deg),
            "feasible_intervals_deg": [[_r(a), _r(b)] for a, b in result.intervals_deg],
            "margin_deg": _r(result.margin_deg),
            "margins": _margins(result.margins),
            "residual_after": residual_dict(result.targets),
            "residual_before": residual_dict(result.before),
            "targets": after,
            "targets_before": before,
            "solver": log,
        }
    if isinstance(result, BasePlacement):
        return {
            **common,
            "kind": "base",
            "current_pose": pose_dict(result.current),
            "pose": pose_dict(result.pose),
            "travel_m": _r(result.travel_m),
            "pan_deg": [_deg(p) for p in result.pan_rad],
            "footprint_radius_mm": _mm(result.footprint_radius_m),
            "margins": _margins(result.margins),
            "residual_after": residual_dict(result.targets),
            "residual_before": residual_dict(result.before),
            "odometry": result.spread.to_dict() if result.spread is not None else None,
            "drive": result.drive_dict(),
            "landing": result.landing.to_dict() if result.landing is not None else None,
            "screened_poses": [
                {
                    "pose": pose_dict(p),
                    "travel_m": _r(t),
                    "drive_m": _r(d),
                    "success_rate": _r(r),
                }
                for p, t, d, r in result.screened
            ],
            "targets": after,
            "targets_before": before,
            "solver": log,
        }
    raise TypeError(f"not a placement result: {type(result).__name__}")


def result_lines(result, source: str = "") -> list[str]:
    """The result in a few lines of text."""
    d = result_dict(result, ("",) * 5, source)
    lines = []
    head = f"{source}: " if source else ""
    if not result.feasible:
        return [f"{head}{d['kind']}: {result.status}: {result.reason}"]
    if d["kind"] == "fixture":
        p, c = d["pose"], d["current_pose"]
        lines.append(
            f"{head}move {d['workpiece']!r} from ({c['x_m']:.3f}, {c['y_m']:.3f}) m, "
            f"{c['yaw_deg']:.1f} deg to ({p['x_m']:.3f}, {p['y_m']:.3f}) m, {p['yaw_deg']:.1f} deg "
            f"(move {d['move_mm']:.0f} mm, turn {d['turn_deg']:+.1f} deg) [{result.status}]"
        )
    elif d["kind"] == "turntable":
        lines.append(
            f"{head}turn the turntable from {d['current_angle_deg']:g} deg to "
            f"{d['angle_deg']:.2f} deg ({d['rotation_deg']:+.2f} deg) [{result.status}]; "
            + (
                "feasible angles: "
                + ", ".join(f"{a:.1f}..{b:.1f}" for a, b in d["feasible_intervals_deg"])
                + " deg"
                if d["feasible_intervals_deg"]
                else "no angle in the range is exact: the best within tolerance"
            )
        )
    else:
        p, c = d["pose"], d["current_pose"]
        lines.append(
            f"{head}drive the base from ({c['x_m']:.3f}, {c['y_m']:.3f}) m, {c['yaw_deg']:.1f} deg "
            f"to ({p['x_m']:.3f}, {p['y_m']:.3f}) m, {p['yaw_deg']:.1f} deg "
            f"(travel {d['travel_m']:.3f} m, pan {', '.join(f'{v:.1f}' for v in d['pan_deg'])} deg) "
            f"[{result.status}]"
        )
    m = d["margins"]
    lines.append(
        "  margins: " + ", ".join(f"{k} {v:.1f}" for k, v in m.items() if isinstance(v, float))
    )
    for before, after in zip(
        result.before or [None] * len(result.targets), result.targets, strict=False
    ):
        b = (
            f"{math.degrees(before.approach_error_rad):.2f} deg"
            if before is not None and math.isfinite(before.approach_error_rad)
            else "unreachable"
        )
        jaw = (
            ""
            if after.jaw_error_rad is None
            else f" (jaw line {math.degrees(after.jaw_error_rad):.3f} deg)"
        )
        lines.append(
            f"  {after.name}: approach error {b} -> {math.degrees(after.approach_error_rad):.3f} deg"
            f"{jaw}, position error {1000 * after.position_error_m:.3f} mm "
            f"({'within' if after.within_tolerance else 'OUTSIDE'} tolerance; {after.option})"
        )
    if isinstance(result, BasePlacement) and result.spread is not None:
        s = result.spread
        lines.append(
            f"  odometry (std {1000 * s.std[0]:g} mm, {1000 * s.std[1]:g} mm, "
            f"{math.degrees(s.std[2]):g} deg): tool point RMS {1000 * s.position_rms_m:.1f} mm "
            f"predicted, {1000 * s.mc_position_rms_m:.1f} mm Monte Carlo (p95 "
            f"{1000 * s.mc_position_p95_m:.1f}); approach RMS {math.degrees(s.approach_rms_rad):.2f} "
            f"deg predicted, {math.degrees(s.mc_approach_rms_rad):.2f} deg Monte Carlo "
            f"({s.samples} samples, seed {s.seed})"
        )
    if isinstance(result, BasePlacement):
        lines += base_drive_lines(result)
    if result.reason:
        lines.append(f"  note: {result.reason}")
    if result.log is not None:
        lines.append(
            f"  solver: {result.log.programs} programs in {len(result.log.statuses)} calls, "
            f"{1000 * result.log.time_s:.0f} ms"
        )
    return lines


def _wrapped(text: str, indent: str = "  ", width: int = 80) -> list[str]:
    import textwrap

    return textwrap.wrap(
        text,
        width,
        initial_indent=indent,
        subsequent_indent=indent + "  ",
        break_long_words=False,
        break_on_hyphens=False,
    )


def base_drive_lines(result: BasePlacement) -> list[str]:
    """The drive and the landings' success rate in words (80 columns)."""
    lines: list[str] = []
    d = result.drive
    if d is not None and d.feasible:
        clear = (
            f"{1000 * d.min_clearance_m:.0f} mm from {d.nearest_obstacle}"
            if math.isfinite(d.min_clearance_m)
            else "no obstacles"
        )
        lines += _wrapped(
            f"drive: {d.length_m:.2f} m, turn {math.degrees(d.turn_rad):+.1f} deg, "
            f"{d.duration_s:.1f} s "
            + (
                "in a straight line"
                if len(d.waypoints) <= 2
                else f"round {len(d.waypoints) - 2} corners"
            )
            + " at up to "
            f"{d.limits.speed_m_s:g} m/s and {math.degrees(d.limits.yaw_rate_rad_s):g} deg/s, "
            f"arm folded; footprint clearance {clear} (margin "
            f"{1000 * d.margin_m:.0f} mm)"
        )
    s = result.landing
    if s is not None:
        lines += _wrapped(
            f"landings: {s.works_text()} ({s.samples} samples, seed {s.seed}; the arm "
            f"re-solves its IK where the base lands; landing std "
            f"{1000 * s.std[0]:.1f} mm, {1000 * s.std[1]:.1f} mm, "
            f"{math.degrees(s.std[2]):.2f} deg after the drive); "
            + (
                f"approach error p95 {math.degrees(s.approach_p95_rad):.2f} deg"
                if math.isfinite(s.approach_p95_rad)
                else "no approach error p95: over 5 % of landings leave a target out of reach"
            )
            + f"; replayed open loop {100 * s.open_loop_success_rate:.1f} % "
            + (
                f"(tool point p95 {1000 * s.open_loop_position_p95_m:.1f} mm)"
                if math.isfinite(s.open_loop_position_p95_m)
                else "(a target has no planned joints to replay)"
            )
        )
        if s.limiting != "none":
            lines += _wrapped(
                f"limited by: {s.limiting} ({100 * s.failures[s.limiting]:.1f} % of landings fail by it)"
            )
        for tip in s.suggestions:
            lines += _wrapped(f"- {tip}", "    ")
    return lines
