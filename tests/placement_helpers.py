"""Helpers for the placement tests: problems from edited TOML, independent checks."""

from __future__ import annotations

import copy
import math
import sys
from pathlib import Path

import numpy as np

from planner.approach import best_approach
from planner.problem import parse_problem, resolve_targets

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


PAD = {
    "name": "press_pad",
    "frame": "base",
    "point": [0.25, 0.0, 0.05],
    "approach": {"kind": "vertical_any_yaw"},
    "tolerance_deg": 6.0,
    "tolerance_mm": 4.0,
}
"""A LeKiwi target given in the base frame: a pad 0.25 m ahead of the arm's base and 50 mm
above it, which rides along with the base (added to fix_lekiwi_valve.toml, it lies under
the table's top)."""


def toml_data(name: str) -> dict:
    return tomllib.loads((PROBLEMS / name).read_text())


def problem_from(data: dict, name: str = "<edited>"):
    return parse_problem(copy.deepcopy(data), source=name, base_dir=PROBLEMS)


def rotate_xy(p, angle: float, about=(0.0, 0.0)):
    c, s = math.cos(angle), math.sin(angle)
    x, y = p[0] - about[0], p[1] - about[1]
    return [about[0] + c * x - s * y, about[1] + s * x + c * y]


def rotate_polygon(V, angle, about=(0.0, 0.0)):
    return [rotate_xy(v, angle, about) for v in V]


def exact_residuals(robot, resolved) -> list[tuple[float, float]]:
    """(approach error [deg], position error [mm]) per target with exact IK, computed
    here from best_approach and forward kinematics (not from the solver's own check)."""
    out = []
    for t in resolved:
        ex = best_approach(robot, np.asarray(t.point), t.approach)
        if ex.q is None:
            out.append((math.inf, math.inf))
            continue
        pos, axis = robot.fk_position_axis(ex.q)
        err = float(t.approach.distance(axis))
        out.append((math.degrees(err), 1000 * float(np.linalg.norm(pos - t.point))))
    return out


def fixture_targets_at(problem, robot, workpiece, pose):
    return resolve_targets(problem, robot, workpiece_poses={workpiece: pose})


def segments_cross(a, b, c, d) -> bool:
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    o1, o2 = orient(a, b, c), orient(a, b, d)
    o3, o4 = orient(c, d, a), orient(c, d, b)
    return (o1 * o2 < 0) and (o3 * o4 < 0)


def inside(point, polygon) -> bool:
    """Ray casting, strict inside (independent of planner.problem.polygon)."""
    x, y = point
    n = len(polygon)
    hit = False
    for i in range(n):
        (x1, y1), (x2, y2) = polygon[i], polygon[(i + 1) % n]
        if (y1 > y) != (y2 > y):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if xc > x:
                hit = not hit
    return hit


def polygons_overlap(P, Q) -> bool:
    """Whether two simple polygons overlap (edge crossings or containment)."""
    P, Q = [tuple(p) for p in P], [tuple(q) for q in Q]
    for i in range(len(P)):
        for j in range(len(Q)):
            if segments_cross(P[i], P[(i + 1) % len(P)], Q[j], Q[(j + 1) % len(Q)]):
                return True
    return inside(P[0], Q) or inside(Q[0], P)


def point_polygon_distance(p, V) -> float:
    p = np.asarray(p, dtype=float)
    V = np.asarray(V, dtype=float)
    best = math.inf
    for i in range(len(V)):
        a, b = V[i], V[(i + 1) % len(V)]
        t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
        best = min(best, float(np.linalg.norm(a + t * (b - a) - p)))
    return -best if inside(p, V) else best
