"""The feasible arcs of one (pan, roll) circle: the roots' flips against the full test, and
the best approach on a circle against a dense scan of beta.

On a circle of fixed pan and roll the wrist's planar angle beta is the one free variable.
The exact-approach analysis finds the arcs of beta inside the limits from the closed-form
roots of every limit equation and follows each root's flip of one constraint's bit
instead of testing every arc in full (``planner.analytic.kernels``); these tests hold
that walk to the full test at every arc and the circle's answer to a brute-force scan.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import load_robot
from planner.analytic import kernels as K
from planner.analytic import planar_arm

ROBOTS = ("so101", "so100", "koch")


def _random_circles(robot, n, rng):
    """(point, pan, roll) of n random circles through tool points the arm reaches (random
    configurations, moved up to 2 cm), at a random pan of the point's reach."""
    arm = planar_arm(robot)
    C = arm.packed
    q = rng.uniform(robot.lower, robot.upper, (n, 5))
    P = robot.fk_position_axis(q)[0] + rng.uniform(-0.02, 0.02, (n, 3))
    out = []
    buf = np.empty((6, 2))
    for p in P:
        npc = K.pan_pieces(C, float(p[0]), float(p[1]), float(p[2]), buf)
        if npc == 0:
            continue
        a, b = buf[int(rng.integers(npc))]
        q0 = float(rng.uniform(a, b))
        q4, ok = K._roll_root(C, q0, float(p[0]), float(p[1]), float(p[2]), int(rng.integers(2)))
        if ok:
            out.append((np.ascontiguousarray(p, dtype=float), q0, float(q4)))
    return arm, out


def _circle(C, p, q0, q4):
    """The circle's wrist-to-target vectors in the arm plane: (p1x, p1y, gx, gy)."""
    p1x, p1y, _ = K.j1_point(C, q0, *p)
    g0, g1, _ = K.m_rz(C, q4, K._T5)
    return p1x, p1y, g0 + C[K._W], g1 + C[K._W + 1]


@pytest.mark.parametrize("name", ROBOTS)
def test_root_flips_follow_the_full_test(name):
    """Walking round the circle from a full test at one arc, each root's flip gives the
    full test's mask at the next arc, wherever the flip is known (on random circles of
    every built-in arm)."""
    robot = load_robot(name)
    rng = np.random.default_rng(11)
    arm, circles = _random_circles(robot, 400, rng)
    C = arm.packed
    assert C[K._LIM + 20] == 1.0  # the built-in arms can be tracked
    scratch = np.empty((2, 3))
    work = np.empty(120)  # the roots at 0..39, their labels at 80..119
    checked = 0
    for p, q0, q4 in circles:
        p1x, p1y, gx, gy = _circle(C, p, q0, q4)
        nr = K._limit_roots(C, p1x, p1y, gx, gy, work, 0)
        roots, labels = work[:40], work[80:120]
        if nr < 2:
            continue
        order = np.argsort(roots[:nr] % (2 * math.pi))
        rel = roots[:nr][order] % (2 * math.pi)
        lab = labels[:nr][order]
        mask = None
        for i in range(nr):
            s0 = rel[i]
            s1 = rel[i + 1] if i + 1 < nr else rel[0] + 2 * math.pi
            if mask is not None:
                f = K._flip(C, p1x, p1y, gx, gy, s0, int(lab[i]))
                mask = None if f < 0 else mask ^ f
            if s1 - s0 < 1e-9:
                mask = None  # too narrow to test its middle against rounding
                continue
            full = K._status(C, p1x, p1y, gx, gy, 0.5 * (s0 + s1), scratch)
            if mask is not None:
                assert mask == full, (name, p, q0, q4, i)
                checked += 1
            mask = full
    assert checked > 1000


@pytest.mark.parametrize("name", ROBOTS)
def test_status_agrees_with_the_margins(name):
    """The full test's mask says feasible exactly where an elbow branch has every margin
    >= 0 (planner.analytic.kernels.margins), at random beta of random circles."""
    robot = load_robot(name)
    rng = np.random.default_rng(12)
    arm, circles = _random_circles(robot, 200, rng)
    C = arm.packed
    scratch, qq = np.empty((2, 3)), np.empty((2, 3))
    n_ok = 0
    for p, q0, q4 in circles:
        p1x, p1y, gx, gy = _circle(C, p, q0, q4)
        for beta in rng.uniform(-math.pi, math.pi, 20):
            m0, m1 = K.margins(C, p1x, p1y, gx, gy, beta, qq)
            ok = K._mask_ok(K._status(C, p1x, p1y, gx, gy, beta, scratch))
            assert ok == (max(m0, m1) >= 0.0)
            n_ok += ok
    assert n_ok > 50


@pytest.mark.parametrize("name", ROBOTS)
def test_best_on_circle_against_a_dense_scan(name):
    """The best approach on a circle (random circles, random axes and bands) against the
    feasible beta of a 0.05 deg scan: never worse than the scan, attained inside the
    limits, and within the scan's step of it (the axis turns one radian per radian of
    beta) but where the best arc is narrower than the step."""
    robot = load_robot(name)
    rng = np.random.default_rng(13)
    arm, circles = _random_circles(robot, 120, rng)
    C = arm.packed
    betas = np.linspace(-math.pi, math.pi, 7201)
    step = betas[1] - betas[0]
    qq = np.empty((2, 3))
    compared = wide = 0
    for p, q0, q4 in circles:
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        lo = float(rng.choice([0.0, rng.uniform(0.0, 0.6)]))
        hi = lo + float(rng.choice([0.0, rng.uniform(0.0, 0.6)]))
        d, beta = K.best_on_circle(C, *p, q0, q4, *c, lo, hi, np.zeros(1))
        p1x, p1y, gx, gy = _circle(C, p, q0, q4)
        feasible = [b for b in betas if max(K.margins(C, p1x, p1y, gx, gy, float(b), qq)) >= 0.0]
        if not feasible:
            assert math.isinf(d)
            continue
        ax = np.array([K.tool_axis_planar(C, q0, q4, float(b)) for b in feasible])
        brute = float(np.min(K.band_distances(np.ascontiguousarray(ax), *c, lo, hi)))
        assert math.isfinite(d)
        assert d <= brute + 1e-9
        # and it is attained: its own beta is inside the limits (to the roots' rounding)
        # with that distance (an arc narrower than the scan's step can hold it)
        assert max(K.margins(C, p1x, p1y, gx, gy, beta, qq)) >= -1e-9
        t = np.ascontiguousarray([K.tool_axis_planar(C, q0, q4, beta)])
        assert K.band_distances(t, *c, lo, hi)[0] == pytest.approx(d, abs=1e-9)
        wide += brute - d <= step
        compared += 1
    assert compared > 40
    assert wide >= compared - 3  # within the scan's step of it, but for the narrowest arcs


def test_the_walk_without_flips_gives_the_same_answers():
    """An arm whose arcs cannot be tracked (a flex joint with a full turn of range) tests
    every arc in full: on the SO-101's circles with tracking switched off, the same best
    approach and beta as with it."""
    robot = load_robot("so101")
    rng = np.random.default_rng(14)
    arm, circles = _random_circles(robot, 300, rng)
    C = arm.packed
    C_full = C.copy()
    C_full[K._LIM + 20] = 0.0
    for p, q0, q4 in circles:
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        lo = float(rng.choice([0.0, rng.uniform(0.0, 0.6)]))
        for Cx in (C, C_full):
            d, beta = K.best_on_circle(Cx, *p, q0, q4, *c, lo, lo, np.zeros(1))
            if Cx is C:
                d0, b0 = d, beta
        assert d == d0 and (beta == b0 or (math.isnan(beta) and math.isnan(b0)))
