"""Exact-IK verification of a placement: every target checked where it ends up."""

from __future__ import annotations

import math

import numpy as np

from planner.ik import best_jaw_pose, exact_position_answers
from planner.model import Robot
from planner.placement.results import TargetCheck

__all__ = ["check_targets"]


def check_targets(robot: Robot, resolved, notes: dict | None = None) -> tuple[TargetCheck, ...]:
    """The exact-position best approach per target, as ``planner ik --exact-position``
    gives it (:func:`planner.ik.exact_position_answers`); for a target that requires a
    jaw line, the configuration with the tool point on the target whose larger error, axis
    or jaw, is least (:func:`planner.ik.best_jaw_pose`), both errors within tolerance.

    Args:
        robot: the arm, posed (its ``T_world_base``) as in the placement.
        resolved: targets in the base frame (:func:`planner.problem.resolve_targets`).
        notes: ``{target name: (option text, reach margin [m])}`` from the optimiser.

    Returns:
        One :class:`TargetCheck` per target, in order.
    """
    notes = notes or {}
    resolved = list(resolved)
    if not resolved:
        return ()
    P = np.array([np.asarray(t.point, dtype=float) for t in resolved]).reshape(-1, 3)
    exs = exact_position_answers(robot, P, [t.approach for t in resolved])
    out = []
    for t, ex in zip(resolved, exs, strict=True):
        jaw = None  # the jaw error, where the target requires a jaw line
        q, err = (None if ex.q is None else np.array(ex.q)), float(ex.error_rad)
        if t.approach.jaw is not None:
            jp = best_jaw_pose(robot, t.point, t.approach, 0.0, exact=ex) if ex.reachable else None
            q = None if jp is None else np.array(jp.q)
            err = math.inf if jp is None else jp.axis_error_rad
            jaw = math.inf if jp is None else jp.jaw_error_rad
        if q is not None:
            pos, _ = robot.fk_position_axis(q)
            perr = float(np.linalg.norm(pos - t.point))
            jm = float(np.min(np.minimum(q - robot.lower, robot.upper - q)))
        else:
            perr, jm = math.inf, -math.inf
        option, margin = notes.get(t.name, ("not moved", math.nan))
        worst = err if jaw is None else max(err, jaw)
        ok = (
            q is not None
            and math.degrees(worst) <= t.tolerance_deg
            and 1000 * perr <= t.tolerance_mm
        )
        out.append(
            TargetCheck(
                name=t.name,
                approach_error_rad=err,
                lower_bound_rad=float(ex.lower_bound_rad),
                position_error_m=perr,
                q=q,
                within_tolerance=bool(ok),
                option=option,
                reach_margin_m=float(margin),
                joint_margin_rad=jm,
                jaw_error_rad=jaw,
            )
        )
    return tuple(out)
