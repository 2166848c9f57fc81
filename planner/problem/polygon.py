"""Simple planar polygons: the table outline, placement regions and keep-out areas.

A polygon is a list of (x, y) vertices [m], implicitly closed (the last vertex joins the
first; repeating the first vertex at the end is allowed and dropped). It must be *simple*:
at least three distinct vertices, no repeated consecutive vertices, non-zero area, and no
two edges that touch or cross except neighbouring edges at their shared vertex.
:func:`validate_polygon` checks this and returns the vertices counter-clockwise, so code
downstream (half-plane constraints of a convex region, point-in-polygon tests) can rely on
one orientation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.errors import InputError

__all__ = [
    "validate_polygon",
    "polygon_area",
    "point_in_polygon",
    "is_convex",
    "MIN_POLYGON_AREA",
]

MIN_POLYGON_AREA = 1e-6
"""Smallest accepted area [m^2] (1 cm x 1 cm); below it a polygon counts as degenerate."""

_EPS = 1e-12


def polygon_area(vertices: np.ndarray) -> float:
    """Signed area [m^2] of (N, 2) vertices: positive when counter-clockwise (shoelace)."""
    v = np.asarray(vertices, dtype=float)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _on_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return (
        min(a[0], b[0]) - tol <= p[0] <= max(a[0], b[0]) + tol
        and min(a[1], b[1]) - tol <= p[1] <= max(a[1], b[1]) + tol
    )


def _segments_touch(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    """True when the closed segments ab and cd share at least one point."""
    scale = max(1.0, float(np.max(np.abs(np.stack([a, b, c, d])))))
    tol = 1e-12 * scale * scale
    d1, d2 = _cross(c, d, a), _cross(c, d, b)
    d3, d4 = _cross(a, b, c), _cross(a, b, d)
    if ((d1 > tol and d2 < -tol) or (d1 < -tol and d2 > tol)) and (
        (d3 > tol and d4 < -tol) or (d3 < -tol and d4 > tol)
    ):
        return True
    lin = 1e-12 * scale
    return (
        (abs(d1) <= tol and _on_segment(a, c, d, lin))
        or (abs(d2) <= tol and _on_segment(b, c, d, lin))
        or (abs(d3) <= tol and _on_segment(c, a, b, lin))
        or (abs(d4) <= tol and _on_segment(d, a, b, lin))
    )


def validate_polygon(points: Sequence[Sequence[float]]) -> np.ndarray:
    """Check that ``points`` is a simple polygon and return it counter-clockwise.

    Args:
        points: (N, 2) vertices [m]; the polygon closes itself, and a last vertex equal to
            the first is dropped.

    Returns:
        (M, 2) float array, counter-clockwise, without a repeated closing vertex.

    Raises:
        InputError: fewer than three distinct vertices, non-finite coordinates, repeated
            consecutive vertices, an area below :data:`MIN_POLYGON_AREA`, or edges that
            touch or cross (the message names the vertices, numbered from 0 as given).
    """
    try:
        v = np.array(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError("a polygon must be a list of [x, y] points") from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise InputError("a polygon must be a list of [x, y] points")
    if not np.all(np.isfinite(v)):
        raise InputError("polygon vertices must be finite numbers")
    if len(v) >= 2 and np.allclose(v[0], v[-1], rtol=0.0, atol=1e-9):
        v = v[:-1]
    n = len(v)
    if n < 3:
        raise InputError(
            f"not a closed polygon: it needs at least 3 distinct [x, y] vertices, got {n}"
        )
    for i in range(n):
        j = (i + 1) % n
        if np.allclose(v[i], v[j], rtol=0.0, atol=1e-9):
            raise InputError(f"degenerate polygon: vertices {i} and {j} coincide")
    area = polygon_area(v)
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # neighbours share a vertex by construction
            a, b = v[i], v[(i + 1) % n]
            c, d = v[j], v[(j + 1) % n]
            if _segments_touch(a, b, c, d):
                raise InputError(
                    f"self-intersecting polygon: edge {i}-{(i + 1) % n} meets edge "
                    f"{j}-{(j + 1) % n}"
                )
    if abs(area) < MIN_POLYGON_AREA:
        raise InputError(
            f"degenerate polygon: area {abs(area):.3g} m^2 is below {MIN_POLYGON_AREA:g} m^2"
        )
    # a spike that doubles back along itself: neighbouring edges antiparallel
    for i in range(n):
        a, b, c = v[i - 1], v[i], v[(i + 1) % n]
        e1, e2 = b - a, c - b
        if (
            abs(e1[0] * e2[1] - e1[1] * e2[0])
            <= 1e-12 * max(1.0, float(np.dot(e1, e1) + np.dot(e2, e2)))
            and float(np.dot(e1, e2)) < 0
        ):
            raise InputError(
                f"self-intersecting polygon: the edges at vertex {i} double back along each other"
            )
    if area < 0:
        v = v[::-1].copy()
    return v


def point_in_polygon(point: Sequence[float], vertices: np.ndarray) -> bool:
    """True when ``point`` (x, y) [m] lies inside or on the boundary of the polygon."""
    p = np.asarray(point, dtype=float)
    v = np.asarray(vertices, dtype=float)
    n = len(v)
    inside = False
    for i in range(n):
        a, b = v[i], v[(i + 1) % n]
        if abs(_cross(a, b, p)) <= 1e-12 and _on_segment(p, a, b, 1e-12):
            return True
        if (a[1] > p[1]) != (b[1] > p[1]):
            x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if x > p[0]:
                inside = not inside
    return inside


def is_convex(vertices: np.ndarray) -> bool:
    """True when a counter-clockwise simple polygon is convex (collinear vertices allowed)."""
    v = np.asarray(vertices, dtype=float)
    n = len(v)
    return all(_cross(v[i - 1], v[i], v[(i + 1) % n]) >= -_EPS for i in range(n))
