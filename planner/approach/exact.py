"""The best approach with the tool point exactly on the target, and its certified bound.

At a fixed tool point the arm can still choose pan (inside an interval: the tool point's
offset from the roll axis lets the arm plane turn a little, up to asin(7.9 mm / r) on the
SO-101), the roll angle that goes with it (two roots), the planar angle beta of the wrist
and the elbow branch. The tool axis is then ``R_base_J1(q0) Rz(beta) h(q4)`` (see
:mod:`planner.analytic`). For a fixed pan and roll the axis sweeps a circle as beta turns,
so its distance to a required axis is a closed-form function of beta; the joint limits cut
that circle into arcs, whose ends are closed-form roots. Minimising over pan (samples
spread evenly in roll, three more inside every step with an infeasible end, then Brent's
minimisation on the bracket of every local minimum) gives the smallest approach error
reachable with the tool point exactly on the target, together with a configuration that
attains it. Where shoulder_lift, elbow_flex and wrist_flex are all at a limit the arm is
rigid but for pan and roll; those poses' tool points form surfaces no pan sample meets,
and are solved in closed form (:attr:`planner.analytic.PlanarArm.flex_corners`).

The certified lower bound is that minimum over the reachable-axis set, less the widest
final bracket (in pan and in roll) and the arcs' rounding (each bounds how much the
sampled minimum can exceed the true one, since the axis moves at most one radian per
radian of pan or beta). The attained error is measured on the returned configuration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from planner.analytic import PlanarArm, planar_arm
from planner.analytic import kernels as K
from planner.approach.sets import ApproachSet
from planner.errors import InputError
from planner.jit import held_call
from planner.model import Robot, require_robot

__all__ = [
    "MAX_FIGURE_ROWS",
    "MAX_QUERIES",
    "ExactApproach",
    "ExactRows",
    "best_approach",
    "best_approach_errors",
    "best_approaches",
    "exact_rows",
]

MAX_QUERIES = 250_000
"""Most (point, set) queries of one :func:`best_approaches` / :func:`exact_rows` call (as
:func:`planner.ik.solve_ik_batch` takes at most): about 0.1 ms and 1.2 kB each, half a
minute at the bound (10^7 points had taken 5.3 GB after 17 minutes)."""

MAX_FIGURE_ROWS = 1_000_000
"""Most rows of one :func:`best_approach_errors` call (no seeds kept: about 0.3 kB a row;
the landing Monte Carlo of ``planner base`` makes at most this many)."""

_N_PAN = 17  # pan samples per reachable pan interval (and roll root), spread evenly in roll
_ZOOM_EVALS = 108  # most circles the refinement of one local minimum may evaluate
_PAN_TOL = 2e-5  # [rad] final width of the pan bracket


@dataclass(frozen=True)
class ExactApproach:
    """The best approach with the tool point exactly on the target.

    Attributes:
        reachable: whether any configuration inside the limits puts the tool point there.
        error_rad: approach error of ``q`` (measured on q) [rad]; inf when unreachable.
        lower_bound_rad: certified lower bound on the approach error at this position.
        q: (5,) the configuration [rad], or None.
        axis: (3,) the tool axis it attains, or None.
        azimuth_error_rad: the part that no pitch can remove: the smallest angle between
            the required set and any arm plane the arm can turn to at this point.
        pan_intervals_rad: the pan intervals that reach the point laterally.
        seeds: the best exact-position configuration of every branch (pan interval, roll
            root, elbow): the starting points for the weighted problem.
    """

    reachable: bool
    error_rad: float
    lower_bound_rad: float
    q: np.ndarray | None
    axis: np.ndarray | None
    azimuth_error_rad: float
    pan_intervals_rad: tuple[tuple[float, float], ...] = field(default=())
    seeds: tuple[np.ndarray, ...] = field(default=(), repr=False)

    @property
    def pan_half_width_rad(self) -> float:
        """Half the widest reachable pan interval: how far the arm plane can turn about
        the radial direction with the tool point on the target."""
        return (
            max((b - a) / 2 for a, b in self.pan_intervals_rad) if self.pan_intervals_rad else 0.0
        )


@dataclass(frozen=True)
class ExactRows:
    """:func:`best_approaches`' answers as arrays, one row per query (what the batched
    solver reads; :meth:`row` gives one as an :class:`ExactApproach`).

    Attributes:
        reachable: (Q,) whether any configuration inside the limits puts the tool point
            there.
        error_rad, lower_bound_rad: (Q,) as in :class:`ExactApproach` (inf out of reach).
        q, axis: (Q, 5) and (Q, 3); NaN out of reach.
        azimuth_error_rad: (Q,).
        intervals, n_intervals: (Q, 6, 2) the reachable pan intervals of each row, and
            their number (Q,).
        seeds, n_seeds: (Q, K, 5) every branch's best configuration, rows 0 ..
            n_seeds - 1 of each query (none out of reach).
    """

    reachable: np.ndarray
    error_rad: np.ndarray
    lower_bound_rad: np.ndarray
    q: np.ndarray
    axis: np.ndarray
    azimuth_error_rad: np.ndarray
    intervals: np.ndarray
    n_intervals: np.ndarray
    seeds: np.ndarray
    n_seeds: np.ndarray

    def __len__(self) -> int:
        return len(self.reachable)

    @property
    def pan_half_width_rad(self) -> np.ndarray:
        """(Q,) :attr:`ExactApproach.pan_half_width_rad` of every row."""
        k = np.arange(self.intervals.shape[1])[None, :] < self.n_intervals[:, None]
        half = np.where(k, 0.5 * (self.intervals[:, :, 1] - self.intervals[:, :, 0]), -np.inf)
        return np.maximum(half.max(axis=1, initial=-np.inf), 0.0)

    def row(self, i: int) -> ExactApproach:
        """Row i as an :class:`ExactApproach`."""
        az = float(self.azimuth_error_rad[i])
        pieces = tuple(map(tuple, self.intervals[i, : self.n_intervals[i]].tolist()))
        if not self.reachable[i]:
            return ExactApproach(False, math.inf, math.inf, None, None, az, pieces)
        return ExactApproach(
            reachable=True,
            error_rad=float(self.error_rad[i]),
            lower_bound_rad=float(self.lower_bound_rad[i]),
            q=self.q[i],
            axis=self.axis[i],
            azimuth_error_rad=az,
            pan_intervals_rad=pieces,
            seeds=tuple(self.seeds[i, : self.n_seeds[i]]),
        )

    def take(self, idx: np.ndarray) -> ExactRows:
        """The rows idx, in that order."""
        return ExactRows(*(getattr(self, f.name)[idx] for f in fields(self)))

    @classmethod
    def from_answers(cls, answers: Sequence[ExactApproach]) -> ExactRows:
        """The rows of a list of :class:`ExactApproach` (the inverse of :meth:`row`)."""
        Q = len(answers)
        k = max((len(a.seeds) for a in answers), default=0)
        seeds = np.zeros((Q, max(1, k), 5))
        n_seeds = np.zeros(Q, dtype=np.int64)
        q = np.full((Q, 5), np.nan)
        axis = np.full((Q, 3), np.nan)
        intervals = np.zeros((Q, 6, 2))
        n_intervals = np.zeros(Q, dtype=np.int64)
        for i, a in enumerate(answers):
            if a.reachable:
                q[i], axis[i] = a.q, a.axis
                n_seeds[i] = len(a.seeds)
                if a.seeds:
                    seeds[i, : len(a.seeds)] = a.seeds
            n_intervals[i] = len(a.pan_intervals_rad)
            if a.pan_intervals_rad:
                intervals[i, : n_intervals[i]] = a.pan_intervals_rad
        return cls(
            reachable=np.array([a.reachable for a in answers], dtype=bool),
            error_rad=np.array([a.error_rad for a in answers], dtype=float),
            lower_bound_rad=np.array([a.lower_bound_rad for a in answers], dtype=float),
            q=q,
            axis=axis,
            azimuth_error_rad=np.array([a.azimuth_error_rad for a in answers], dtype=float),
            intervals=intervals,
            n_intervals=n_intervals,
            seeds=seeds,
            n_seeds=n_seeds,
        )


def best_approaches(
    robot: Robot | PlanarArm,
    P: np.ndarray,
    sets: Sequence[ApproachSet] | ApproachSet,
    *,
    pan_samples: int = _N_PAN,
    seeds: bool = True,
    pose_first: bool = True,
) -> list[ExactApproach]:
    """:func:`best_approach` for many queries at once: point ``P[i]`` with ``sets[i]`` (one
    set is used for every point).

    Args:
        P: (Q, 3) tool points [m], base frame.
        sets: Q approach sets, or one.
        pan_samples: pan samples per reachable pan piece and roll root before zooming in.
        seeds: also return every branch's best configuration (for the weighted IK).
        pose_first: where the arm attains a set's centre axis exactly (closed form), answer
            with those configurations at once (error zero up to rounding, bound 0): their
            seeds are then those exact configurations only, not every branch's best.
    """
    rows = exact_rows(robot, P, sets, pan_samples=pan_samples, seeds=seeds, pose_first=pose_first)
    return [rows.row(i) for i in range(len(rows))]


def exact_rows(
    robot: Robot | PlanarArm,
    P: np.ndarray,
    sets: Sequence[ApproachSet] | ApproachSet,
    *,
    pan_samples: int = _N_PAN,
    seeds: bool = True,
    pose_first: bool = True,
) -> ExactRows:
    """:func:`best_approaches` as arrays (:class:`ExactRows`), without a result object per
    query; the same arguments."""
    arm = robot if isinstance(robot, PlanarArm) else planar_arm(require_robot(robot))
    # a writeable copy: numba compiles a read-only array as another type, another kernel
    P = np.array(P, dtype=float, order="C")
    if P.ndim != 2 or P.shape[1] != 3 or not np.isfinite(P).all():
        raise InputError(f"target points must be finite (Q, 3), got shape {P.shape}")
    Q = len(P)
    _check_rows(Q, MAX_QUERIES, "points")
    if isinstance(sets, ApproachSet):
        centres = np.ascontiguousarray(np.broadcast_to(sets.centre, (Q, 3)), dtype=float)
        los = np.full(Q, sets.min_angle_rad, dtype=float)
        his = np.full(Q, sets.max_angle_rad, dtype=float)
    else:
        sets = _set_list(sets)
        if len(sets) != Q:
            raise InputError(f"{Q} points but {len(sets)} approach sets")
        if not all(isinstance(st, ApproachSet) for st in sets):
            raise InputError(
                "approach sets must be ApproachSet objects (ApproachSet.single(axis) for one axis)"
            )
        centres = np.ascontiguousarray([st.centre for st in sets], dtype=float).reshape(Q, 3)
        los = np.array([st.min_angle_rad for st in sets], dtype=float)
        his = np.array([st.max_angle_rad for st in sets], dtype=float)
    if isinstance(pan_samples, bool) or not isinstance(pan_samples, (int, np.integer)):
        raise InputError(f"pan_samples must be a whole number >= 3, got {pan_samples!r}")
    if not 3 <= pan_samples <= 10_000:  # it was raised to 3 without a word
        raise InputError(f"pan_samples must be from 3 to 10,000, got {pan_samples}")
    a = _analysis(arm, P, centres, los, his, int(pan_samples), pose_first, seeds)
    iv, n_iv = held_call(K.pan_intervals_many, arm.packed, P)
    ok = a.ok
    # the flex-limit corner's configuration first where it gave the answer
    seed_q, n_seeds = a.seed_q, a.n_seeds.copy()
    if a.corner.any():
        c = np.flatnonzero(a.corner)
        seed_q = np.concatenate([a.seed_q, np.zeros((Q, 1, 5))], axis=1)
        seed_q[c, 0] = a.q[c]
        seed_q[c, 1:] = a.seed_q[c]
        n_seeds[c] += 1
    n_seeds[~ok] = 0
    return ExactRows(
        reachable=ok.copy(),
        error_rad=np.where(ok, a.error, math.inf),
        lower_bound_rad=np.where(ok, a.bound, math.inf),
        q=np.where(ok[:, None], a.q, np.nan),
        axis=np.where(ok[:, None], a.axis, np.nan),
        azimuth_error_rad=a.azimuth.astype(float),
        intervals=iv,
        n_intervals=n_iv,
        seeds=seed_q,
        n_seeds=n_seeds,
    )


def _set_list(sets) -> list:
    """A sequence of approach sets as a list, or a one-line error (a name such as 'down' was
    read as a sequence of four; None raised a TypeError)."""
    if isinstance(sets, (str, bytes)) or not hasattr(sets, "__iter__"):
        raise InputError(
            "approach sets must be an ApproachSet or a sequence of them "
            f"(ApproachSet.single(axis) for one axis), got the {type(sets).__name__} {sets!r:.60}"
        )
    return list(sets)


def _check_rows(n: int, bound: int, what: str) -> None:
    if n > bound:
        raise InputError(
            f"{n:,} {what} in one call; at most {bound:,} (take them a part at a time)"
        )


@dataclass(frozen=True)
class _Analysis:
    """The arrays behind :func:`best_approaches` and :func:`best_approach_errors`, per row:
    the configuration, its axis, whether any was found, its error, the certified bound,
    the azimuth error, every branch's seeds and their count, and whether the flex-limit
    corners gave the answer."""

    q: np.ndarray
    axis: np.ndarray
    ok: np.ndarray
    error: np.ndarray
    bound: np.ndarray
    azimuth: np.ndarray
    seed_q: np.ndarray
    n_seeds: np.ndarray
    corner: np.ndarray


def _analysis(arm, P, centres, los, his, n_pan, pose_first, seeds) -> _Analysis:
    """The exact-position analysis of rows P (Q, 3) with bands (centres, los, his): the pan
    search (:func:`planner.analytic.kernels.exact_many`), the configurations behind it,
    the attained errors (each band's own distance, row by row in one call) and the
    flex-limit corners."""
    out, branch = held_call(
        K.exact_many,
        arm.packed,
        P,
        centres,
        los,
        his,
        n_pan,
        _ZOOM_EVALS,
        _PAN_TOL,
        bool(pose_first),
    )
    qbest, axes, ok, seed_q, n_seeds = held_call(
        K.exact_finish, arm.packed, P, out, branch, bool(seeds)
    )
    errors = K.band_distances_rows(axes, centres, los, his) if len(P) else np.zeros(0)
    bound = np.maximum(0.0, out[:, 0] - out[:, 4])
    azimuth = out[:, 5].copy()
    corner = _flex_corners(arm, P, centres, los, his, qbest, axes, ok, errors, bound, azimuth)
    return _Analysis(qbest, axes, ok, errors, bound, azimuth, seed_q, n_seeds, corner)


_ON_TARGET_M = 1e-10
"""[m] A flex-limit corner's tool point this close to the target counts as on it."""


def _flex_corners(arm, P, centres, los, his, qbest, axes, ok, errors, bound, azimuth):
    """Where the arm reaches a target with shoulder_lift, elbow_flex and wrist_flex all at
    a limit (:func:`planner.analytic.kernels.flex_corners_many`) with a smaller error
    than the scan found, or where the scan found none: that configuration, in place of
    qbest, axes, ok and errors, and the bound and the azimuth error at most its error.
    Returns the rows replaced.

    With those three joints at their limits the tool points form a surface of pan and
    roll, which no sampling of the arm plane meets (of 3,000 tool points of random such
    poses of the SO-101, the scan alone found 10 out of reach, and the weighted search
    none of them)."""
    if not len(P):
        return np.zeros(0, dtype=bool)
    qc, ac, found = held_call(
        K.flex_corners_many,
        arm.packed,
        arm.flex_corners,
        P,
        centres,
        los,
        his,
        _ON_TARGET_M,
    )
    if not found.any():
        return found
    ec = K.band_distances_rows(np.where(found[:, None], ac, 1.0), centres, los, his)
    better = found & (~ok | (ec < errors))
    qbest[better], axes[better], errors[better] = qc[better], ac[better], ec[better]
    ok[better] = True
    bound[better] = np.minimum(bound[better], ec[better])
    azimuth[better] = np.minimum(azimuth[better], ec[better])
    return better


def best_approach_errors(
    robot: Robot | PlanarArm,
    P: np.ndarray,
    centres: np.ndarray,
    min_angles_rad: np.ndarray,
    max_angles_rad: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`best_approaches` reduced to its figures, for many rows at once: no result
    objects, no seeds, no pan intervals (the rows of a Monte Carlo run).

    Args:
        P: (Q, 3) tool points [m], base frame.
        centres: (Q, 3) unit centres of the approach bands; min_angles_rad,
            max_angles_rad: (Q,) their angles (an :class:`ApproachSet`'s ``centre``,
            ``min_angle_rad``, ``max_angle_rad``).

    Returns:
        (reachable (Q,) bool, error_rad (Q,) the attained exact-position approach error,
        inf where unreachable, azimuth_error_rad (Q,)): what :func:`best_approaches` says
        for those rows.
    """
    arm = robot if isinstance(robot, PlanarArm) else planar_arm(require_robot(robot))
    P = np.ascontiguousarray(P, dtype=float)
    C = np.ascontiguousarray(centres, dtype=float)
    Q = len(P)
    if P.ndim != 2 or P.shape[1] != 3 or not np.isfinite(P).all() or C.shape != (Q, 3):
        raise InputError(
            f"target points and centres must be finite (Q, 3), got {P.shape}, {C.shape}"
        )
    _check_rows(Q, MAX_FIGURE_ROWS, "rows")
    los = np.ascontiguousarray(np.broadcast_to(min_angles_rad, (Q,)), dtype=float)
    his = np.ascontiguousarray(np.broadcast_to(max_angles_rad, (Q,)), dtype=float)
    a = _analysis(arm, P, C, los, his, _N_PAN, True, False)
    return a.ok, np.where(a.ok, a.error, np.inf), a.azimuth


def best_approach(
    robot: Robot | PlanarArm, p: np.ndarray, sets: Sequence[ApproachSet] | ApproachSet
) -> list[ExactApproach] | ExactApproach:
    """The smallest approach error with the tool point exactly at p, for each set.

    Args:
        robot: the arm (or its :class:`~planner.analytic.PlanarArm`).
        p: (3,) tool point [m], base frame.
        sets: one approach set or several (they share the work for the point).

    Returns:
        One :class:`ExactApproach` per set (or a single one for a single set).
    """
    single = isinstance(sets, ApproachSet)
    sets_l = [sets] if single else _set_list(sets)
    p = np.asarray(p, dtype=float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise InputError(f"target point must be three finite numbers, got {p!r}")
    out = best_approaches(robot, np.broadcast_to(p, (len(sets_l), 3)), sets_l)
    return out[0] if single else out
