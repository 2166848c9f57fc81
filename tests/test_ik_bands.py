"""The weighted IK with a band of approach axes and with the jaw term: the band's own
derivatives, the jaw term in the choice and in the reported cost, and the answers against
an independent multistart optimiser."""

from __future__ import annotations

import math

import numpy as np
import pytest
from brute_force import poe_arm
from scipy.optimize import minimize

import planner.ik.kernels as K
from planner import load_robot
from planner.approach import ApproachSet
from planner.ik import solve_ik
from planner.ik.solve import band_row


def _true_cost(robot, target, aset, wp, wa, wr, q) -> float:
    """The weighted cost from the robot's own FK: w_p |p - p*|^2 + w_a (2 - 2 cos d) +
    w_r |x - jaw|^2, d the angle from the tool axis to the set."""
    T = robot.fk(np.asarray(q, dtype=float)[None])[0]
    p, a, x = T[:3, 3], T[:3, 2], T[:3, 0]
    r = p - np.asarray(target, dtype=float)
    c = wp * float(r @ r) + wa * (2.0 - 2.0 * math.cos(float(aset.distance(a))))
    if aset.jaw is not None:
        e = x - aset.jaw
        c += wr * float(e @ e)
    return c


def _terms(robot, q, p, aim, wp, wa, want_h=True):
    g, H = np.zeros(5), np.zeros((5, 5))
    work = np.zeros((40, 3))
    A = np.ascontiguousarray(robot.chain.A)
    c = K._terms(A, np.asarray(q, float), p, aim, np.zeros(3), wp, wa, 0.0, g, H, want_h, work)
    return c, g, H


@pytest.mark.parametrize("kind", ["cone", "annulus", "symmetric"])
def test_band_terms_are_the_band_costs_derivatives(kind):
    """The Newton kernel's gradient and Hessian of a band's cost (the member nearest the
    tool axis as the target) match central differences of that cost; the fixed member's
    Hessian did not (it misses the band's curvature, and Newton crawled along the edge)."""
    robot = load_robot("so101")
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(60):
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        lo, hi = {"cone": (0.0, 0.4), "annulus": (0.5, 0.9), "symmetric": (1.1, 1.1)}[kind]
        aset = ApproachSet("cone" if kind != "symmetric" else "symmetric", c, c, lo, hi)
        aim = band_row(aset)
        q = robot.lower + rng.random(5) * (robot.upper - robot.lower)
        a = robot.fk_position_axis(q[None])[1][0]
        if aset.distance(a) < 0.05:
            continue  # inside the band, or at its edge: the cost is not smooth there
        p = robot.fk_position_axis(q[None])[0][0] + rng.normal(size=3) * 0.01
        cost, g, H = _terms(robot, q, p, aim, 1000.0, 1.0)
        assert cost == pytest.approx(_true_cost(robot, p, aset, 1000.0, 1.0, 0.0, q), rel=1e-12)
        h = 1e-6
        gf, Hf = np.zeros(5), np.zeros((5, 5))
        for i in range(5):
            dq = np.zeros(5)
            dq[i] = h
            cp, gp, _ = _terms(robot, q + dq, p, aim, 1000.0, 1.0)
            cm, gm, _ = _terms(robot, q - dq, p, aim, 1000.0, 1.0)
            gf[i] = (cp - cm) / (2 * h)
            Hf[i] = (gp - gm) / (2 * h)
        assert np.allclose(g, gf, rtol=1e-5, atol=1e-6), (g, gf)
        assert np.allclose(H, Hf, rtol=1e-4, atol=1e-4 * np.abs(Hf).max()), (H, Hf)
        checked += 1
    assert checked >= 20


# Problems where the weighted search ended above an independent optimiser (200-start
# L-BFGS-B): its answer (rounded to six digits) and cost. The planner must do as well.
_BANDS = [
    (
        "so100",
        [-0.157910, -0.266855, 0.129340],
        ("cone", [0.937370, 0.318710, 0.140578], [0.937370, 0.318710, 0.140578], 0.0, 0.538069),
        (5.23448, 0.811690),
        [-0.909190, 1.32363, -1.57079, -1.85, -1.99305],
    ),
    (
        "so100",
        [0.0540986, 0.150226, 0.0134301],
        (
            "symmetric",
            [-0.757113, 0.623725, -0.194286],
            [0.0472402, -0.844571, 0.533356],
            2.29986,
            2.29986,
        ),
        (4.59650, 0.0635318),
        [-0.268809, -1.74743, -0.910400, -1.85, -3.12836],
    ),
    (
        "koch",
        [0.0284479, 0.0106124, -0.000414728],
        ("cone", [-0.335365, -0.432355, 0.837018], [-0.335365, -0.432355, 0.837018], 0.0, 0.404380),
        (12.9730, 6.82290),
        [-2.47587, -1.25, 0.0594832, 1.570795, 0.543156],
    ),
]


@pytest.mark.parametrize("case", _BANDS, ids=["so100-cone", "so100-symmetric", "koch-cone"])
def test_band_answers_reach_the_independent_optimum(case):
    """Before, 0.2984 / 0.001278 / 0.01475 here: the box's steps aimed at the set's axis
    alone, and the seeds were aimed again only between whole solves."""
    name, target, (kind, axis, centre, lo, hi), weights, q_ref = case
    robot = load_robot(name)
    aset = ApproachSet(kind, axis, centre, lo, hi)
    r = solve_ik(robot, target, aset, weights)
    ref = _true_cost(robot, target, aset, *weights, 0.0, q_ref)
    mine = _true_cost(robot, target, aset, *weights, 0.0, r.q)
    assert mine <= ref * (1 + 1e-9)
    assert r.cost == pytest.approx(mine, rel=1e-9)
    assert r.status == "optimal"


_JAWS = [
    (
        "lekiwi",
        [0.119683, 0.308266, 0.321721],
        ApproachSet.single([0, 0, -1], jaw=[0.970055, -0.242887, 0]),
        (36005.1, 0.0175265),
        1.14238,
        [-1.33964, 0.297281, -1.28849, 1.05561, 1.61933],
    ),
    (
        "koch",
        [-0.0434971, -0.0179120, 0.0759727],
        ApproachSet.single([0.505973, 0.858118, -0.0873242], jaw=[0.744465, -0.383331, 0.546652]),
        (29.5949, 5.67617),
        0.838217,
        [0.533707, -0.00183116, 0.635848, 1.570795, 0.978565],
    ),
    (
        "so100",
        [-0.0562310, -0.0552113, -0.00250321],
        ApproachSet.single([0.0920698, 0.701707, -0.706492], jaw=[0.639506, -0.585511, -0.498206]),
        (26582.2, 0.173457),
        38.9279,
        [1.68561, -0.0398733, 1.57079, 1.07614, 2.42224],
    ),
]


@pytest.mark.parametrize("case", _JAWS, ids=["lekiwi", "koch", "so100"])
def test_jaw_term_counts_in_the_choice_and_the_cost(case):
    """With a roll weight the candidates were scored, and the cost reported, without the
    jaw term: 3.09 true (0.031 reported) where 0.033 is possible, 2.70 for 0.116, 7.43 for
    1.12."""
    name, target, aset, weights, wr, q_ref = case
    robot = load_robot(name)
    r = solve_ik(robot, target, aset, weights, roll_weight=wr)
    mine = _true_cost(robot, target, aset, *weights, wr, r.q)
    assert r.cost == pytest.approx(mine, rel=1e-9)
    assert mine <= _true_cost(robot, target, aset, *weights, wr, q_ref) * (1 + 1e-9)


def _multistart(robot, target, aset, wp, wa, starts, seed):
    """L-BFGS-B from uniform random starts on the band cost, with the independent
    product-of-exponentials kinematics of tests/brute_force.py and its gradient through
    the member nearest the tool axis (2 w_a Ja^T (a - m))."""
    arm = poe_arm(robot)
    t = np.asarray(target, dtype=float)

    def fg(q):
        p, a, Jp, Ja = arm.jacobians(q.tolist())
        p, a, Jp, Ja = np.array(p), np.array(a), np.array(Jp), np.array(Ja)
        m = aset.nearest(a) if aset.distance(a) > 0 else a
        r, e = p - t, a - m
        return wp * r @ r + wa * e @ e, 2.0 * wp * Jp @ r + 2.0 * wa * Ja @ e

    rng = np.random.default_rng(seed)
    bounds = list(zip(robot.lower, robot.upper, strict=True))
    best = math.inf
    for x0 in rng.uniform(robot.lower, robot.upper, size=(starts, 5)):
        res = minimize(fg, x0, jac=True, method="L-BFGS-B", bounds=bounds)
        best = min(best, float(res.fun))
    return best


@pytest.mark.parametrize("name", ["so101", "koch"])
def test_band_answers_against_multistart(name):
    """Random cones, annuli and symmetric sets at random reachable targets: the planner's
    cost is never above 40-start L-BFGS-B's."""
    robot = load_robot(name)
    rng = np.random.default_rng(11)
    for k in range(4):
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        kind, lo, hi = [("cone", 0.0, 0.3), ("cone", 0.4, 0.8), ("symmetric", 1.0, 1.0)][k % 3]
        aset = ApproachSet(kind, c, c, lo, hi)
        q = robot.lower + rng.random(5) * (robot.upper - robot.lower)
        target = robot.fk_position_axis(q[None])[0][0] + rng.normal(size=3) * 0.01
        r = solve_ik(robot, target, aset, (1000.0, 1.0))
        ref = _multistart(robot, target, aset, 1000.0, 1.0, 40, k)
        assert r.cost <= ref * (1 + 1e-6) + 1e-12, (k, r.cost, ref)


def test_compiled_nearest_member_is_the_sets_own():
    """planner.ik.kernels.nearest_member (the Newton kernel's target) against
    ApproachSet.nearest, on random axes and bands, and inside a band: the axis itself."""
    rng = np.random.default_rng(5)
    for _ in range(300):
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        lo = float(rng.uniform(0.0, 1.5))
        hi = float(rng.uniform(lo, math.pi))
        kind = "symmetric" if rng.random() < 0.3 else "cone"
        aset = ApproachSet(kind, c, c, lo, lo if kind == "symmetric" else hi)
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        m0, m1, m2, inside = K.nearest_member(a[0], a[1], a[2], band_row(aset))
        if inside:
            assert aset.distance(a) == pytest.approx(0.0, abs=1e-12)
            assert (m0, m1, m2) == tuple(a)
        else:
            assert np.allclose([m0, m1, m2], aset.nearest(a), atol=1e-12)
