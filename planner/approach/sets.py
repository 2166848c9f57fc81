"""Required approaches as sets of tool axes: :class:`ApproachSet`.

Every kind of required approach (one axis, one axis with any roll, vertical with any yaw,
symmetric about an axis, a cone) is a band of unit axes about a centre, plus a roll rule.
The distance from a tool axis to the set is a great-circle angle, computed by the compiled
:func:`planner.analytic.kernels.band_distances`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import numpy as np

from planner.analytic import kernels as K
from planner.errors import InputError

__all__ = ["APPROACH_KINDS", "ApproachSet", "band_distance"]


_NAMED_HINT = (
    ": straight down is (0, 0, -1), ApproachSet.vertical() for any yaw; the names down, "
    "radial and pitch:DEG are the reach map's (planner.maps.reach_map(approach=...))"
)
"""Said where an approach axis is given by a name: an ApproachSet takes vectors (the maps'
:func:`planner.maps.parse_approach` reads the names)."""


def _numbers(v, name: str, shape: tuple[int, ...] | None = None, finite: bool = True):
    """``v`` as a float array (of ``shape`` when given; finite with ``finite``), or a
    one-line InputError for anything but real numbers: a string or None is refused, not
    parsed (``"0"`` would be 0.0, and a name such as ``"down"`` raised numpy's ValueError)."""
    a = None
    try:
        raw = np.asarray(v)
        kind = raw.dtype.kind
        if kind == "O":  # Python objects: real numbers only (not bools)
            ok = all(isinstance(c, Real) and not isinstance(c, bool) for c in raw.reshape(-1))
        else:
            ok = kind in "iuf"
        if ok:
            a = raw.astype(float, copy=False)
            if shape == (3,):
                a = a.reshape(-1)
    except (TypeError, ValueError):  # ragged nesting
        a = None
    if (
        a is not None
        and (shape is None or a.shape == shape)
        and (not finite or np.isfinite(a).all())
    ):
        return a
    if shape == (3,):
        need = "three finite numbers (x, y, z)"
    elif shape is not None:
        need = f"a finite {shape} array of numbers"
    else:
        need = "numbers"
    if isinstance(v, str):
        shown = f"the str {v[:40]!r}" + (_NAMED_HINT if name == "approach axis" else "")
    elif a is not None and shape is not None and a.shape != shape:
        shown = f"shape {a.shape}"
    else:
        shown = f"{v!r:.60}"
    raise InputError(f"{name} must be {need}, got {shown}")


def _is_number(v) -> bool:
    """True for one real number (an int, a float, a numpy scalar or 0-d array of them), not
    a bool or a string (``float("30")`` parses)."""
    if isinstance(v, np.ndarray):
        return v.ndim == 0 and v.dtype.kind in "iuf"
    return isinstance(v, Real) and not isinstance(v, (bool, np.bool_))


def _unit(v, name: str) -> np.ndarray:
    a = _numbers(v, name, (3,))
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
        for v in (self.min_angle_rad, self.max_angle_rad):
            if not _is_number(v):
                raise InputError(f"approach angles must be numbers [rad], got {v!r:.40}")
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
        """Every axis within ``half_angle_deg`` [deg] of ``axis``."""
        if not _is_number(half_angle_deg):
            raise InputError(
                f"cone half angle must be a number of degrees in [0, 180), got {half_angle_deg!r:.40}"
            )
        h = math.radians(float(half_angle_deg))
        if not math.isfinite(h) or h < 0 or h >= math.pi:
            raise InputError(f"cone half angle must be in [0, 180) deg, got {half_angle_deg!r}")
        return cls("cone", axis, axis, 0.0, h)

    def rotated(self, R) -> ApproachSet:
        """The same set in a frame turned by the rotation R (3, 3): every direction v of
        it (axis, centre, jaw) becomes ``R v``; the angles and the roll rule stay."""
        R = _numbers(R, "a rotation", (3, 3))
        axis = R @ self.axis
        centre = axis if self.centre is self.axis else R @ self.centre
        jaw = None if self.jaw is None else R @ self.jaw
        return ApproachSet(self.kind, axis, centre, self.min_angle_rad, self.max_angle_rad, jaw)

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
        a = _numbers(a, "tool axes", finite=False)  # the norms below say it
        c = self.centre
        if a.shape[-1:] != (3,):
            raise InputError(f"tool axes must have shape (..., 3), got {a.shape}")
        flat = np.ascontiguousarray(a.reshape(-1, 3))
        norms = np.sqrt(np.einsum("ij,ij->i", flat, flat))
        if not (np.isfinite(norms).all() and (norms > 1e-12).all()):  # NaN read as 0 rad
            raise InputError("tool axes must be finite and non-zero vectors")
        d = K.band_distances(
            flat, c[0], c[1], c[2], self.min_angle_rad, self.max_angle_rad
        ).reshape(a.shape[:-1])
        return d if d.ndim else d[()]

    error = distance

    @property
    def across(self) -> np.ndarray:
        """(3,) a unit vector across the centre: the side :meth:`nearest` takes for an
        axis on the centre's line (any side will do)."""
        return _any_perpendicular(self.centre)

    def nearest(self, axis: np.ndarray) -> np.ndarray:
        """(3,) the member of the set closest to a unit ``axis`` (3,)."""
        a = np.asarray(axis, dtype=float)
        phi = math.acos(float(np.clip(a @ self.centre, -1.0, 1.0)))
        target = min(max(phi, self.min_angle_rad), self.max_angle_rad)
        side = a - (a @ self.centre) * self.centre
        if np.linalg.norm(side) < 1e-12:  # on the centre line: any side will do
            side = self.across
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
