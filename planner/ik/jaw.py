"""The best pose for a target whose jaw line is required too (the roll is then not free).

An approach set with a ``jaw`` asks for the tool axis a on the set and the jaw line x (the
tool x axis, the line the fingertips close along: it has no sign) along the jaw the set
requires with that axis (:meth:`planner.approach.ApproachSet.jaw_for`). These arms set
five numbers of the tool's pose; point, axis and jaw are six, so in general the arm can
only come near. Its best is the configuration whose larger error, axis or jaw, is
smallest:

    minimise    t
    subject to  |a(q) - a*|^2 <= t,   |x(q) - s x*|^2 <= t     (s = +1 or -1: the line)
                |p(q) - p*| <= r                               (p(q) = p* when r = 0)
                lower <= q <= upper

(the chord |u - v|^2 = 2 - 2 cos(angle) grows with the angle, so the least t is the least
larger angle), an NLP solved by IPOPT from the global weighted solve with the jaw term
(:func:`planner.ik.solve_ik` with ``roll_weight``, both signs of the jaw) and from the
exact-position branches. Where the pose can be met exactly, Newton on the least-squares
cost from the same starts finds it first (errors of zero are the minimum: IPOPT is not
needed); among answers as good as the best, the one furthest from the joint limits is
taken. For a set of several axes the target axis is the member nearest the tool axis,
aimed again until it stops moving.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from planner.approach import ApproachSet, ExactApproach
from planner.errors import InputError
from planner.model import Robot

__all__ = [
    "JAW_IPOPT_OPTIONS",
    "JawPose",
    "best_jaw_pose",
    "jaw_error_rad",
    "jaw_error_upper_bounds",
]

_SOLVERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

_SAME_RAD = 1e-7
"""[rad] Answers this close count as equally good (the one on the target is then taken)."""

_POLISH_RAD = 1e-3
"""[rad] Below this larger error an answer on the target is polished by least squares: the
epigraph's t is an angle squared, so IPOPT's tolerance leaves angles near 1e-6 rad where
the pose is exact."""

JAW_IPOPT_OPTIONS: dict = {
    "ipopt.print_level": 0,
    "print_time": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-12,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.max_iter": 300,
    "ipopt.bound_relax_factor": 0.0,
}
"""IPOPT's options for the jaw-pose NLP (read when a robot's solver is first built)."""


@dataclass(frozen=True)
class JawPose:
    """The best configuration for a target with a required jaw line.

    Attributes:
        q: (5,) [rad].
        axis_error_rad: angle from the tool axis to the approach set.
        jaw_error_rad: angle between the jaw line and the one the set requires with the
            achieved axis (lines: at most 90 deg).
        position_error_m: the tool point's distance from the target.
        converged: IPOPT converged to the answer (else it is the best seen, checked by
            forward kinematics: an upper bound on the best).
    """

    q: np.ndarray
    axis_error_rad: float
    jaw_error_rad: float
    position_error_m: float
    converged: bool

    @property
    def error_rad(self) -> float:
        """The larger of the axis and jaw errors: what the verdict is judged on."""
        return max(self.axis_error_rad, self.jaw_error_rad)


def jaw_error_rad(robot: Robot, q, aset: ApproachSet) -> float:
    """Angle [rad] between the jaw line of configuration q (5,) and the jaw line the set
    requires with q's tool axis (0 where the set leaves the roll free)."""
    if aset.jaw is None:
        return 0.0
    return _jaw_error_at(robot.fk(np.asarray(q, dtype=float)), aset)


def _jaw_error_at(T: np.ndarray, aset: ApproachSet) -> float:
    """:func:`jaw_error_rad` of the tool pose T (4, 4)."""
    axis, x = T[:3, 2], T[:3, 0]
    want = aset.jaw_for(aset.nearest(axis))
    c = abs(float(np.clip(x @ want, -1.0, 1.0)))
    return math.atan2(float(np.linalg.norm(np.cross(x, want))), c)


def _pose(robot: Robot, p, aset: ApproachSet, q, converged: bool) -> JawPose:
    """The figures of configuration q (5,) for target p and the set, from one FK."""
    T = robot.fk(np.asarray(q, dtype=float))
    return JawPose(
        q=q,
        axis_error_rad=float(aset.distance(T[:3, 2])),
        jaw_error_rad=_jaw_error_at(T, aset),
        position_error_m=float(np.linalg.norm(T[:3, 3] - p)),
        converged=converged,
    )


_ON_TARGET_M = 2e-9
"""[m] A Newton answer with the tool point this close to the target counts as on it."""


def _newton_on_target(robot: Robot, p, aset: ApproachSet, Q, axis, jaw) -> list[JawPose]:
    """Newton with the exact Hessian on |p - p*|^2 + |a - a*|^2 + |x - x*|^2 (a* = axis,
    x* = jaw) from every row of Q (k, 5): the answers with the tool point on the target
    (its residual is zero where the pose can be met exactly, and Newton converges to
    rounding there)."""
    from planner.ik.solve import newton

    out, _, _ = newton(robot, np.asarray(Q, dtype=float), p, axis, jaw, 1.0, 1.0, 1.0)
    poses = [_pose(robot, p, aset, q, True) for q in np.clip(out, robot.lower, robot.upper)]
    return [jp for jp in poses if jp.position_error_m <= _ON_TARGET_M]


_BOUND_ROLL_WEIGHTS = (0.1, 0.316, 1.0, 3.16, 10.0)
"""Jaw-to-axis weight ratios of the least-squares poses in :func:`jaw_error_upper_bounds`:
their answers lie along the trade-off between the two errors, and the best of five comes
within about 1 % of the least larger error on the shipped hand-over draws."""

_BOUND_POSITION_WEIGHT = 1e4
"""The position weight of those least-squares poses (relative to 1 on the axis chord)."""


def jaw_error_upper_bounds(robot: Robot, points, sets, starts) -> np.ndarray:
    """Upper bounds [rad] on the least larger error (axis or jaw) with the tool point on
    each target, from a few batched Newton poses: cheap next to :func:`best_jaw_pose`.

    From every start and both signs of the jaw line (a line), Newton on
    ``1e4 |p - p*|^2 + |a - a*|^2 + w |x - x*|^2`` for each weight ratio w in
    :data:`_BOUND_ROLL_WEIGHTS`, then on ``|p - p*|^2`` alone to put the tool point on the
    target. Any configuration within the limits with the tool point on the target (2e-9 m)
    bounds the least error from above, measured as :class:`JawPose` measures it (the set's
    ``distance`` and :func:`jaw_error_rad`); a point with no such answer gets inf. a* is the
    member of the set nearest the start's tool axis. The bound is raised by
    best_jaw_pose's default ``tie_rad`` (1e-7 rad): of the answers within that of the least
    it finds, it returns the one furthest from the joint limits.

    Args:
        robot: the arm.
        points: (N, 3) target tool points [m], base frame.
        sets: N approach sets, each with a ``jaw``.
        starts: N sequences of (5,) starting configurations [rad] (the planned
            configuration, the exact analysis' branches).

    Returns:
        (N,) the least larger error found per point, plus the tie [rad] (inf where no
        answer is on the target).
    """
    from planner.ik.solve import newton

    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(sets) != len(P) or len(starts) != len(P):
        raise InputError(f"{len(P)} points need as many approach sets and start lists")
    if any(a.jaw is None for a in sets):
        raise InputError("jaw_error_upper_bounds needs approach sets with a jaw line")
    rows, Q0 = [], []
    for k, st in enumerate(starts):
        for q in _distinct([np.asarray(s, dtype=float) for s in st]):
            rows.append(k)
            Q0.append(np.clip(q, robot.lower, robot.upper))
    bound = np.full(len(P), np.inf)
    if not rows:
        return bound
    rows_a, Q0_a = np.array(rows), np.array(Q0)
    T0 = robot.fk(Q0_a)
    A = np.array([sets[k].nearest(a) for k, a in zip(rows, T0[:, :3, 2], strict=True)])
    X = np.array([sets[k].jaw_for(a) for k, a in zip(rows, A, strict=True)])
    X *= np.where(np.sum(X * T0[:, :3, 0], axis=1) < 0, -1.0, 1.0)[:, None]
    rows_a, Q0_a = np.concatenate([rows_a, rows_a]), np.concatenate([Q0_a, Q0_a])
    A, X = np.concatenate([A, A]), np.concatenate([X, -X])
    Pr = P[rows_a]
    for w in _BOUND_ROLL_WEIGHTS:
        Q, _, _ = newton(robot, Q0_a, Pr, A, X, _BOUND_POSITION_WEIGHT, 1.0, w, 30)
        Q, _, _ = newton(robot, Q, Pr, A, X, 1.0, 0.0, 0.0, 20)
        Q = np.clip(Q, robot.lower, robot.upper)
        T = robot.fk(Q)
        e = np.where(
            np.linalg.norm(T[:, :3, 3] - Pr, axis=1) <= _ON_TARGET_M,
            _larger_errors(T, [sets[k] for k in rows_a], A, X),
            np.inf,
        )
        np.minimum.at(bound, rows_a, e)
    return bound + _SAME_RAD


def _angle(u: np.ndarray, v: np.ndarray, line: bool = False) -> np.ndarray:
    """Angles [rad] between the rows of u and v (N, 3), as ``atan2(|u x v|, u . v)``
    (exact down to the smallest angles); between lines (at most 90 deg) when ``line``."""
    c = np.sum(u * v, axis=1)
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.abs(c) if line else c)


def _larger_errors(T: np.ndarray, sets, A: np.ndarray, X: np.ndarray) -> np.ndarray:
    """The larger of the axis and jaw errors [rad] of the tool poses T (N, 4, 4), as
    :func:`_pose` measures them. For a single-axis set the member is the axis whatever the
    tool axis and the jaw wanted is fixed, so the rows A and X (N, 3) of the targets are
    the set's axis and jaw (up to sign) and the angles are taken in one go; other sets
    row by row."""
    e = np.maximum(_angle(T[:, :3, 2], A), _angle(T[:, :3, 0], X, line=True))
    for i, aset in enumerate(sets):
        if not aset.is_single_axis:
            e[i] = max(float(aset.distance(T[i, :3, 2])), _jaw_error_at(T[i], aset))
    return e


def _solver(robot: Robot, exact: bool):
    cache = _SOLVERS.setdefault(robot, {})
    if exact not in cache:
        import casadi as ca  # CasADi only when a jaw target is solved

        from planner.kinematics import fk_casadi

        f = fk_casadi(robot.chain)
        z = ca.SX.sym("z", 6)  # q (5), t
        P = ca.SX.sym("P", 10)  # p* (3), a* (3), x* (3), r^2
        T = f(z[:5])
        p, a, x = T[:3, 3], T[:3, 2], T[:3, 0]
        orient = [ca.sumsqr(a - P[3:6]) - z[5], ca.sumsqr(x - P[6:9]) - z[5]]
        # the ball scaled to be dimensionless (IPOPT's constraint tolerance is then
        # relative to the radius); with r = 0 the tool point is on the target
        place = [p - P[0:3]] if exact else [ca.sumsqr(p - P[0:3]) / P[9] - 1]
        nlp = {"x": z, "p": P, "f": z[5], "g": ca.vertcat(*orient, *place)}
        n_place = 3 if exact else 1
        lbg = np.concatenate([[-np.inf, -np.inf], np.zeros(3) if exact else [-np.inf]])
        ubg = np.zeros(2 + n_place)
        cache[exact] = (ca.nlpsol("jaw_pose", "ipopt", nlp, dict(JAW_IPOPT_OPTIONS)), lbg, ubg)
    return cache[exact]


def best_jaw_pose(
    robot: Robot,
    point,
    aset: ApproachSet,
    radius_m: float = 0.0,
    *,
    exact: ExactApproach | None = None,
    seeds=(),
    tie_rad: float = _SAME_RAD,
    search: bool = True,
) -> JawPose | None:
    """The configuration whose larger error (tool axis to the set, jaw line to the one
    required) is least, with the tool point within ``radius_m`` of ``point`` (on it when
    0); None where no seed's answer puts the tool point there (out of reach).

    Args:
        robot: the arm.
        point: (3,) target tool point [m], base frame.
        aset: the approach set; it must have a ``jaw``.
        radius_m: the position tolerance [m] (0: exact position).
        exact: the exact-position analysis for this point and set (its branches are seeds).
        seeds: more starting configurations (k, 5).
        tie_rad: answers within this of the least error count as equally good; of those,
            the one furthest from the joint limits is returned (a trajectory's goal takes
            0.01 deg: a goal at a limit can leave no straight line into it).
        search: also start from the global weighted solve with the jaw term, both ways
            round (two :func:`planner.ik.solve_ik` calls). False starts from ``seeds``
            and the exact analysis' branches alone: for many targets near one whose
            answer is known (the grasp-error draws of a hand-over re-aimed from the
            planned configuration), where those starts found the same answer.
    """
    from planner.ik.solve import solve_ik  # the global weighted solve, for the seeds

    if aset.jaw is None:
        raise InputError("best_jaw_pose needs an approach set with a jaw line")
    r = float(radius_m)
    if not math.isfinite(r) or r < 0:
        raise InputError(f"the position tolerance must be finite and >= 0 m, got {radius_m!r}")
    p = np.asarray(point, dtype=float)
    start = [np.asarray(s, dtype=float) for s in seeds]
    if exact is not None and exact.reachable:
        start.extend(np.asarray(s, dtype=float) for s in exact.seeds)
    # the weighted optimum with the jaw term, the jaw either way round (a line)
    member = aset.axis
    if exact is not None and exact.axis is not None:
        member = aset.nearest(np.asarray(exact.axis, dtype=float))
    for sign in (1.0, -1.0) if search else ():
        jaw = sign * aset.jaw_for(member)
        one = ApproachSet.single(member, jaw=jaw)
        start.append(np.asarray(solve_ik(robot, p, one, roll_weight=1.0).q, dtype=float))
    start = _distinct(start)
    exact_pose = _exact_from(robot, p, aset, start)
    if exact_pose is not None:  # errors of zero, to rounding: the minimum, found without IPOPT
        return exact_pose
    on = _best_from(robot, p, aset, 0.0, start, tie_rad)  # the tool point on the target
    best = on
    if r > 0.0:
        # within the ball; the answer on the target stands where the ball's is no better
        # (the ball's optimum is then not unique, and the one on the target is the
        # natural pick among them)
        ball = _best_from(robot, p, aset, r, start + ([] if on is None else [on[1]]), tie_rad)
        if ball is not None and (on is None or ball[0] < on[0] - _SAME_RAD):
            best = ball
    if best is None:
        return None
    _, q, ok = best
    return _pose(robot, p, aset, q, ok)


def _distinct(start: list[np.ndarray]) -> list[np.ndarray]:
    """The starts without repeats (the exact analysis lists a branch's configuration once
    per root it came from): the same start gives the same answer, so a repeat only costs
    its IPOPT runs."""
    out: list[np.ndarray] = []
    for q in start:
        if not any(np.array_equal(q, o) for o in out):
            out.append(q)
    return out


def _margin(robot: Robot, q) -> float:
    return float(np.min(np.minimum(q - robot.lower, robot.upper - q)))


def _exact_from(robot: Robot, p, aset: ApproachSet, start) -> JawPose | None:
    """Where the pose can be met exactly (tool point, axis and jaw line), its configuration
    without IPOPT: Newton with the exact Hessian on |p - p*|^2 + |a - a*|^2 + |x - x*|^2
    from every start, the jaw either way round; an answer with the tool point on the target
    (2e-9 m) and both errors below 1e-7 rad is the minimum of errors that are never
    negative. Among such answers, the one furthest from the joint limits; None where there
    is none (or the set is a band: its member moves with the axis)."""
    if not aset.is_single_axis or not start:
        return None
    exact = [
        jp
        for sign in (1.0, -1.0)
        for jp in _newton_on_target(
            robot, p, aset, start, aset.axis, sign * aset.jaw_for(aset.axis)
        )
        if jp.error_rad < _SAME_RAD
    ]
    if not exact:
        return None
    return max(exact, key=lambda jp: _margin(robot, jp.q))


def _best_from(robot: Robot, p, aset: ApproachSet, r: float, start, tie: float = _SAME_RAD):
    """(larger error, q, converged) of the best answer of the NLP from every start, the
    jaw either way round (of those within ``tie`` [rad] of the least error, the one
    furthest from the joint limits); None where no answer has the tool point within r."""
    solver, lbg, ubg = _solver(robot, r == 0.0)
    found: list[tuple[float, np.ndarray, bool]] = []
    for q0 in start:
        for sign in (1.0, -1.0):
            q = np.clip(q0, robot.lower, robot.upper)
            ok = False
            for _outer in range(1 if aset.is_single_axis else 6):
                a_now = robot.fk_position_axis(q)[1]
                target = aset.axis if aset.is_single_axis else aset.nearest(a_now)
                want = sign * aset.jaw_for(target)
                t0 = max(float(np.sum((a_now - target) ** 2)), 1e-12)
                sol = solver(
                    x0=np.concatenate([q, [4.0 * t0 + 4.0]]),
                    p=np.concatenate([p, target, want, [max(r * r, 1e-300)]]),
                    lbx=np.concatenate([robot.lower, [0.0]]),
                    ubx=np.concatenate([robot.upper, [4.0]]),
                    lbg=lbg,
                    ubg=ubg,
                )
                ok = bool(solver.stats().get("success", False))
                q_new = np.clip(np.array(sol["x"]).reshape(-1)[:5], robot.lower, robot.upper)
                moved = float(np.max(np.abs(q_new - q)))
                q = q_new
                if moved < 1e-10:
                    break
            jp = _pose(robot, p, aset, q, ok)
            if jp.position_error_m > max(r * (1 + 1e-6), 1e-9) + 1e-9:
                continue
            e = jp.error_rad
            if r == 0.0 and e < _POLISH_RAD:
                q, e = _polish(robot, p, aset, q, e, sign)
            found.append((e, q, ok))
    if not found:
        return None
    # among answers as good as the best (within tie), the one furthest from the limits
    least = min(e for e, _, _ in found)
    return max((f for f in found if f[0] <= least + tie), key=lambda f: _margin(robot, f[1]))


def _polish(robot: Robot, p, aset: ApproachSet, q, e: float, sign: float):
    """An answer on the target with a small larger error e, polished where the pose is
    exact (:func:`_newton_on_target` from it), kept where e drops. Returns (q, e)."""
    target = aset.nearest(robot.fk_position_axis(q)[1])
    for jp in _newton_on_target(robot, p, aset, q[None], target, sign * aset.jaw_for(target)):
        if jp.error_rad < e:
            return jp.q, jp.error_rad
    return q, e
