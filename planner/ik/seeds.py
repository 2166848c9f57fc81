"""Starting points of the weighted IK's global search, per robot and per target.

Besides the exact-position branches (:func:`planner.approach.best_approach`), the search
starts from postures aimed at the target (:func:`spread_seeds`), a fixed spread over the
joint box with its corners (:func:`box_and_corners`) and the few configurations of least
cost from a per-robot table (:func:`global_seeds`). The tables are built once per robot.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from planner.analytic import planar_arm
from planner.ik import kernels as K
from planner.kinematics import fk_position_axis
from planner.model import Robot

__all__ = [
    "SCAN_KEEP",
    "SCAN_POOL",
    "SCAN_SEP",
    "aim_table",
    "aimed_pan",
    "box_and_corners",
    "box_base",
    "box_seeds",
    "global_seeds",
    "halton",
    "scan_table",
    "spread_seeds",
]


_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29)


def halton(n: int, d: int = 5) -> np.ndarray:
    """Points 1..n of the unscrambled Halton sequence in [0, 1)^d, (n, d): coordinate j of
    point i is the radical inverse of i in the j-th prime base (its base-b digits mirrored
    about the point). The same numbers as SciPy's ``qmc.Halton(d, scramble=False)``,
    ``random(n + 1)[1:]``, without loading ``scipy.stats`` (over a second of start-up).

    Args:
        n: number of points (point 0, the origin, is left out).
        d: dimension, at most 10.
    """
    if not 1 <= d <= len(_PRIMES):
        raise ValueError(f"halton: d must be 1..{len(_PRIMES)}, got {d}")
    out = np.zeros((n, d))
    index = np.arange(1, n + 1)
    for j, base in enumerate(_PRIMES[:d]):
        i = index.copy()
        scale = 1.0
        while i.any():
            scale /= base
            i, digit = np.divmod(i, base)
            out[:, j] += digit * scale
    return out


_AIM: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_CORNERS = np.array(np.meshgrid(*[(0.0, 1.0)] * 3, indexing="ij")).reshape(3, -1).T


def aim_table(robot: Robot) -> tuple[np.ndarray, ...]:
    """Per robot: pan samples over the range, the azimuth of the tool point about the pan
    axis at each with the flex joints at zero, the pan axis point, a coarse spread of
    flex postures (64, 3) and the flex-limit corner postures (8, 5)."""
    table = _AIM.get(robot)
    if table is None:
        lo, hi = robot.lower, robot.upper
        pan_pt = planar_arm(robot).A0[:3, 3]
        pans = np.linspace(lo[0], hi[0], 73)
        Q = np.zeros((len(pans), 5))
        Q[:, 0] = pans
        pos = robot.fk_position_axis(Q)[0] - pan_pt
        azimuth = np.arctan2(pos[:, 1], pos[:, 0])
        fr = np.linspace(0.15, 0.85, 4)
        grid = np.array(np.meshgrid(fr, fr, fr, indexing="ij")).reshape(3, -1).T
        flex = lo[1:4] + grid * (hi[1:4] - lo[1:4])
        corners = np.empty((len(_CORNERS), 5))  # the flex-limit corners, pan filled later
        corners[:, 0] = 0.0
        corners[:, 1:4] = lo[1:4] + _CORNERS * (hi[1:4] - lo[1:4])
        corners[:, 4] = 0.5 * (lo[4] + hi[4])
        table = (pans, azimuth, pan_pt, flex, corners)
        _AIM[robot] = table
    return table


def aimed_pan(robot: Robot, p: np.ndarray) -> float:
    """The pan sample (of 73 over the range) that puts the tool point at zero flex closest
    in azimuth to the target (model-agnostic)."""
    pans, azimuth, pan_pt = aim_table(robot)[:3]
    return K.aimed_pan(pans, azimuth, math.atan2(p[1] - pan_pt[1], p[0] - pan_pt[0]))


def spread_seeds(robot: Robot, p: np.ndarray) -> np.ndarray:
    """Postures aimed at the target's azimuth: a coarse spread over the flex joints."""
    flex = aim_table(robot)[3]
    seeds = np.zeros((len(flex), 5))
    seeds[:, 0] = aimed_pan(robot, p)
    seeds[:, 1:4] = flex
    seeds[:, 4] = 0.5 * (robot.lower[4] + robot.upper[4])
    return seeds


_BOX: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def box_seeds(robot: Robot, n: int = 24) -> np.ndarray:
    """n fixed quasi-random configurations (Halton) over the joint box, the pan's limits
    included."""
    cache = _BOX.setdefault(robot, {})
    if n not in cache:
        u = halton(n)
        u[: n // 8, 0] = 0.0  # a few at each pan limit
        u[n // 8 : n // 4, 0] = 1.0
        cache[n] = robot.lower + u * (robot.upper - robot.lower)
    return cache[n]


_BOX_HALTON = 8  # quasi-random box seeds of the weighted solve


def box_base(robot: Robot) -> tuple[np.ndarray, int, int]:
    """The weighted solve's spread over the joint box before it is aimed (see
    :func:`box_and_corners`): the (32, 5) array, read-only, and the first row and number of
    the rows whose pan is set to the aimed pan."""
    box = _BOX_CORNERS.get(robot)
    if box is None:
        lo, hi = robot.lower, robot.upper
        bits = np.array(np.meshgrid(*[(0.0, 1.0)] * 4, indexing="ij")).reshape(4, -1).T
        full = np.empty((len(bits), 5))
        full[:, :4] = lo[:4] + bits * (hi[:4] - lo[:4])
        full[:, 4] = 0.5 * (lo[4] + hi[4])
        box = np.vstack([box_seeds(robot, _BOX_HALTON), aim_table(robot)[4], full])
        box.setflags(write=False)
        _BOX_CORNERS[robot] = box
    return box, _BOX_HALTON, len(_CORNERS)


def box_and_corners(robot: Robot, p: np.ndarray) -> np.ndarray:
    """The weighted solve's spread over the joint box, one (32, 5) array: eight
    quasi-random configurations, the eight flex corners aimed at p, and the sixteen
    corners of the pan and flex box (roll at mid-range).

    The flex corners have shoulder_lift, elbow_flex and wrist_flex each at a limit: where
    those joints meet their limits together the exact-position configurations can be a
    single isolated pose, which no sampling of the arm plane finds (the weighted solve
    from here does). Far from what the arm can do, the optimum has most joints at a limit
    (pan, shoulder_lift, elbow_flex and wrist_flex all four, 40 mm and 45 deg off, in
    one of 1,200 random problems), the basins the box corners start in: with them in
    place of sixteen more quasi-random seeds the planner's cost was never above
    120-start L-BFGS-B's on those 1,200 (above it on two without them).
    """
    base, first, count = box_base(robot)
    box = base.copy()
    box[first : first + count, 0] = aimed_pan(robot, p)
    return box


_BOX_CORNERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_TABLE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_TABLE_SIZE = 4096  # configurations in the per-robot table the scan ranks
SCAN_KEEP = 4
"""Distinct table configurations added to the box spread."""
SCAN_SEP = 0.5
"""[rad] How far apart (largest pan/flex difference) the table's picks must be."""
SCAN_POOL = 64
"""Table configurations of least cost the picks are chosen from."""


def scan_table(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per robot: _TABLE_SIZE quasi-random configurations (Halton) over the joint box,
    with their tool points and axes."""
    table = _TABLE.get(robot)
    if table is None:
        u = halton(_TABLE_SIZE)
        Q = np.ascontiguousarray(robot.lower + u * (robot.upper - robot.lower))
        # the batched numpy FK: one pass over the table, as fast as the compiled loop
        # and free of it where the kernels run interpreted
        pos, axes = fk_position_axis(robot.chain, Q)
        pos, axes = np.ascontiguousarray(pos), np.ascontiguousarray(axes)
        table = (Q, pos, axes)
        _TABLE[robot] = table
    return table


def global_seeds(robot: Robot, p: np.ndarray, axis: np.ndarray, wp: float, wa: float):
    """The starting points that look for the weighted optimum away from the
    exact-position branches: the box spread, the corner postures, and the few distinct
    configurations of a per-robot table of least cost for this target and axis (on 600
    random problems against 120-start L-BFGS-B the table's picks found the two optima
    the box spread alone missed: pan, shoulder_lift and wrist_flex at limits, the tool
    point 3-9 mm off)."""
    Dq, Dp, Da = scan_table(robot)
    picks = K.scan_seeds(
        Dq,
        Dp,
        Da,
        # writeable: a read-only array is another numba type (another compiled version)
        np.require(p, dtype=float, requirements=["C", "W"]),
        np.require(axis, dtype=float, requirements=["C", "W"]),
        wp,
        wa,
        SCAN_KEEP,
        SCAN_SEP,
        SCAN_POOL,
    )
    return np.vstack([box_and_corners(robot, p), picks])
