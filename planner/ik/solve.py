"""Exact weighted inverse kinematics: the global solve, seeds to answer.

The problem, for a target tool point p* [m] and a required approach a* (unit):

    minimise    w_p |p(q) - p*|^2 + w_a |a(q) - a*|^2 + w_r |x(q) - x*|^2 + w_q |q - q_ref|^2
    subject to  lower <= q <= upper                     (and p(q) = p* in exact mode)

with p(q) the tool point, a(q) the tool (approach) axis and x(q) the jaw direction (tool x),
the last two terms optional. :func:`build_ik_nlp` builds it as a CasADi NLP; IPOPT solves it.
The default solver runs a projected Newton method with the exact Hessian of the same cost
from every seed (compiled, over every target of a batch in one pass), checks the
first-order optimality conditions of the result, and hands any seed that does not pass
to IPOPT. :func:`solve_ik_batch` is the one implementation; :func:`solve_ik` is it on one
target.

Seeds come from the analytic branches (:mod:`planner.approach`): the best exact-position
configuration of every pan/roll/elbow branch (for targets out of reach, a fixed spread of
postures aimed at the target), and from a box spread over the joints, a few Newton steps
each, whose best few go on. The box is not a formality: on 2,000 random reachable targets
with random axes it found a lower cost than every branch's seed on 121 of them (the
weighted optimum trades millimetres of position for degrees of approach, and can lie
where no exact-position branch is near).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from planner.analytic import planar_arm
from planner.analytic.kernels import band_distances_rows, wrap_mid
from planner.approach import ApproachSet, ExactApproach, ExactRows, best_approaches, exact_rows
from planner.approach.exact import MAX_QUERIES
from planner.errors import InputError
from planner.ik import kernels as K
from planner.ik.result import DEFAULT_WEIGHTS, IKBatch, IKResult
from planner.ik.seeds import (
    SCAN_KEEP,
    SCAN_POOL,
    SCAN_SEP,
    aim_table,
    box_base,
    box_seeds,
    global_seeds,
    scan_table,
    spread_seeds,
)
from planner.jit import held_call, holding
from planner.model import MAX_TARGET_DISTANCE_M, Robot, millimetres_hint, require_robot
from planner.settings import IKStatus

__all__ = [
    "as_approach_set",
    "exact_position_answers",
    "newton",
    "solve_ik",
    "solve_ik_batch",
]

_MAX_COORDINATE = 1e6


_KKT_TOL = 1e-9


_BOX_STEPS = 6  # Newton steps for each box seed before the best few are kept


_BOX_KEEP = 6


_ZERO_COST = 1e-20
"""Times the sum of the weights: a cost this small (the tool point 1e-10 m and the axis a
few nrad off) is the global minimum of a cost that is never negative, to within itself."""


def _no_booleans(v, name: str) -> None:
    """A one-line error for truth values where numbers are read (True read as 1.0 m)."""
    if isinstance(v, (list, tuple)):
        try:
            v = np.asarray(v)
        except (TypeError, ValueError):  # ragged: the number check says so
            return
    if isinstance(v, (bool, np.bool_)) or (isinstance(v, np.ndarray) and v.dtype.kind == "b"):
        raise InputError(f"{name} must be numbers, got truth values {v!r:.80}")


def _vec3(v, name: str) -> np.ndarray:
    _no_booleans(v, name)
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be three numbers, got {v!r:.80}") from None
    if a.shape != (3,) or not np.isfinite(a).all():
        raise InputError(f"{name} must be three finite numbers, got {v!r}")
    if float(np.abs(a).max()) > _MAX_COORDINATE:  # squares overflow to inf beyond ~1e154
        raise InputError(f"{name} {a.tolist()} is too large; coordinates are at most 1e6")
    return a


def as_approach_set(approach) -> ApproachSet:
    """An :class:`ApproachSet` as given, or the single axis of a vector (3,)."""
    if isinstance(approach, ApproachSet):
        return approach
    a = _vec3(approach, "approach axis")
    if np.linalg.norm(a) < 1e-12:
        raise InputError("approach axis must not be the zero vector")
    return ApproachSet.single(a)


def _writeable(a) -> np.ndarray:
    """``a`` as a C-contiguous, writeable float64 array (copied only when it is not): to
    numba a read-only array is another type, and each type is one more compiled version
    of a kernel and of every kernel it calls (tens of seconds on a first run)."""
    return np.require(a, dtype=float, requirements=["C", "W"])


MIN_WEIGHT, MAX_WEIGHT = 1e-9, 1e12
"""The range of each weight (w_p, w_a): only their ratio matters, but the solver's steps
scale with their sum, which underflowed to zero at 1e-320 (an OverflowError)."""


def check_weights(weights) -> tuple[float, float]:
    """(w_p, w_a) as floats, or a one-line :class:`InputError`: each finite and from
    :data:`MIN_WEIGHT` to :data:`MAX_WEIGHT`."""
    try:
        wp, wa = (float(w) for w in weights)
    except (TypeError, ValueError):
        raise InputError(f"weights must be two numbers WP WA, got {weights!r}") from None
    if not all(math.isfinite(w) and MIN_WEIGHT <= w <= MAX_WEIGHT for w in (wp, wa)):
        raise InputError(
            f"weights must be finite and from {MIN_WEIGHT:g} to {MAX_WEIGHT:g} (only their "
            f"ratio matters), got {wp:g} {wa:g}"
        )
    return wp, wa


def newton(robot, Q, ps, as_, xs, wp, wa, wr, iters=60):
    """Projected Newton with exact Hessian and backtracking, on a batch of seeds
    (compiled: :func:`planner.ik.kernels.newton_many`).

    ps, as_, xs: (3,) or (B, 3) targets (one per seed allowed); as_ may instead be a band
    of axes, (8,) or (B, 8) (:func:`band_row`), whose member nearest the tool axis is the
    target at every step. Returns the final
    configurations (B, 5), their costs and their scaled first-order optimality residuals
    (the largest projected-gradient component divided by the sum of weights).
    """
    Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
    B = len(Q)
    ps, xs = (_writeable(np.broadcast_to(v, (B, 3))) for v in (ps, xs))
    as_ = np.asarray(as_, dtype=float)
    as_ = _writeable(np.broadcast_to(as_, (B, as_.shape[-1])))
    return held_call(
        K.newton_many,
        np.ascontiguousarray(robot.chain.A),
        robot.lower,
        robot.upper,
        Q,
        ps,
        as_,
        xs,
        float(wp),
        float(wa),
        float(wr),
        iters,
        _KKT_TOL,
    )


MAX_BATCH_TARGETS = MAX_QUERIES
"""Most targets of one :func:`solve_ik_batch` call (a map's most cells; the exact-position
analysis it runs on them takes as many): about 0.5 ms and 2 kB a weighted target on one
core, two minutes at the bound (10^6 took 8 minutes and 3.5 GB)."""

_BATCH_CHUNK = 4096
"""Targets per pass of the compiled stages: a stop signal (Ctrl-C) waits for the pass it
arrives in, a second or two at most (a pass over 100,000 targets held one for 86 s)."""


def _far_targets(P: np.ndarray) -> None:
    """A :class:`~planner.model.UnitsWarning` when targets lie farther from the robot base
    than any arm reaches (:data:`planner.model.MAX_TARGET_DISTANCE_M`): millimetres, most
    likely (the CLI refuses them; a script got "out of reach by 370 m")."""
    if not len(P):
        return
    d = np.sqrt(np.einsum("ij,ij->i", P, P))
    i = int(np.argmax(d))
    n_far = int(np.count_nonzero(d > MAX_TARGET_DISTANCE_M))
    hint = millimetres_hint(
        P[i],
        float(d[i]),
        f"{n_far:,} of {len(P):,} targets are more than {MAX_TARGET_DISTANCE_M:g} m from the "
        "robot base; the farthest,",
    )
    if hint is not None:
        import warnings

        from planner.model import UnitsWarning

        warnings.warn(UnitsWarning(hint), stacklevel=3)


def _targets(targets) -> np.ndarray:
    """Targets as a finite (N, 3) float array, or a one-line error."""
    _no_booleans(targets, "targets")
    try:
        P = np.array(targets, dtype=float)
    except (TypeError, ValueError):
        raise InputError("targets must be an (N, 3) array of numbers") from None
    if P.ndim != 2 or P.shape[1] != 3:
        raise InputError(f"targets must be an (N, 3) array, got shape {P.shape}")
    if not np.isfinite(P).all():
        raise InputError("targets must be finite numbers")
    if P.size and float(np.abs(P).max()) > _MAX_COORDINATE:
        raise InputError("targets are too large; coordinates are at most 1e6")
    if len(P) > MAX_BATCH_TARGETS:
        raise InputError(
            f"{len(P):,} targets in one call; at most {MAX_BATCH_TARGETS:,} (solve them a part "
            "at a time)"
        )
    return P


def _approach_rows(approach, n: int) -> ApproachSet | list[ApproachSet]:
    """One approach set for every target, or one per target: an :class:`ApproachSet`, a
    sequence of n of them, one axis (3,) or n axes (n, 3)."""
    if isinstance(approach, ApproachSet):
        return approach
    if isinstance(approach, (list, tuple)) and approach and isinstance(approach[0], ApproachSet):
        if len(approach) != n or not all(isinstance(a, ApproachSet) for a in approach):
            raise InputError(f"{n} targets need {n} approach sets, got {len(approach)}")
        return list(approach)
    try:
        a = np.array(approach, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"approach must be an axis (3,), (N, 3) axes or approach sets, got {approach!r}"
        ) from None
    if a.shape == (3,):
        return as_approach_set(a)
    if a.shape != (n, 3):
        raise InputError(f"approach axes must have shape (3,) or ({n}, 3), got {a.shape}")
    return [as_approach_set(row) for row in a]


def solve_ik(
    robot: Robot,
    target,
    approach,
    weights=DEFAULT_WEIGHTS,
    *,
    exact_position: bool = False,
    roll_weight: float = 0.0,
    solver: str = "auto",
    exact: ExactApproach | None = None,
) -> IKResult:
    """The best configuration for a target point and a required approach: row 0 of
    :func:`solve_ik_batch` for this one target.

    Args:
        robot: the arm.
        target: (3,) tool point [m], base frame.
        approach: a unit axis (3,) or an :class:`ApproachSet`.
        weights: (w_p, w_a) of the weighted cost; ignored in exact mode but for w_a.
        exact_position: put the tool point exactly on the target (hard constraint) and
            minimise the approach error alone.
        roll_weight: weight w_r of the jaw-direction term (needs an approach set with
            ``jaw``).
        solver: "auto" (Newton with exact Hessian on all seeds, IPOPT for any that fails
            the optimality check), "ipopt" (IPOPT from every seed), or "newton".
        exact: a precomputed :func:`best_approach` result for this target and set.

    Returns:
        IKResult. A target out of reach gives status "out_of_reach" with the distance.
    """
    t0 = time.perf_counter()
    robot = require_robot(robot)
    p = _vec3(target, "target")
    _far_targets(p[None])
    aset = as_approach_set(approach)
    with holding():  # the stop signals held once for the solve's kernels
        batch = _solve_batch(
            robot,
            p[None],
            aset,
            weights,
            exact_position,
            roll_weight,
            solver,
            None if exact is None else [exact],
            True,
            t0,
        )
    return batch.result(0)


def solve_ik_batch(
    robot: Robot,
    targets,
    approach,
    weights=DEFAULT_WEIGHTS,
    *,
    exact_position: bool = False,
    roll_weight: float = 0.0,
    solver: str = "auto",
    exact: Sequence[ExactApproach] | None = None,
    reach_distance: bool = True,
) -> IKBatch:
    """:func:`solve_ik` for many targets at once: the same global search, target by
    target, with the exact-position analysis and the Newton stage compiled over the whole
    batch. Row i of the answer is what ``solve_ik(robot, targets[i], approach_i, ...)``
    returns (one code path: :func:`solve_ik` is this function on one target).

    The search for one target (a single required axis; an approach set with a band of
    axes takes a slower per-target path: Newton on the band's own cost, each step aimed
    at the member nearest the tool axis, from the same seeds and from the single-axis
    search's answers for a cone's centre or for members on the band's edge rings):

    1. the certified exact-position analysis (:func:`planner.approach.best_approaches`):
       the best configuration of every pan/roll/elbow branch with the tool point on the
       target (out of reach: a spread of flex postures aimed at the target instead);
    2. projected Newton with the exact Hessian from those to the end; an answer of cost
       zero (1e-20 times the sum of the weights) is the global minimum, and the search of
       that target ends there;
    3. the box spread (:func:`planner.ik.seeds.box_and_corners`: quasi-random, flex-limit
       and pan/flex-box corners) and the table picks (:func:`planner.ik.seeds.global_seeds`),
       each given a few Newton steps, the best few solved to the end, then the best answer
       of all with its roll at either limit and half a turn away;
    4. the first-order optimality (KKT) check of every answer; any that fails goes to
       IPOPT (solver "auto");
    5. the answer of least true cost.

    The exact-position fields of a row (reachable, exact error, its bound, the azimuth
    error) are the analysis' in both modes, so ``planner ik``, ``planner ik
    --exact-position`` and the exact maps give the same numbers. (The weighted search's
    answers with the tool point on the target no longer correct them: on 18,000 weighted
    solves, three arms, random, flex-limit, near-reach and own-axis targets, they never
    bettered the analysis nor reached a target it found out of reach.)

    In exact-position mode the row is the exact-position answer (pan free): the tool
    point on the target, the smallest approach error, its certified lower bound; out of
    reach, the configuration nearest the target, found by the weighted search (2 to 5)
    and a position-only one, which run only for those targets and only with
    ``reach_distance``.

    Args:
        robot: the arm.
        targets: (N, 3) tool points [m], base frame.
        approach: one axis (3,) for every target, (N, 3) axes, one :class:`ApproachSet`,
            or a sequence of N of them.
        weights, exact_position, roll_weight, solver: as for :func:`solve_ik`.
        exact: N precomputed :func:`best_approach` results, one per target.
        reach_distance: compute the distance to the reach of targets out of reach (a
            position-only search from 88 starts per such target); False leaves it NaN
            (and, in exact-position mode, such a row holds no configuration: NaN).

    Returns:
        IKBatch, one row per target.
    """
    t0 = time.perf_counter()
    robot = require_robot(robot)
    P = _targets(targets)
    _far_targets(P)
    sets = _approach_rows(approach, len(P))
    if exact is not None:
        exact = [exact] if isinstance(exact, ExactApproach) else list(exact)
        if len(exact) != len(P):
            raise InputError(f"{len(P)} targets need {len(P)} exact-position answers")
    if len(P) <= _BATCH_CHUNK:
        with holding():  # the stop signals held once for the pass's kernels
            return _solve_batch(
                robot,
                P,
                sets,
                weights,
                exact_position,
                roll_weight,
                solver,
                exact,
                reach_distance,
                t0,
            )
    parts = []
    for s0 in range(0, len(P), _BATCH_CHUNK):
        part = slice(s0, s0 + _BATCH_CHUNK)
        with holding():  # a stop signal acts between the passes
            parts.append(
                _solve_batch(
                    robot,
                    P[part],
                    sets if isinstance(sets, ApproachSet) else sets[part],
                    weights,
                    exact_position,
                    roll_weight,
                    solver,
                    None if exact is None else exact[part],
                    reach_distance,
                    time.perf_counter(),
                )
            )
    return IKBatch.concatenate(parts)


def exact_position_answers(robot: Robot, targets, approach) -> list[ExactApproach]:
    """The exact-position answers ``planner ik --exact-position`` gives, one per target:
    the certified analysis (:func:`planner.approach.best_approaches`), whose fields every
    row of :func:`solve_ik_batch` carries in both modes.

    Args:
        targets: (N, 3) tool points [m], base frame.
        approach: as for :func:`solve_ik_batch`.
    """
    P = _targets(targets)
    return best_approaches(planar_arm(robot), P, _approach_rows(approach, len(P)))


_STATUS_DTYPE = "<U12"


def _solve_batch(
    robot: Robot,
    P: np.ndarray,
    sets: ApproachSet | list[ApproachSet],
    weights,
    exact_position: bool,
    roll_weight: float,
    solver: str,
    exact: list[ExactApproach] | None,
    reach_distance: bool,
    t0: float,
) -> IKBatch:
    """The one implementation behind :func:`solve_ik` and :func:`solve_ik_batch`."""
    if not isinstance(exact_position, (bool, np.bool_)):  # "no" would have counted as True
        raise InputError(f"exact_position must be True or False, got {exact_position!r:.40}")
    wp, wa = check_weights(weights)
    if solver not in ("auto", "ipopt", "newton"):
        raise InputError(f"unknown solver {solver!r}; use auto, ipopt or newton")
    wr = float(roll_weight)
    if not math.isfinite(wr) or wr < 0:
        raise InputError(f"roll weight must be finite and >= 0, got {roll_weight!r}")
    N = len(P)
    if N == 0:
        return _empty_batch(robot, time.perf_counter() - t0)
    one = isinstance(sets, ApproachSet)
    rows = [sets] * N if one else sets
    if one:
        C = np.ascontiguousarray(np.broadcast_to(sets.centre, (N, 3)), dtype=float)
        blo = np.full(N, sets.min_angle_rad)
        bhi = np.full(N, sets.max_angle_rad)
    else:
        C = np.array([s.centre for s in rows], dtype=float).reshape(N, 3)
        blo = np.array([s.min_angle_rad for s in rows], dtype=float)
        bhi = np.array([s.max_angle_rad for s in rows], dtype=float)
    exs = (
        ExactRows.from_answers(exact)
        if exact is not None
        else exact_rows(planar_arm(robot), P, sets)
    )
    # the jaw term: the jaw direction and its weight per target (weight 0 without a jaw)
    XS = np.zeros((N, 3))
    WR = np.zeros(N)
    for i, s in enumerate(rows):
        if s.jaw is not None:
            XS[i] = s.jaw
            WR[i] = wr

    # the weighted search: candidates of every target, concatenated (target i: rows
    # offsets[i] .. offsets[i + 1] - 1), their optimality residuals and the solver used;
    # in exact-position mode only for the targets the analysis finds out of reach, and
    # only when their distance to the reach is asked for (the others keep the analysis'
    # configuration, or none, as their one candidate)
    reach = exs.reachable
    if exact_position:
        search = ~reach if reach_distance else np.zeros(N, dtype=bool)
        Q, kk, offsets, used = _candidates_where(
            robot, P, rows, exs, wp, wa, XS, WR, solver, search
        )
    else:
        Q, kk, offsets, used = _candidates(robot, P, rows, exs, wp, wa, XS, WR, solver)
    A = np.ascontiguousarray(robot.chain.A)
    P, C = _writeable(P), _writeable(C)
    J, pos, axes, jaws, dist = held_call(
        K.pick_batch, A, Q, offsets, P, C, blo, bhi, wp, wa, XS, WR
    )

    # the exact-position answers: the analysis' (the same in both modes)
    err, lb, az = exs.error_rad, exs.lower_bound_rad, exs.azimuth_error_rad
    phw = exs.pan_half_width_rad
    q_ex = exs.q

    q, tp, ta, d = Q[J], pos[J], axes[J], dist[J]
    r = tp - P
    r2 = np.einsum("ij,ij->i", r, r)
    perr = np.sqrt(r2)
    status = np.where(kk[J] <= _KKT_TOL * 10, IKStatus.OPTIMAL.value, IKStatus.INACCURATE.value)
    status = status.astype(_STATUS_DTYPE)
    status[~reach & (status == IKStatus.OPTIMAL.value)] = IKStatus.OUT_OF_REACH.value
    cost = wp * r2 + wa * (2.0 - 2.0 * np.cos(d))
    if WR.any():  # the jaw term of the cost, where a target has a jaw direction
        jaw = jaws[J] - XS
        cost = cost + WR * np.einsum("ij,ij->i", jaw, jaw)
    solvers = np.array(used, dtype=_STATUS_DTYPE)
    far = np.zeros(N)
    unreach = np.flatnonzero(~reach)
    q_near = None
    if len(unreach):
        if reach_distance:
            # the answer's own tool point is inside the reach, so the target is at most
            # that far from it: near the reach boundary the nearest-point search stalls
            # where the arm stretches (its Jacobian loses rank; it stopped 0.86 um short
            # of a point the weighted answer reached to 2e-11 m)
            q_near = _nearest_qs(robot, P[unreach])
            d_near = np.linalg.norm(held_call(K.tool_point_axis, A, q_near)[0] - P[unreach], axis=1)
            far[unreach] = np.minimum(d_near, perr[unreach])
        else:
            far[unreach] = np.nan

    if exact_position:
        q = np.where(reach[:, None], q_ex, q)
        cost = np.full(N, np.nan)
        status = np.where(reach, IKStatus.OPTIMAL.value, IKStatus.OUT_OF_REACH.value)
        status = status.astype(_STATUS_DTYPE)
        solvers = np.where(reach | ~search, "analytic", "newton").astype(_STATUS_DTYPE)
        if q_near is not None:  # the nearest configuration, or the weighted one if nearer
            take = d_near <= perr[unreach]
            q[unreach[take]] = q_near[take]
        tp, ta, _ = held_call(K.tool_point_axis, A, np.ascontiguousarray(q))
        d = band_distances_rows(ta, _writeable(C), blo, bhi)
        r = tp - P
        perr = np.sqrt(np.einsum("ij,ij->i", r, r))
        far = np.where(reach, 0.0, far)

    at_limit = np.where(
        q <= robot.lower + 1e-7, -1, np.where(q >= robot.upper - 1e-7, 1, 0)
    ).astype(np.int8)
    return IKBatch(
        q=q,
        joint_names=robot.joint_names,
        targets=P,
        tool_point=tp,
        tool_axis=ta,
        position_error_m=perr,
        approach_error_rad=d,
        lower_bound_rad=lb,
        exact_error_rad=err,
        azimuth_error_rad=az,
        reachable=reach,
        pan_half_width_rad=phw,
        distance_to_reach_m=far,
        at_limit=at_limit,
        status=status,
        solver=solvers,
        cost=cost,
        solve_time_s=time.perf_counter() - t0,
    )


def _empty_batch(robot: Robot, elapsed: float) -> IKBatch:
    v, m3 = np.zeros(0), np.zeros((0, 3))
    s = np.zeros(0, dtype=_STATUS_DTYPE)
    return IKBatch(
        np.zeros((0, 5)),
        robot.joint_names,
        m3,
        m3,
        m3,
        v,
        v,
        v,
        v,
        v,
        np.zeros(0, bool),
        v,
        v,
        np.zeros((0, 5), np.int8),
        s,
        s,
        v,
        elapsed,
    )


def _candidates(robot, P, rows, exs, wp, wa, XS, WR, solver):
    """The weighted search's answers for every target (see :func:`solve_ik_batch`), each
    with its jaw direction XS[i] and weight WR[i]: (Q (M, 5), their scaled optimality
    residuals (M,), offsets (N + 1,), the solver used per target)."""
    N = len(P)
    fast = np.array([solver != "ipopt" and s.is_single_axis for s in rows], dtype=bool)
    parts_q: list[np.ndarray | None] = [None] * N
    parts_k: list[np.ndarray | None] = [None] * N
    used = ["newton"] * N
    idx = np.flatnonzero(fast)
    if len(idx):
        # one compiled pass over every single-axis target: the box spread's few steps,
        # then the Newton solves
        Qf, kf, of = _weighted_single(robot, P[idx], exs.take(idx), rows, idx, XS, WR, wp, wa)
        # the targets with an answer that fails the optimality check (the others keep
        # their Newton answers as they are)
        n_bad = np.concatenate([[0], np.cumsum(kf > _KKT_TOL * 10)])
        any_bad = n_bad[of[1:]] > n_bad[of[:-1]]
        for n, i in enumerate(idx):
            Qi, ki = Qf[of[n] : of[n + 1]], kf[of[n] : of[n + 1]]
            if solver == "auto" and any_bad[n]:
                used[i] = _ipopt_fallback(
                    robot, Qi, ki, P[i], rows[i].axis, XS[i], wp, wa, WR[i], used[i]
                )
            parts_q[i], parts_k[i] = Qi, ki
        if len(idx) == N:
            return Qf, kf, of, used
    for i in np.flatnonzero(~fast):
        parts_q[i], parts_k[i], used[i] = _candidates_one(
            robot, P[i], rows[i], XS[i], wp, wa, WR[i], exs.row(i), solver
        )
    counts = np.array([len(x) for x in parts_q], dtype=np.int64)
    offsets = np.zeros(N + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    return np.concatenate(parts_q), np.concatenate(parts_k), offsets, used


def _candidates_where(robot, P, rows, exs, wp, wa, XS, WR, solver, search):
    """:func:`_candidates` for the targets where ``search`` (N,) holds; every other target
    has one candidate, its exact-position configuration (NaN where it has none; residual
    0, solver "analytic")."""
    N = len(P)
    idx = np.flatnonzero(search)
    if len(idx) == N:
        return _candidates(robot, P, rows, exs, wp, wa, XS, WR, solver)
    counts = np.ones(N, dtype=np.int64)
    used = ["analytic"] * N
    if len(idx):
        Qs, ks, os_, us = _candidates(
            robot,
            P[idx],
            [rows[i] for i in idx],
            exs.take(idx),
            wp,
            wa,
            XS[idx],
            WR[idx],
            solver,
        )
        counts[idx] = np.diff(os_)
        for n, i in enumerate(idx):
            used[i] = us[n]
    offsets = np.zeros(N + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    Q = np.empty((int(offsets[-1]), 5))
    kk = np.zeros(int(offsets[-1]))
    rest = np.flatnonzero(~search)
    Q[offsets[rest]] = exs.q[rest]
    for n, i in enumerate(idx):
        Q[offsets[i] : offsets[i + 1]] = Qs[os_[n] : os_[n + 1]]
        kk[offsets[i] : offsets[i + 1]] = ks[os_[n] : os_[n + 1]]
    return Q, kk, offsets, used


def _weighted_single(robot, P, exs, rows, idx, XS, WR, wp, wa):
    """The compiled Newton stage (:func:`planner.ik.kernels.weighted_batch`) for targets
    with one required axis each."""
    n = len(P)
    pans, azimuth, pan_pt, flex, _ = aim_table(robot)
    box, aim_first, aim_count = box_base(robot)
    Dq, Dp, Da = scan_table(robot)
    n_seeds = np.where(exs.reachable, exs.n_seeds, 0).astype(np.int64)
    S = np.ascontiguousarray(exs.seeds[:, : max(1, int(n_seeds.max(initial=0)))])
    counts = np.where(n_seeds > 0, n_seeds, len(flex)) + min(_BOX_KEEP, len(box)) + 3
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    Q = np.empty((int(offsets[-1]), 5))
    kk = np.empty(int(offsets[-1]))
    got = np.empty(n, dtype=np.int64)
    AX = np.array([rows[i].axis for i in idx], dtype=float).reshape(n, 3)
    K.weighted_batch(
        np.ascontiguousarray(robot.chain.A),
        robot.lower,
        robot.upper,
        np.ascontiguousarray(P),
        AX,
        np.ascontiguousarray(XS[idx]),
        np.ascontiguousarray(WR[idx]),
        wp,
        wa,
        S,
        n_seeds,
        offsets,
        box,
        aim_first,
        aim_count,
        pans,
        azimuth,
        pan_pt,
        flex,
        Dq,
        Dp,
        Da,
        _BOX_STEPS,
        _BOX_KEEP,
        60,
        _KKT_TOL,
        _ZERO_COST * (wp + wa),
        SCAN_KEEP,
        SCAN_SEP,
        SCAN_POOL,
        Q,
        kk,
        got,
    )
    if np.any(got < counts):  # some targets stopped early at a cost of zero
        keep = np.concatenate([np.arange(o, o + g) for o, g in zip(offsets[:-1], got, strict=True)])
        Q, kk = Q[keep], kk[keep]
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(got, out=offsets[1:])
    return Q, kk, offsets


def band_row(aset: ApproachSet) -> np.ndarray:
    """An approach set as the band the Newton kernels aim at (8,): its centre, its angles
    lo and hi [rad] about it, and a unit vector across the centre (see
    :func:`planner.ik.kernels.nearest_member`)."""
    c = np.asarray(aset.centre, dtype=float)
    return np.concatenate([c, [aset.min_angle_rad, aset.max_angle_rad], aset.across])


_RING = 4  # members on each edge ring of a band, for the single-axis searches


def band_members(aset: ApproachSet) -> np.ndarray:
    """Members spread over a band of axes (k, 3): its centre where the band holds it (a
    cone), else _RING axes on each edge ring (at the band's least and greatest angle to
    the centre)."""
    c = np.asarray(aset.centre, dtype=float)
    if aset.min_angle_rad <= 0.0:
        return c[None].copy()
    u = aset.across
    v = np.cross(c, u)
    out = []
    turns = 2.0 * math.pi * np.arange(_RING) / _RING
    for angle in sorted({aset.min_angle_rad, aset.max_angle_rad}):
        ring = np.cos(turns)[:, None] * u + np.sin(turns)[:, None] * v
        out.extend(math.cos(angle) * c + math.sin(angle) * ring)
    return np.array(out).reshape(-1, 3)


def _jaw_across(jaw, axis) -> np.ndarray | None:
    """The jaw direction for a single-axis search about ``axis``: None where it lies
    along the axis (it then says nothing about the roll)."""
    if jaw is None:
        return None
    j = np.asarray(jaw, dtype=float)
    return j if np.linalg.norm(j - (j @ axis) * axis) > 1e-6 else None


def _candidates_one(robot, p, aset, xs, wp, wa, wr, ex, solver):
    """The weighted search for one target with an approach set (Newton on the band's own
    cost: each step aims at the member of the set nearest the tool axis), or with IPOPT
    from every seed: (Q, residuals, solver used)."""
    seeds = list(ex.seeds) if ex.reachable else list(spread_seeds(robot, p))
    if solver == "ipopt":
        seeds.extend(box_seeds(robot))
        return _ipopt_solves(robot, np.array(seeds), p, aset, xs, wp, wa, wr)
    aim = aset.axis if aset.is_single_axis else band_row(aset)
    # the box spread: a few Newton steps each, and only the most promising few go on
    box = global_seeds(robot, p, aset.nearest(aset.axis), wp, wa)
    Qb, cb, _ = newton(robot, box, p, aim, xs, wp, wa, wr, iters=_BOX_STEPS)
    seeds.extend(Qb[np.argsort(cb, kind="stable")[:_BOX_KEEP]])
    if not aset.is_single_axis:
        # the single-axis search's answers for members spread over the set (a cone's
        # centre, else rings at its edges): the band's optimum can lie in a basin none of the seeds
        # above is in (the pan turned by half a turn and the elbow flipped, 12 % below the
        # planner's cost, on one of six random cones)
        M = band_members(aset)
        sub = solve_ik_batch(
            robot,
            np.repeat(p[None], len(M), axis=0),
            [ApproachSet.single(m, jaw=_jaw_across(aset.jaw, m)) for m in M],
            (wp, wa),
            roll_weight=wr,
            solver=solver,
            reach_distance=False,
        )
        seeds.extend(sub.q)
    Q, c, kk = newton(robot, np.array(seeds), p, aim, xs, wp, wa, wr)
    # as in the single-axis search (planner.ik.kernels.weighted_seeds): the best answer
    # with its roll at either end of its range and half a turn away (the cost in the roll
    # can have a second minimum no seed is near)
    lo4, hi4 = robot.lower[4], robot.upper[4]
    best = Q[int(np.argmin(c))]
    turns = np.repeat(best[None], 3, axis=0)
    turns[:, 4] = lo4, hi4, wrap_mid(best[4] + math.pi, lo4, hi4)
    Qt, _, kt = newton(robot, turns, p, aim, xs, wp, wa, wr)
    Q, kk = np.vstack([Q, Qt]), np.concatenate([kk, kt])
    used = "newton"
    if solver == "auto":  # IPOPT aims at the member of the set nearest the first failure's axis
        bad = kk > _KKT_TOL * 10
        if bad.any():
            axis = robot.fk_position_axis(Q[bad][:1])[1][0]
            used = _ipopt_fallback(robot, Q, kk, p, aset.nearest(axis), xs, wp, wa, wr, used)
    return Q, kk, used


def _ipopt_solves(robot, Q, p, aset, xs, wp, wa, wr):
    """IPOPT from every row of Q, each aimed at the member of the set nearest its own axis
    and aimed again until the answers stop moving (at most eight rounds; a single axis:
    one): (answers, optimality residuals, "ipopt")."""
    from planner.ik.nlp import solve_ipopt  # CasADi only when IPOPT runs

    kk = np.zeros(len(Q))
    for _outer in range(8):
        axes = robot.fk_position_axis(Q)[1]
        targets = np.array([aset.nearest(ax) for ax in axes]).reshape(-1, 3)
        Qn = np.empty_like(Q)
        kk = np.empty(len(Q))
        for i in range(len(Q)):  # each seed has its own target axis in the set case
            qq, _, okk = solve_ipopt(robot, Q[i : i + 1], p, targets[i], xs, wp, wa, wr)
            Qn[i], kk[i] = qq[0], 0.0 if okk[0] else 1.0
        moved = np.max(np.abs(Qn - Q)) if len(Q) else 0.0
        Q = Qn
        if aset.is_single_axis or moved < 1e-12:
            break
    return Q, kk, "ipopt"


def _ipopt_fallback(robot, Q, kk, p, axis, xs, wp, wa, wr, used: str) -> str:
    """Hand every Newton answer that fails the optimality check (kk) to IPOPT, in place;
    returns the solver name to report."""
    bad = kk > _KKT_TOL * 10
    if not bad.any():
        return used
    from planner.ik.nlp import solve_ipopt  # CasADi only when IPOPT runs

    qq, _, okk = solve_ipopt(robot, Q[bad], p, axis, xs, wp, wa, wr)
    Q[bad] = qq
    kk[bad] = np.where(okk, 0.0, kk[bad])
    return "newton+ipopt"


_NEAREST_CHUNK = 512  # targets per call of the nearest-configuration search


def _nearest_qs(robot: Robot, P: np.ndarray) -> np.ndarray:
    """Per target of P (n, 3): the configuration whose tool point is closest to it
    (position only), from the aimed postures and the spread over the whole joint box."""
    box = box_seeds(robot)
    out = np.empty((len(P), 5))
    for s0 in range(0, len(P), _NEAREST_CHUNK):
        block = P[s0 : s0 + _NEAREST_CHUNK]
        seeds = np.vstack([np.vstack([spread_seeds(robot, p), box]) for p in block])
        per = len(seeds) // len(block)
        targets = np.repeat(block, per, axis=0)
        Q, c, _ = newton(robot, seeds, targets, np.array([1.0, 0, 0]), np.zeros(3), 1.0, 1e-9, 0.0)
        best = np.argmin(c.reshape(len(block), per), axis=1)
        out[s0 : s0 + len(block)] = Q.reshape(len(block), per, 5)[np.arange(len(block)), best]
    return out
