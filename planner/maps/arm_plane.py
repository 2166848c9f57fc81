"""Reachability maps: the approach error over a grid of radius and height in the arm plane.

The grid lies in the vertical plane of the arm at pan 0: a cell at radius r from the pan
axis and height z (base frame) is the point ``pan_point + r u + z e_z`` with u the
horizontal direction the arm reaches along at q = 0. The required approach is the same in
every cell: straight down, radial (horizontal, outward along u), or pitched ``DEG`` below
horizontal (``cos(DEG) u - sin(DEG) e_z``).

- ``exact``: the arm at pan 0, the tool point exactly on the cell; for each of the two
  roll angles that put the tool point in the plane, the best wrist pitch is found in
  closed form on the circle of reachable tool axes, the joint limits cutting that circle
  into arcs whose ends are found by bisection (see :mod:`planner.approach`). Vectorised
  over all cells.
- ``weighted``: the 1000 : 1 weighted optimum over all five joints (pan included), by the
  batched Newton solver, warm-started from the exact cells and then from each cell's
  neighbours along the grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.analytic import kernels as K
from planner.analytic import planar_arm
from planner.approach import ApproachSet
from planner.approach.exact import N_BETA
from planner.errors import InputError
from planner.ik import DEFAULT_WEIGHTS
from planner.ik.seeds import box_seeds
from planner.ik.solve import newton
from planner.model import Robot

__all__ = ["ReachMap", "reach_map", "map_approach", "parse_approach"]

_NEAR_AXIS_M = 0.06  # cells closer to the pan axis also start from the joint-box spread


@dataclass(frozen=True)
class ReachMap:
    """Approach error over a (height, radius) grid.

    Attributes:
        radius_m: (nr,) radii from the pan axis [m].
        height_m: (nz,) heights, base frame [m].
        approach: "down", "radial" or "pitch:DEG".
        mode: "exact" or "weighted".
        error_deg: (nz, nr) approach error [deg]; NaN where the cell is out of reach
            (exact mode) .
        position_error_mm: (nz, nr) tool-point error [mm] (0 in exact mode).
        q: (nz, nr, 5) joint angles [rad]; NaN where out of reach.
        reachable: (nz, nr) whether the tool point can be put exactly on the cell with the
            arm at pan 0.
    """

    radius_m: np.ndarray
    height_m: np.ndarray
    approach: str
    mode: str
    error_deg: np.ndarray
    position_error_mm: np.ndarray
    q: np.ndarray = field(repr=False)
    reachable: np.ndarray = field(repr=False, default=None)

    def at(self, radius: float, height: float) -> float:
        """Error [deg] of the cell nearest to (radius, height)."""
        i = int(np.argmin(np.abs(self.height_m - height)))
        j = int(np.argmin(np.abs(self.radius_m - radius)))
        return float(self.error_deg[i, j])


def parse_approach(text: str) -> tuple[str, float]:
    """'down' | 'radial' | 'pitch:DEG' -> (name, pitch below horizontal [deg])."""
    t = text.strip().lower()
    if t == "down":
        return "down", 90.0
    if t == "radial":
        return "radial", 0.0
    if t.startswith("pitch:"):
        try:
            deg = float(t.split(":", 1)[1])
        except ValueError:
            deg = math.nan
        if not math.isfinite(deg) or not -90.0 <= deg <= 90.0:
            raise InputError(f"--approach {text!r}: pitch must be a number of degrees in [-90, 90]")
        return f"pitch:{deg:g}", deg
    raise InputError(f"--approach {text!r}: expected down, radial or pitch:DEG (e.g. pitch:45)")


def _plane(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(pan point (3,) at z = 0, unit horizontal reach direction u (3,)) at pan 0."""
    arm = planar_arm(robot)
    pan_point = arm.A0[:3, 3].copy()
    axis = arm.A0[:3, 2]
    if abs(axis[2]) > 1e-12:  # where the pan axis crosses z = 0
        pan_point = pan_point - axis * (pan_point[2] / axis[2])
    tool0 = robot.fk_position_axis(np.zeros(5))[0]
    d = tool0 - pan_point
    d[2] = 0.0
    n = np.linalg.norm(d)
    u = d / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
    return pan_point, u


def map_approach(robot: Robot, pitch_deg: float) -> np.ndarray:
    _, u = _plane(robot)
    p = math.radians(pitch_deg)
    return math.cos(p) * u - math.sin(p) * np.array([0.0, 0.0, 1.0])


def _grid(lo: float, hi: float, step: float, name: str) -> np.ndarray:
    if not all(math.isfinite(v) for v in (lo, hi, step)):
        raise InputError(f"{name} and --step must be finite numbers")
    if step <= 0:
        raise InputError(f"--step must be > 0 m, got {step:g}")
    if hi <= lo:
        raise InputError(f"{name}: the first value must be below the second, got {lo:g} {hi:g}")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if n > 2000:
        raise InputError(f"{name} / --step gives {n} cells along one side; at most 2000")
    return lo + step * np.arange(n)


def reach_map(
    robot: Robot,
    approach: str = "down",
    mode: str = "exact",
    radius=(0.0, 0.45),
    height=(-0.10, 0.40),
    step: float = 0.005,
    weights=DEFAULT_WEIGHTS,
    progress=None,
) -> ReachMap:
    """Compute a map; see the module docstring.

    Args:
        progress: optional callable(done, total) for long runs.
    """
    name, pitch = parse_approach(approach)
    if mode not in ("exact", "weighted"):
        raise InputError(f"--mode {mode!r}: expected exact or weighted")
    R = _grid(float(radius[0]), float(radius[1]), float(step), "--radius")
    Z = _grid(float(height[0]), float(height[1]), float(step), "--height")
    if R[0] < 0:
        raise InputError(f"--radius must be >= 0 m, got {R[0]:g}")
    arm = planar_arm(robot)
    pan_point, u = _plane(robot)
    a_star = map_approach(robot, pitch)
    aset = ApproachSet.single(a_star)
    RR, ZZ = np.meshgrid(R, Z)
    P = pan_point + RR.reshape(-1, 1) * u + ZZ.reshape(-1, 1) * np.array([0.0, 0.0, 1.0])
    N = len(P)

    # exact: pan 0, both roll roots, best pitch on each circle (compiled, one row a cell)
    best_d = np.full(N, np.inf)
    best_q = np.full((N, 5), np.nan)
    chunk = 4096
    total = N
    for s0 in range(0, N, chunk):
        sl = slice(s0, min(N, s0 + chunk))
        rows = K.fixed_pan_many(
            arm.packed, np.ascontiguousarray(P[sl]), a_star, 0.0, 0.0, 0.0, N_BETA
        )
        fin = np.isfinite(rows[:, 0])
        qs, ok = K.configurations_many(
            arm.packed,
            np.ascontiguousarray(P[sl]),
            np.zeros(len(rows)),
            rows[:, 1],
            np.where(fin, rows[:, 2], np.nan),
        )
        good = fin & ok
        best_d[s0 : sl.stop][good] = rows[good, 0]
        best_q[s0 : sl.stop][good] = qs[good]
        if progress is not None:
            progress(sl.stop, total + 5)
    exact_err = np.where(np.isfinite(best_d), np.degrees(best_d), np.nan)

    if mode == "exact":
        return ReachMap(
            R,
            Z,
            name,
            mode,
            exact_err.reshape(len(Z), len(R)),
            np.zeros((len(Z), len(R))),
            best_q.reshape(len(Z), len(R), 5),
        )

    # weighted: seeds from the exact cells; unreachable cells take their nearest
    # reachable neighbour's exact configuration; then a pass from each cell's neighbours
    wp, wa = (float(w) for w in weights)
    shape = (len(Z), len(R))
    seeds = best_q.reshape(shape + (5,)).copy()
    have = np.isfinite(seeds[..., 0])
    if not have.any():
        raise InputError("no cell of the map is reachable; widen --radius/--height")
    filled = have.copy()
    while not filled.all():
        for axis in (0, 1):
            for shift in (1, -1):
                src = np.roll(seeds, shift, axis=axis)
                srcf = np.roll(filled, shift, axis=axis)
                edge = np.zeros_like(filled)
                if axis == 0:
                    edge[0 if shift == 1 else -1, :] = True
                else:
                    edge[:, 0 if shift == 1 else -1] = True
                take = ~filled & srcf & ~edge
                seeds[take] = src[take]
                filled = filled | take
    Pg = P.reshape(shape + (3,))
    zero = np.zeros(3)
    cost = np.full(shape, np.inf)
    sol = seeds.copy()
    passes = [None, (1, 0), (-1, 0), (0, 1), (0, -1)]
    # the exact cells' seeds lie in the basin of the weighted optimum; the cells out of
    # reach start from their neighbours' answers as well
    redo = (~have).reshape(-1)
    for it, shift in enumerate(passes):
        start = seeds if shift is None else np.roll(sol, shift, axis=(0, 1))
        rows = np.arange(N) if shift is None else np.nonzero(redo)[0]
        if len(rows):
            Q, c, _ = newton(
                robot,
                start.reshape(-1, 5)[rows],
                Pg.reshape(-1, 3)[rows],
                a_star,
                zero,
                wp,
                wa,
                0.0,
            )
            flat_cost, flat_sol = cost.reshape(-1), sol.reshape(-1, 5)
            better = c < flat_cost[rows] - 1e-15
            flat_sol[rows[better]] = Q[better]
            flat_cost[rows[better]] = c[better]
        if progress is not None:
            progress(total + it + 1, total + 5)
    # near the pan axis the pan is free to take any value, so the weighted optimum need
    # not lie near pan 0 or the neighbours' answers: those cells also start from the
    # spread over the whole joint box
    near = np.nonzero(RR.reshape(-1) < _NEAR_AXIS_M)[0]
    if len(near):
        box = box_seeds(robot)
        rows = np.repeat(near, len(box))
        Qb, cb, _ = newton(
            robot, np.tile(box, (len(near), 1)), Pg.reshape(-1, 3)[rows], a_star, zero, wp, wa, 0.0
        )
        flat_cost, flat_sol = cost.reshape(-1), sol.reshape(-1, 5)
        for k, cell in enumerate(near):
            j = k * len(box) + int(np.argmin(cb[k * len(box) : (k + 1) * len(box)]))
            if cb[j] < flat_cost[cell] - 1e-15:
                flat_cost[cell], flat_sol[cell] = cb[j], Qb[j]
    pos, axes = robot.fk_position_axis(sol.reshape(-1, 5))
    err = np.degrees(aset.distance(axes)).reshape(shape)
    perr = 1000 * np.linalg.norm(pos - P, axis=1).reshape(shape)
    return ReachMap(R, Z, name, mode, err, perr, sol, have)
