"""Required approaches as sets of axes, and the best approach at an exact position.

At a fixed tool point the arm can still choose pan (inside an interval: the tool point's
offset from the roll axis lets the arm plane turn a little, up to asin(7.9 mm / r) on the
SO-101), the roll angle that goes with it (two roots), the planar angle beta of the wrist
and the elbow branch. The tool axis is then ``R_base_J1(q0) Rz(beta) h(q4)`` (see
:mod:`planner.analytic`). For a fixed pan and roll the axis sweeps a circle as beta turns,
so its distance to a required axis is a closed-form function of beta; the joint limits cut
that circle into arcs, whose ends are found by bisection. Minimising over pan (a grid, then
zooming in on the best bracket) gives the smallest approach error reachable with the tool
point exactly on the target, together with a configuration that attains it.

The certified lower bound is that minimum over the reachable-axis set, less the width of
the last pan bracket and the bisection tolerance (each bounds how much the sampled minimum
can exceed the true one, since the axis moves at most one radian per radian of pan or
beta). The attained error is measured on the returned configuration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _kernels as K
from .analytic import PlanarArm, planar_arm
from .errors import InputError
from .robot import Robot

__all__ = [
    "APPROACH_KINDS",
    "ApproachSet",
    "ExactApproach",
    "band_distance",
    "best_approach",
    "best_approaches",
]

_N_PAN = 33  # pan samples per reachable pan interval
_N_BETA = 360  # scan step on a beta circle (1 deg) when searching for the limits' arc ends
_ZOOM_ROUNDS = 12
_ZOOM_POINTS = 9
_PAN_TOL = 2e-5  # [rad] final width of the pan bracket


def _unit(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise InputError(f"{name} must be three finite numbers, got {v!r}")
    n = math.sqrt(float(a @ a))
    if n < 1e-12:
        raise InputError(f"{name} must not be the zero vector")
    return a / n


def _rotate(v: np.ndarray, k: np.ndarray, angle: float) -> np.ndarray:
    """v turned about the unit axis k by angle (Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(k, v) * s + k * float(k @ v) * (1 - c)


def _any_perpendicular(v: np.ndarray) -> np.ndarray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    w = helper - (helper @ v) * v
    return w / np.linalg.norm(w)


APPROACH_KINDS = ("axis", "axis_free_roll", "vertical_any_yaw", "symmetric", "cone")


@dataclass(frozen=True, eq=False)
class ApproachSet:
    """A required approach: the set of tool axes (approach directions) that do the task.

    Every kind is the band of unit axes ``a`` with
    ``min_angle_rad <= angle(a, centre) <= max_angle_rad``, plus a roll rule:

    ======================  ==========  ===============  ======================
    kind                    centre      angles [rad]     roll
    ======================  ==========  ===============  ======================
    axis                    axis        0, 0             jaw, or free
    axis_free_roll          axis        0, 0             free
    vertical_any_yaw        down        0, 0             free
    symmetric               about       theta, theta     jaw turned about centre, or free
    cone                    axis        0, half angle    free
    ======================  ==========  ===============  ======================

    The distance from a tool axis to the set is the great-circle distance
    ``max(0, min_angle - phi, phi - max_angle)`` with ``phi = angle(a, centre)``.

    Attributes:
        kind: one of :data:`APPROACH_KINDS`.
        axis: (3,) unit nominal axis: the one given (straight down for vertical_any_yaw).
        centre: (3,) unit axis the angles are measured from.
        min_angle_rad, max_angle_rad: the band's bounds [rad].
        jaw: (3,) unit jaw line (tool x) for ``axis``/``symmetric`` (perpendicular to the
            axis), or None (roll free).
    """

    kind: str
    axis: np.ndarray
    centre: np.ndarray
    min_angle_rad: float = 0.0
    max_angle_rad: float = 0.0
    jaw: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.kind not in APPROACH_KINDS:
            raise InputError(
                f"unknown approach kind {self.kind!r}; kinds are: {', '.join(APPROACH_KINDS)}"
            )
        axis = _unit(self.axis, "approach axis")
        same = self.centre is self.axis  # one vector given for both (single, free roll)
        centre = axis if same else _unit(self.centre, "approach centre")
        lo, hi = float(self.min_angle_rad), float(self.max_angle_rad)
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0 or hi > math.pi or lo > hi:
            raise InputError(
                f"approach angles must satisfy 0 <= min <= max <= 180 deg, got "
                f"{math.degrees(lo):g} and {math.degrees(hi):g}"
            )
        jaw = self.jaw
        if jaw is not None:
            jaw = _unit(jaw, "jaw direction")
            jaw = jaw - (jaw @ axis) * axis
            if np.linalg.norm(jaw) < 1e-9:
                raise InputError("the jaw direction must not be parallel to the approach axis")
            jaw = jaw / np.linalg.norm(jaw)
        for name, v in (("axis", axis), ("centre", centre), ("jaw", jaw)):
            if v is not None:
                v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "min_angle_rad", lo)
        object.__setattr__(self, "max_angle_rad", hi)

    # constructors -------------------------------------------------------------------
    @classmethod
    def single(cls, axis, jaw=None) -> ApproachSet:
        """One axis (and the jaw direction too, if given)."""
        return cls("axis", axis, axis, jaw=jaw)

    @classmethod
    def free_roll(cls, axis) -> ApproachSet:
        """One axis, any roll."""
        return cls("axis_free_roll", axis, axis)

    free_roll_axis = free_roll

    @classmethod
    def vertical(cls) -> ApproachSet:
        down = np.array([0.0, 0.0, -1.0])
        return cls("vertical_any_yaw", down, down)

    @classmethod
    def symmetric_about(cls, axis, about, jaw=None) -> ApproachSet:
        """Every axis at the angle ``axis`` makes with ``about``."""
        a, c = _unit(axis, "approach axis"), _unit(about, "symmetry axis")
        theta = math.acos(max(-1.0, min(1.0, float(a @ c))))
        return cls("symmetric", a, c, theta, theta, jaw=jaw)

    @classmethod
    def within_cone(cls, axis, half_angle_deg: float) -> ApproachSet:
        h = math.radians(float(half_angle_deg))
        if not math.isfinite(h) or h < 0 or h >= math.pi:
            raise InputError(f"cone half angle must be in [0, 180) deg, got {half_angle_deg!r}")
        return cls("cone", axis, axis, 0.0, h)

    # geometry -----------------------------------------------------------------------
    @property
    def is_single_axis(self) -> bool:
        """True when the set is one axis (whatever the roll rule)."""
        return self.max_angle_rad == 0.0

    @property
    def roll_free(self) -> bool:
        return self.jaw is None

    def distance(self, a: np.ndarray) -> np.ndarray:
        """Angle [rad] from unit tool axes a (..., 3) to the set (0 inside it).

        The angle to the centre is ``atan2(|a x c|, a . c)``, exact down to the smallest
        angles: ``arccos(a . c)`` cannot tell 1e-9 rad from 0 (the cosine rounds to 1;
        its smallest non-zero answer is 1.5e-8 rad).
        """
        a = np.asarray(a, dtype=float)
        c = self.centre
        if a.shape[-1:] != (3,):
            raise InputError(f"tool axes must have shape (..., 3), got {a.shape}")
        flat = np.ascontiguousarray(a.reshape(-1, 3))
        d = K.band_distances(
            flat, c[0], c[1], c[2], self.min_angle_rad, self.max_angle_rad
        ).reshape(a.shape[:-1])
        return d if d.ndim else d[()]

    error = distance

    def nearest(self, axis: np.ndarray) -> np.ndarray:
        """(3,) the member of the set closest to a unit ``axis`` (3,)."""
        a = np.asarray(axis, dtype=float)
        phi = math.acos(float(np.clip(a @ self.centre, -1.0, 1.0)))
        target = min(max(phi, self.min_angle_rad), self.max_angle_rad)
        side = a - (a @ self.centre) * self.centre
        if np.linalg.norm(side) < 1e-12:  # on the centre line: any side will do
            side = _any_perpendicular(self.centre)
        side = side / np.linalg.norm(side)
        return math.cos(target) * self.centre + math.sin(target) * side

    def jaw_for(self, axis: np.ndarray) -> np.ndarray | None:
        """(3,) the jaw line required with a member ``axis`` of the set, or None (roll free).

        For ``symmetric`` the reference jaw turns about ``centre`` by the angle that takes
        the reference axis to ``axis``; the result is made exactly perpendicular to it.
        """
        if self.jaw is None:
            return None
        a = np.asarray(axis, dtype=float)
        jaw = np.array(self.jaw)
        if self.kind == "symmetric":
            u = self.axis - (self.axis @ self.centre) * self.centre
            w = a - (a @ self.centre) * self.centre
            if np.linalg.norm(w) > 1e-12 and np.linalg.norm(u) > 1e-12:
                angle = math.atan2(float(np.cross(u, w) @ self.centre), float(u @ w))
                jaw = _rotate(jaw, self.centre, angle)
        jaw = jaw - (jaw @ a) * a
        return jaw / np.linalg.norm(jaw)


def band_distance(t: np.ndarray, lo, hi) -> np.ndarray:
    """Distance [rad] to the band ``lo <= angle <= hi`` from t = a . centre."""
    phi = np.arccos(np.clip(t, -1.0, 1.0))
    return np.maximum(0.0, np.maximum(lo - phi, phi - hi))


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


def _pieces(arm: PlanarArm, p: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The reachable pan intervals of one point, merged where they touch."""
    buf = np.empty((6, 2))
    n = K.pan_pieces(arm.packed, float(p[0]), float(p[1]), float(p[2]), buf)
    merged: list[tuple[float, float]] = []
    for a, b in sorted((float(buf[i, 0]), float(buf[i, 1])) for i in range(n)):
        if merged and a <= merged[-1][1] + 1e-12:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return tuple(merged)


def best_approaches(
    robot: Robot | PlanarArm,
    P: np.ndarray,
    sets: Sequence[ApproachSet] | ApproachSet,
    *,
    pan_samples: int = _N_PAN,
    seeds: bool = True,
) -> list[ExactApproach]:
    """:func:`best_approach` for many queries at once: point ``P[i]`` with ``sets[i]`` (one
    set is used for every point).

    Args:
        P: (Q, 3) tool points [m], base frame.
        sets: Q approach sets, or one.
        pan_samples: pan samples per reachable pan piece before zooming in.
        seeds: also return every branch's best configuration (for the weighted IK).
    """
    arm = robot if isinstance(robot, PlanarArm) else planar_arm(robot)
    P = np.ascontiguousarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or not np.isfinite(P).all():
        raise InputError(f"target points must be finite (Q, 3), got shape {P.shape}")
    Q = len(P)
    if isinstance(sets, ApproachSet):
        sets = [sets] * Q
    sets = list(sets)
    if len(sets) != Q:
        raise InputError(f"{Q} points but {len(sets)} approach sets")
    centres = np.ascontiguousarray([st.centre for st in sets], dtype=float).reshape(Q, 3)
    los = np.array([st.min_angle_rad for st in sets], dtype=float)
    his = np.array([st.max_angle_rad for st in sets], dtype=float)
    out, branch = K.exact_many(
        arm.packed,
        P,
        centres,
        los,
        his,
        max(3, int(pan_samples)),
        _N_BETA,
        _ZOOM_POINTS,
        _ZOOM_ROUNDS,
        _PAN_TOL,
    )
    qbest, axes, ok, seed_q, n_seeds = K.exact_finish(arm.packed, P, out, branch, bool(seeds))
    results = []
    for i in range(Q):
        val, slack, az = float(out[i, 0]), float(out[i, 4]), float(out[i, 5])
        pieces = _pieces(arm, P[i])
        if not ok[i]:
            results.append(ExactApproach(False, math.inf, math.inf, None, None, az, pieces))
            continue
        results.append(
            ExactApproach(
                reachable=True,
                error_rad=float(sets[i].distance(axes[i])),
                lower_bound_rad=max(0.0, val - slack),
                q=qbest[i],
                axis=axes[i],
                azimuth_error_rad=az,
                pan_intervals_rad=pieces,
                seeds=tuple(seed_q[i, : n_seeds[i]]),
            )
        )
    return results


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
    sets_l = [sets] if single else list(sets)
    p = np.asarray(p, dtype=float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise InputError(f"target point must be three finite numbers, got {p!r}")
    out = best_approaches(robot, np.broadcast_to(p, (len(sets_l), 3)), sets_l)
    return out[0] if single else out
