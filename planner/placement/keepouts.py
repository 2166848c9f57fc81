"""The keep-outs of a placement, packed for vectorised clearances and indexed by place.

A placement's keep-outs arrive as polygons; each is cut into convex pieces
(:func:`planner.placement.convex.convex_pieces`) and every piece is stored once in padded
arrays (vertices, unit outward normals, offsets) so that the clearance of a footprint
from many pieces is one numpy expression, not a Python loop per piece. A test of every
piece's bounding circle (a k-d tree over them, for many pieces) answers "which pieces
come within r of this point", so each
step of the search looks only at the pieces that can matter there: the cost of a
placement grows with the keep-outs near the poses it visits, plus one linear pass to
build. Pieces that cannot touch the footprint anywhere its origin may go are dropped when
the model is built (:meth:`KeepOuts.pruned`).

Padding repeats a piece's last vertex (a zero-length edge, harmless for distances) and
its first normal (harmless for the maximum over normals).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from planner.placement.convex import convex_pieces, halfplanes

__all__ = ["KeepOuts"]

_CHUNK = 2_000_000  # elements per intermediate array of the vectorised clearances
_BRUTE_MAX = 4096
"""Pieces up to which :meth:`KeepOuts.near` tests every piece's bounding circle rather
than query the k-d tree (the same answer; below this the query's overhead costs more)."""


class KeepOuts:
    """Convex pieces of keep-out polygons.

    Attributes:
        owner: (P,) the keep-out (its index in the problem file) each piece cuts from.
        pieces: the P pieces, (m_i, 2) counter-clockwise vertices [m].
        V: (P, m, 2) the vertices, padded (counts: (P,) how many are the piece's own);
            A: (P, m, 2) unit outward normals and b (P, m) offsets (the piece is
            ``A x <= b``), padded.
        centre: (P, 2) and radius: (P,) each piece's bounding circle [m].
    """

    def __init__(self, owner: Sequence[int], pieces: Sequence[np.ndarray]):
        self.owner = np.asarray(owner, dtype=int).reshape(-1)
        self.pieces = [np.asarray(p, dtype=float) for p in pieces]
        n = len(self.pieces)
        m = max((len(p) for p in self.pieces), default=1)
        self.V = np.zeros((n, m, 2))
        self.A = np.zeros((n, m, 2))
        self.b = np.zeros((n, m))
        self.centre = np.zeros((n, 2))
        self.radius = np.zeros(n)
        self.counts = np.array([len(p) for p in self.pieces], dtype=int)
        self._planes = []
        for i, p in enumerate(self.pieces):
            k = len(p)
            self.V[i, :k], self.V[i, k:] = p, p[-1]
            A, b = halfplanes(p)
            self._planes.append((A, b))
            j = len(A)
            self.A[i, :j], self.A[i, j:] = A, A[0]
            self.b[i, :j], self.b[i, j:] = b, b[0]
            lo, hi = p.min(axis=0), p.max(axis=0)
            self.centre[i] = 0.5 * (lo + hi)
            self.radius[i] = float(np.max(np.linalg.norm(p - self.centre[i], axis=1)))
        # each edge's vector to the next vertex and its squared length (_points_segments)
        self._AB = np.roll(self.V, -1, axis=1) - self.V
        self._L2 = np.maximum((self._AB * self._AB).sum(-1), 1e-300)
        self._tree = cKDTree(self.centre) if n else None
        self._near: dict = {}
        self._r_max = float(self.radius.max()) if n else 0.0

    @classmethod
    def from_polygons(cls, polygons: Sequence) -> KeepOuts:
        """The convex pieces of every keep-out polygon (validated, counter-clockwise)."""
        owner, pieces = [], []
        for k, K in enumerate(polygons):
            for P in convex_pieces(np.asarray(K, dtype=float)):
                owner.append(k)
                pieces.append(P)
        return cls(owner, pieces)

    def pruned(self, area_pieces: Sequence[np.ndarray], reach: float) -> KeepOuts:
        """The pieces that come within ``reach`` [m] of the union of convex ``area_pieces``
        (where the origin of the footprint may go; ``reach``: the footprint's radius plus
        the largest clearance asked for). The others cannot touch the footprint of any
        pose whose origin is in the area."""
        if not len(self) or not area_pieces:
            return self
        keep = np.zeros(len(self), dtype=bool)
        for P in area_pieces:
            A, b = halfplanes(P)
            # a lower bound on the distance from the piece's circle to the area piece:
            # the distance of its centre from the area, less its radius
            gap = _point_convex_distance(self.centre, P, A, b) - self.radius
            keep |= gap <= reach
        idx = np.nonzero(keep)[0]
        return KeepOuts(self.owner[idx], [self.pieces[i] for i in idx])

    def __len__(self) -> int:
        return len(self.pieces)

    def planes(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) of piece i, unpadded."""
        return self._planes[i]

    def near(self, points: np.ndarray, reach: float) -> np.ndarray:
        """Sorted indices of the pieces whose bounding circle comes within ``reach`` [m] of
        the bounding circle of ``points`` (N, 2)."""
        if not len(self):
            return np.zeros(0, dtype=int)
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        key = (pts.tobytes(), float(reach))
        got = self._near.get(key)
        if got is not None:  # the search asks again about the pose it just judged
            return got
        got = self._near_query(pts, reach)
        if len(self._near) >= 16:
            self._near.clear()
        self._near[key] = got
        return got

    def _near_query(self, pts: np.ndarray, reach: float) -> np.ndarray:
        if len(pts) == 1:  # the circle of one point: the point itself (exactly)
            c, r = pts[0], float(reach)
        else:
            c = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
            r = float(np.max(np.linalg.norm(pts - c, axis=1))) + reach
        if not math.isfinite(r):
            return np.arange(len(self))
        if len(self) <= _BRUTE_MAX:  # every piece's circle: cheaper than the tree's query
            d = np.linalg.norm(self.centre - c, axis=1) - self.radius
            return np.flatnonzero(d <= r)
        cand = np.asarray(self._tree.query_ball_point(c, r + self._r_max), dtype=int)
        if not len(cand):
            return cand
        d = np.linalg.norm(self.centre[cand] - c, axis=1) - self.radius[cand]
        return np.sort(cand[d <= r])

    # ------------------------------------------------------------ polygon footprints

    def polygon_gaps(self, feet: Sequence[np.ndarray], o: np.ndarray, th: np.ndarray, idx):
        """Separating-axis gaps (N, S) [m] between a footprint at poses (origins o (N, 2),
        yaws th (N,)) and the pieces idx (S,): for each pair the largest gap along an edge
        normal of either (positive: disjoint, and at least that far apart), the smallest
        over the footprint's convex pieces ``feet`` (each (m, 2) in the footprint's frame;
        a single vertex for a footprint that is a point)."""
        o = np.atleast_2d(o)
        th = np.broadcast_to(np.asarray(th, dtype=float), (len(o),))
        idx = np.asarray(idx, dtype=int)
        out = np.full((len(o), len(idx)), np.inf)
        if not len(idx):
            return out
        V, A, b = self.V[idx], self.A[idx], self.b[idx]
        c, s = np.cos(th), np.sin(th)
        for F in feet:
            F = np.asarray(F, dtype=float)
            step = max(1, _CHUNK // max(1, len(idx) * V.shape[1] * len(F)))
            for r0 in range(0, len(o), step):
                sl = slice(r0, r0 + step)
                cc, ss = c[sl, None], s[sl, None]
                Fw = np.stack([cc * F[:, 0] - ss * F[:, 1], ss * F[:, 0] + cc * F[:, 1]], -1)
                Fw = Fw + o[sl, None, :]  # (n, f, 2)
                n, f = Fw.shape[:2]
                S, m = A.shape[:2]
                # the pieces' normals: min over footprint vertices of a . x - b
                proj = (Fw.reshape(n * f, 2) @ A.reshape(S * m, 2).T).reshape(n, f, S, m)
                gap = (proj.min(axis=1) - b[None]).max(axis=2)
                if len(F) >= 3:
                    AF = _normals(F)
                    AFw = np.stack(
                        [cc * AF[:, 0] - ss * AF[:, 1], ss * AF[:, 0] + cc * AF[:, 1]], -1
                    )  # (n, j, 2)
                    j = AFw.shape[1]
                    kk = (AFw.reshape(n * j, 2) @ V.reshape(S * m, 2).T).reshape(n, j, S, m)
                    ff = np.einsum("njk,nfk->njf", AFw, Fw).max(axis=2)  # (n, j)
                    gap = np.maximum(gap, (kk.min(axis=3) - ff[:, :, None]).max(axis=1))
                out[sl] = np.minimum(out[sl], gap)
        return out

    def polygon_edges(self, feet: Sequence[np.ndarray], o: np.ndarray, th: float, idx) -> list:
        """For one pose and each piece in idx: (gap, edge), the separating-axis edge that
        separates the footprint from the piece most, ``("K", j)`` (edge j of the piece)
        or ``("F", f, j)`` (edge j of footprint piece f), and its gap [m]."""
        idx = np.asarray(idx, dtype=int)
        if not len(idx):
            return []
        c, s = math.cos(th), math.sin(th)
        R = np.array([[c, -s], [s, c]])
        best_gap = np.full(len(idx), -np.inf)
        # the edge of each row: "K" (foot = -1) or "F" of footprint piece foot; its index
        foot = np.full(len(idx), -2)
        edge = np.zeros(len(idx), dtype=int)
        rows = np.arange(len(idx))
        for fi, F in enumerate(feet):
            F = np.asarray(F, dtype=float)
            Fw = F @ R.T + o
            g = np.einsum("fk,sjk->sjf", Fw, self.A[idx]).min(axis=2) - self.b[idx]  # (S, m)
            # the padding repeats each piece's first plane, so the first largest entry of
            # a row is among the piece's own planes
            j = np.argmax(g, axis=1)
            better = g[rows, j] > best_gap
            best_gap[better], foot[better], edge[better] = g[rows, j][better], -1, j[better]
            if len(F) >= 3:
                AF = _normals(F)
                AFw = AF @ R.T
                kk = np.einsum("jk,svk->sjv", AFw, self.V[idx]).min(axis=2)  # (S, j)
                g2 = kk - (Fw @ AFw.T).max(axis=0)[None]
                j2 = np.argmax(g2, axis=1)
                better = g2[rows, j2] > best_gap
                best_gap[better], foot[better], edge[better] = g2[rows, j2][better], fi, j2[better]
        best = [
            None if f == -2 else ("K", j) if f == -1 else ("F", f, j)
            for f, j in zip(foot.tolist(), edge.tolist(), strict=True)
        ]
        return list(zip(best_gap.tolist(), best, strict=True))

    def polygon_clearance(self, feet: Sequence[np.ndarray], o: np.ndarray, th: float, idx):
        """(S,) signed clearance [m] of the footprint at one pose from each piece in idx:
        the distance when disjoint, minus the separating-axis overlap when they meet."""
        idx = np.asarray(idx, dtype=int)
        if not len(idx):
            return np.zeros(0)
        gap = self.polygon_gaps(feet, np.atleast_2d(o), np.array([th]), idx)[0]
        c, s = math.cos(th), math.sin(th)
        R = np.array([[c, -s], [s, c]])
        dist = np.full(len(idx), np.inf)
        for F in feet:
            Fw = np.asarray(F, dtype=float) @ R.T + o
            d1 = _points_segments(Fw[None], self.V[idx])  # footprint vertices to piece edges
            dist = np.minimum(dist, d1.min(axis=1))
            if len(Fw) >= 2:
                d2 = _points_segments(self.V[idx], Fw[None])  # piece vertices to its edges
                dist = np.minimum(dist, d2.min(axis=1))
        return np.where(gap <= 0, gap, dist)

    # ------------------------------------------------------------------ disc footprints

    def point_distances(self, P: np.ndarray, idx) -> np.ndarray:
        """Signed distance (N, S) [m] from points P (N, 2) to the pieces idx: negative
        inside (the depth), positive outside (the Euclidean distance)."""
        P = np.atleast_2d(np.asarray(P, dtype=float))
        idx = np.asarray(idx, dtype=int)
        out = np.empty((len(P), len(idx)))
        if not len(idx):
            return out
        V, A, b = self.V[idx], self.A[idx], self.b[idx]
        step = max(1, _CHUNK // max(1, len(idx) * V.shape[1]))
        for r0 in range(0, len(P), step):
            pts = P[r0 : r0 + step]
            depth = (np.einsum("nk,sjk->nsj", pts, A) - b[None]).max(axis=2)
            dist = _points_segments(pts[None], V, self._AB[idx], self._L2[idx]).T  # (n, S)
            out[r0 : r0 + step] = np.where(depth <= 0, depth, dist)
        return out

    def any_within(self, P: np.ndarray, r: float) -> np.ndarray:
        """(N,) whether some piece's signed distance from the point P[i] (N, 2) is below
        r [m]: :meth:`point_distances` on the pairs whose bounding circles come that close
        only (a k-d tree over the points), so a cluttered floor costs about its pieces
        times their neighbouring points, not every point against every piece."""
        P = np.atleast_2d(np.asarray(P, dtype=float))
        out = np.zeros(len(P), dtype=bool)
        if not len(P) or not len(self):
            return out
        tree = cKDTree(P)
        near = tree.query_ball_point(self.centre, self.radius + max(r, 0.0) + 1e-9)
        for s, idx in enumerate(near):
            idx = np.asarray(idx, dtype=int)
            idx = idx[~out[idx]]
            if len(idx):
                out[idx] |= self.point_distances(P[idx], [s])[:, 0] < r
        return out

    def nearest_points(self, p: np.ndarray, idx) -> np.ndarray:
        """(S, 2) the boundary point of each piece in idx nearest the point p (2,)."""
        idx = np.asarray(idx, dtype=int)
        a = self.V[idx]
        ab = self._AB[idx]
        L2 = np.maximum(np.einsum("sjk,sjk->sj", ab, ab), 1e-300)
        t = np.clip(np.einsum("sjk,sjk->sj", p[None, None] - a, ab) / L2, 0.0, 1.0)
        proj = a + t[..., None] * ab
        d = np.linalg.norm(proj - p, axis=2)
        return proj[np.arange(len(idx)), np.argmin(d, axis=1)]

    def per_keep_out(self, values: np.ndarray, idx) -> tuple[np.ndarray, np.ndarray]:
        """The keep-outs (K,) of the pieces idx (S,, sorted) and the smallest of ``values``
        (N, S) over each one's pieces (N, K)."""
        idx = np.asarray(idx, dtype=int)
        if not len(idx):
            return np.zeros(0, dtype=int), np.zeros((len(values), 0))
        owners, starts = np.unique(self.owner[idx], return_index=True)
        return owners, np.minimum.reduceat(values, starts, axis=1)


_NORMALS: dict = {}


def _normals(F: np.ndarray) -> np.ndarray:
    """The unit outward normals of a footprint piece (cached: the footprint is fixed)."""
    key = F.tobytes()
    got = _NORMALS.get(key)
    if got is None:
        if len(_NORMALS) > 256:
            _NORMALS.clear()
        got = _NORMALS[key] = halfplanes(F)[0]
    return got


def _points_segments(pts: np.ndarray, polys: np.ndarray, ab=None, L2=None) -> np.ndarray:
    """(S, v) distance from each of the points pts (S or 1, v, 2) to the closed boundary
    of the polygon polys[s] (S or 1, m, 2): the smallest over its edges (``ab``: (S, m, 2)
    each edge's vector and ``L2``: (S, m) its squared length, if already known)."""
    a = polys[:, None, :, :]  # (S, 1, m, 2)
    if ab is None:
        ab = np.roll(polys, -1, axis=1) - polys
        L2 = np.maximum((ab * ab).sum(-1), 1e-300)
    ab, L2 = ab[:, None, :, :], L2[:, None, :]
    rel = pts[:, :, None, :] - a  # (S, v, m, 2)
    t = np.clip((rel * ab).sum(-1) / L2, 0.0, 1.0)
    d = rel - t[..., None] * ab
    return np.sqrt((d * d).sum(-1).min(axis=2))


def _point_convex_distance(P: np.ndarray, piece: np.ndarray, A, b) -> np.ndarray:
    """(N,) Euclidean distance from points to a convex piece (0 inside)."""
    depth = (P @ A.T - b).max(axis=1)
    d = _points_segments(P[None], piece[None])[0]
    return np.where(depth <= 0, 0.0, d)
