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

from bisect import bisect_left
from collections.abc import Sequence, Sized

import numpy as np

from planner.errors import InputError

__all__ = [
    "validate_polygon",
    "polygon_area",
    "point_in_polygon",
    "is_convex",
    "MIN_POLYGON_AREA",
    "MAX_POLYGON_VERTICES",
]

MIN_POLYGON_AREA = 1e-6
"""Smallest accepted area [m^2] (1 cm x 1 cm); below it a polygon counts as degenerate."""

MAX_POLYGON_VERTICES = 10_000
"""Most vertices a polygon may have (a traced table outline needs a few hundred)."""

_EPS = 1e-12


def polygon_area(vertices: np.ndarray) -> float:
    """Signed area [m^2] of (N, 2) vertices: positive when counter-clockwise (shoelace)."""
    v = np.asarray(vertices, dtype=float)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _cross(o, a, b) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _on_segment(p, a, b, tol: float) -> bool:
    return (
        min(a[0], b[0]) - tol <= p[0] <= max(a[0], b[0]) + tol
        and min(a[1], b[1]) - tol <= p[1] <= max(a[1], b[1]) + tol
    )


def _segments_touch(a, b, c, d) -> bool:
    """True when the closed segments ab and cd share at least one point (within a
    tolerance of 1e-12 of the coordinates' size)."""
    scale = max(1.0, abs(a[0]), abs(a[1]), abs(b[0]), abs(b[1]))
    scale = max(scale, abs(c[0]), abs(c[1]), abs(d[0]), abs(d[1]))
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


def _orient(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float]) -> int:
    """Sign of the turn a -> b -> c: +1 left (counter-clockwise), -1 right, 0 collinear.

    Exact: the floating-point determinant decides when it is clear of its rounding error
    (Shewchuk's bound), and exact rational arithmetic otherwise, so that the sweep's order
    of the edges is consistent whatever the coordinates.
    """
    left = (a[0] - c[0]) * (b[1] - c[1])
    right = (a[1] - c[1]) * (b[0] - c[0])
    det = left - right
    bound = 3.3306690738754716e-16 * (abs(left) + abs(right))
    if det > bound:
        return 1
    if det < -bound:
        return -1
    if c == a or c == b:
        return 0
    # exact: every float is an integer over a power of two; scaled to a common
    # denominator the determinant is an integer with the same sign
    ratios = [x.as_integer_ratio() for x in (*a, *b, *c)]
    den = max(d for _, d in ratios)
    ax, ay, bx, by, cx, cy = (num * (den // d) for num, d in ratios)
    exact = (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)
    return (exact > 0) - (exact < 0)


def _doubling_back(v: np.ndarray) -> np.ndarray:
    """(n,) bool: True at vertex i when the edges into and out of it are antiparallel (a
    spike that runs back along itself)."""
    e1 = v - np.roll(v, 1, axis=0)  # into vertex i
    e2 = np.roll(v, -1, axis=0) - v  # out of vertex i
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    scale = np.maximum(1.0, np.sum(e1 * e1, axis=1) + np.sum(e2 * e2, axis=1))
    return (np.abs(cross) <= 1e-12 * scale) & (np.sum(e1 * e2, axis=1) < 0)


def _first_crossing(v: np.ndarray) -> tuple[int, int] | None:
    """Two edges (i, j), i < j, of the closed polygon ``v`` that touch or cross other than
    at the vertex neighbours share (neighbours that run back along each other count), or
    None: a sweep over the vertices in (x, y) order (Shamos and Hoey), O(n log n)
    comparisons.

    Edge i joins vertex i to vertex i + 1. The sweep keeps the edges the sweep line
    crosses, bottom to top; two edges that meet are neighbours in that order just before
    they first meet, so only neighbours need the closed-segment test. At each point the
    edges that start there are inserted first (next to every edge through the point,
    which are all tested against them), then those that end there are removed, so edges
    that only share a point are found too.
    """
    n = len(v)
    pts = [(float(x), float(y)) for x, y in v]
    left: list[tuple[float, float]] = []
    right: list[tuple[float, float]] = []
    starts: dict[tuple[float, float], list[int]] = {}
    ends: dict[tuple[float, float], list[int]] = {}
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        lo, hi = (a, b) if a <= b else (b, a)
        left.append(lo)
        right.append(hi)
        starts.setdefault(lo, []).append(i)
        ends.setdefault(hi, []).append(i)

    spike = _doubling_back(v)

    def touch(e: int, f: int) -> bool:
        if (e - f) % n == 1:  # neighbours share a vertex, and meet beyond it only in a spike
            return bool(spike[e])
        if (f - e) % n == 1:
            return bool(spike[f])
        return _segments_touch(pts[e], pts[(e + 1) % n], pts[f], pts[(f + 1) % n])

    def pair(e: int, f: int) -> tuple[int, int]:
        return (min(e, f), max(e, f))

    active: list[int] = []  # edges the sweep line crosses, bottom to top
    for p in sorted(set(starts) | set(ends)):
        px, py = p

        def side(f: int, p: tuple[float, float] = p, px: float = px, py: float = py) -> int:
            # -1: edge f passes below p, 0: through it, +1: above (the float determinant
            # when it is clear of its rounding error, else the exact one)
            (ax, ay), (bx, by) = left[f], right[f]
            lt = (ax - px) * (by - py)
            rt = (ay - py) * (bx - px)
            det = lt - rt
            bound = 3.3306690738754716e-16 * (abs(lt) + abs(rt))
            if det > bound:
                return -1
            if det < -bound:
                return 1
            return -_orient(left[f], right[f], p)

        for e in starts.get(p, ()):
            lo = hi = bisect_left(active, 0, key=side)
            while hi < len(active) and side(active[hi]) == 0:  # the edges through p: few
                hi += 1
            i = lo  # among the edges through p, the order just after p: by direction
            while i < hi and _orient(left[active[i]], right[active[i]], right[e]) > 0:
                i += 1
            active.insert(i, e)
            for f in active[max(lo - 1, 0) : hi + 2]:  # every edge through p, and the next
                if f != e and touch(e, f):
                    return pair(e, f)
        for e in ends.get(p, ()):
            lo = hi = bisect_left(active, 0, key=side)
            while hi < len(active) and side(active[hi]) == 0:
                hi += 1
            try:
                i = active.index(e, lo, hi)
            except ValueError:  # pragma: no cover - the exact predicates keep the order
                i = active.index(e)
            del active[i]
            if 0 < i < len(active) and touch(active[i - 1], active[i]):
                return pair(active[i - 1], active[i])
    return None


def validate_polygon(points: Sequence[Sequence[float]]) -> np.ndarray:
    """Check that ``points`` is a simple polygon and return it counter-clockwise.

    The work is O(n log n) in the number of vertices n (a sweep line,
    :func:`_first_crossing`), and n is at most :data:`MAX_POLYGON_VERTICES`.

    Args:
        points: (N, 2) vertices [m]; the polygon closes itself, and a last vertex equal to
            the first is dropped.

    Returns:
        (M, 2) float array, counter-clockwise, without a repeated closing vertex.

    Raises:
        InputError: fewer than three distinct vertices or more than
            :data:`MAX_POLYGON_VERTICES`, non-finite coordinates, repeated consecutive
            vertices, an area below :data:`MIN_POLYGON_AREA`, or edges that touch or cross
            (the message names the edges by their vertices, numbered from 0 as given).
    """
    if isinstance(points, Sized) and len(points) > MAX_POLYGON_VERTICES + 1:
        raise InputError(
            f"a polygon has at most {MAX_POLYGON_VERTICES} vertices, got {len(points)}"
        )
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
    if n > MAX_POLYGON_VERTICES:
        raise InputError(f"a polygon has at most {MAX_POLYGON_VERTICES} vertices, got {n}")
    d = np.abs(v - np.roll(v, -1, axis=0)).max(axis=1)
    same = np.flatnonzero(d <= 1e-9)
    if same.size:
        i = int(same[0])
        raise InputError(f"degenerate polygon: vertices {i} and {(i + 1) % n} coincide")
    area = polygon_area(v)
    hit = _first_crossing(v)
    if hit is not None and (hit[1] - hit[0]) % n not in (1, n - 1):
        i, j = hit
        raise InputError(
            f"self-intersecting polygon: edge {i}-{(i + 1) % n} meets edge {j}-{(j + 1) % n}"
        )
    if abs(area) < MIN_POLYGON_AREA:
        raise InputError(
            f"degenerate polygon: area {abs(area):.3g} m^2 is below {MIN_POLYGON_AREA:g} m^2"
        )
    back = np.flatnonzero(_doubling_back(v))
    if back.size:
        raise InputError(
            f"self-intersecting polygon: the edges at vertex {int(back[0])} double back "
            "along each other"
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
