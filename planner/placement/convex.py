"""Convex pieces of planar polygons, their half-planes, and clearances between them.

The placement programs need convex sets: a region is the union of its convex pieces (one
program per piece), a keep-out is avoided by keeping the footprint on the far side of one
separating line (one program per choice of line). Polygons arrive validated and
counter-clockwise (:func:`planner.problem.polygon.validate_polygon`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "convex_pieces",
    "halfplanes",
    "outside_distance",
    "signed_distance",
    "convex_separation",
    "polygon_clearance",
]

_EPS = 1e-12


def _cross(o, a, b) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _is_convex(v: np.ndarray) -> bool:
    n = len(v)
    return all(_cross(v[i - 1], v[i], v[(i + 1) % n]) >= -_EPS for i in range(n))


def _point_in_triangle(p, a, b, c) -> bool:
    """Inside or on the boundary: a vertex on an ear's diagonal blocks the ear."""
    return _cross(a, b, p) >= -_EPS and _cross(b, c, p) >= -_EPS and _cross(c, a, p) >= -_EPS


def _triangulate(v: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear clipping of a simple counter-clockwise polygon: triangles as vertex indices."""
    idx = list(range(len(v)))
    tris = []
    guard = 0
    while len(idx) > 3 and guard < 10 * len(v) ** 2:
        guard += 1
        m = len(idx)
        for k in range(m):
            i, j, l = idx[k - 1], idx[k], idx[(k + 1) % m]
            if _cross(v[i], v[j], v[l]) <= _EPS:
                continue  # reflex or flat: not an ear
            if any(_point_in_triangle(v[o], v[i], v[j], v[l]) for o in idx if o not in (i, j, l)):
                continue
            tris.append((i, j, l))
            idx.pop(k)
            break
        else:  # only flat corners left: drop one
            idx.pop(0)
    if len(idx) == 3:
        tris.append((idx[0], idx[1], idx[2]))
    return tris


def convex_pieces(vertices: np.ndarray) -> list[np.ndarray]:
    """A simple counter-clockwise polygon as a few convex counter-clockwise pieces.

    Convex polygons come back whole. Others are triangulated (ear clipping) and the
    triangles merged across shared diagonals while the union stays convex, each diagonal
    tried once (Hertel-Mehlhorn: at most four times the minimum number of pieces).
    """
    v = np.asarray(vertices, dtype=float)
    if _is_convex(v):
        return [v.copy()]
    pieces = {t: list(tri) for t, tri in enumerate(_triangulate(v))}
    # every undirected edge -> the pieces that have it: a diagonal has two
    owner: dict[frozenset, set[int]] = {}
    for t, cyc in pieces.items():
        for k in range(len(cyc)):
            owner.setdefault(frozenset((cyc[k], cyc[(k + 1) % len(cyc)])), set()).add(t)
    # one pass over the diagonals, in the order the triangulation made them: drop each one
    # whose two pieces stay convex together (the pieces of a simple polygon share at most
    # one edge, so the pair names the diagonal)
    for e in list(owner):
        ps = owner.get(e)
        if ps is None or len(ps) != 2:
            continue
        a, b = sorted(ps)
        joined = _join(pieces[a], pieces[b], v)
        if joined is None:
            continue
        del owner[e]
        cyc = pieces.pop(b)
        for k in range(len(cyc)):
            edge = frozenset((cyc[k], cyc[(k + 1) % len(cyc)]))
            if edge in owner:
                owner[edge].discard(b)
                owner[edge].add(a)
        pieces[a] = joined
    return [v[pieces[t]] for t in sorted(pieces)]


def _join(pa: list[int], pb: list[int], v: np.ndarray) -> list[int] | None:
    """The union of two index cycles sharing an edge, if it is convex."""
    na, nb = len(pa), len(pb)
    for i in range(na):
        x, y = pa[i], pa[(i + 1) % na]
        for j in range(nb):
            if pb[j] == y and pb[(j + 1) % nb] == x:
                # walk pa from y round to x, then pb from x round to y (exclusive ends)
                cyc = [pa[(i + 1 + k) % na] for k in range(na)]  # starts at y, ends at x
                rest = [pb[(j + 2 + k) % nb] for k in range(nb - 2)]
                union = cyc + rest
                if _is_convex(v[union]):
                    return union
    return None


def halfplanes(piece: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A (m, 2), b (m,)) with unit outward normals: the piece is ``A x <= b``."""
    v = np.asarray(piece, dtype=float)
    e = np.roll(v, -1, axis=0) - v
    n = np.column_stack([e[:, 1], -e[:, 0]])
    L = np.linalg.norm(n, axis=1)
    keep = L > 1e-12
    n = n[keep] / L[keep, None]
    return n, np.einsum("ij,ij->i", n, v[keep])


def signed_distance(point, piece: np.ndarray) -> float:
    """Signed distance [m] from a point to a convex piece: negative inside (the depth),
    positive outside (the Euclidean distance)."""
    p = np.asarray(point, dtype=float)
    A, b = halfplanes(piece)
    s = A @ p - b
    if np.all(s <= 0):
        return float(s.max())
    return outside_distance(p, piece)


def outside_distance(point, polygon: np.ndarray) -> float:
    """Distance [m] from a point to a polygon's boundary (ignores which side)."""
    p = np.asarray(point, dtype=float)
    v = np.asarray(polygon, dtype=float)
    a, b = v, np.roll(v, -1, axis=0)
    ab = b - a
    t = np.clip(
        np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1
    )
    d = a + t[:, None] * ab - p
    return float(np.sqrt(np.min(np.einsum("ij,ij->i", d, d))))


def convex_separation(P: np.ndarray, Q: np.ndarray) -> tuple[float, np.ndarray]:
    """Separation of two convex polygons along the best of their edge normals.

    Returns (gap [m], unit normal n): ``min(n . Q) - max(n . P) = gap``; the polygons are
    disjoint iff gap > 0 for some edge normal (separating axis theorem), and then gap is
    a lower bound on their distance.
    """
    best, best_n = -math.inf, np.array([1.0, 0.0])
    for src, sign in ((P, 1.0), (Q, -1.0)):
        A, _ = halfplanes(src)
        for n in A:
            n = sign * n
            gap = float(np.min(Q @ n) - np.max(P @ n))
            if gap > best:
                best, best_n = gap, n
    return best, best_n


def polygon_clearance(P: np.ndarray, Q: np.ndarray) -> float:
    """Signed clearance [m] between two convex polygons: their distance when disjoint,
    minus the separating-axis overlap when they intersect."""
    gap, _ = convex_separation(P, Q)
    if gap <= 0:
        return gap
    d = min(
        min(outside_distance(p, Q) for p in P),
        min(outside_distance(q, P) for q in Q),
    )
    return float(d)
