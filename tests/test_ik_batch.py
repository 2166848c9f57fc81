"""solve_ik_batch: row i is solve_ik on target i (random targets and axes, approach sets,
exact-position mode), never worse than an independent brute force, and bad input.

solve_ik is the batch on one target, so the rows must agree with it to rounding; the
per-target comparisons below hold that, and the brute force (``tests/brute_force.py``:
120-start L-BFGS-B on the weighted cost with its own FK) holds the optimum itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from brute_force import poe_arm, weighted_multistart

from planner import IKBatch, InputError, solve_ik_batch
from planner.approach import ApproachSet
from planner.ik import solve_ik

WEIGHTS = (1000.0, 1.0)
COST_REL = 1e-9  # batch row against solve_ik, relative cost
COST_TOL = 1e-9  # planner cost never above the brute force's by more than this


def _problems(robot, n: int, seed: int):
    """n targets: tool points of random configurations, every second one pushed out of
    reach by up to 20 % of its radius; axes uniform on the sphere."""
    rng = np.random.default_rng(seed)
    P = robot.fk_position_axis(robot.random_configurations(n, seed=seed + 1))[0]
    P[1::2, :2] *= 1.0 + rng.uniform(0.0, 0.2, (len(P[1::2]), 1))
    A = rng.normal(size=(n, 3))
    return P, A / np.linalg.norm(A, axis=1)[:, None]


def _same(b: IKBatch, i: int, r, exact: bool) -> None:
    """Row i of the batch is the single solve r."""
    assert b.status[i] == r.status and b.solver[i] == r.solver
    assert bool(b.reachable[i]) == r.reachable
    if exact:
        assert b.approach_error_rad[i] == pytest.approx(r.approach_error_rad, abs=1e-12)
    else:
        assert abs(b.cost[i] - r.cost) <= COST_REL * max(r.cost, 1e-12)
    for name in ("lower_bound_rad", "exact_error_rad", "azimuth_error_rad"):
        x, y = getattr(b, name)[i], getattr(r, name)
        assert (math.isinf(x) and math.isinf(y)) or x == pytest.approx(y, abs=1e-12), name
    assert b.position_error_m[i] == pytest.approx(r.position_error_m, abs=1e-12)
    assert b.distance_to_reach_m[i] == pytest.approx(r.distance_to_reach_m, abs=1e-12)
    assert b.result(i).active_limits == r.active_limits


@pytest.mark.parametrize("exact", [False, True])
def test_rows_are_solve_ik(so101, exact):
    """60 random targets, half out of reach, each with its own axis: every row is
    solve_ik's answer for that target."""
    P, A = _problems(so101, 60, seed=11)
    b = solve_ik_batch(so101, P, A, WEIGHTS, exact_position=exact)
    assert len(b) == 60 and b.q.shape == (60, 5)
    assert not b.reachable.all() and b.reachable.any()
    for i in range(len(P)):
        _same(b, i, solve_ik(so101, P[i], A[i], WEIGHTS, exact_position=exact), exact)


def test_one_axis_or_one_set_for_every_target(so101):
    """One axis (3,) for all, the same as an ApproachSet, the same as that axis per row."""
    P, _ = _problems(so101, 12, seed=12)
    a = np.array([0.3, -0.2, -0.9])
    one = solve_ik_batch(so101, P, a)
    aset = solve_ik_batch(so101, P, ApproachSet.single(a))
    rows = solve_ik_batch(so101, P, np.tile(a, (len(P), 1)))
    for other in (aset, rows):
        assert np.allclose(one.cost, other.cost, rtol=COST_REL, atol=0)
        assert np.array_equal(one.status, other.status)


def test_approach_sets_per_target(so101):
    """Cones and free-roll sets (the slower per-target path, mixed with single axes in one
    batch): each row is solve_ik's answer for its set."""
    P, A = _problems(so101, 9, seed=13)
    sets = [
        ApproachSet.within_cone(A[i], 15.0)
        if i % 3 == 0
        else (ApproachSet.free_roll(A[i]) if i % 3 == 1 else ApproachSet.single(A[i]))
        for i in range(len(P))
    ]
    b = solve_ik_batch(so101, P, sets, WEIGHTS)
    for i in range(len(P)):
        _same(b, i, solve_ik(so101, P[i], sets[i], WEIGHTS), exact=False)


def test_without_the_reach_distance(so101):
    """reach_distance=False: the same answers, the distance of targets out of reach NaN."""
    P, A = _problems(so101, 10, seed=14)
    full = solve_ik_batch(so101, P, A)
    fast = solve_ik_batch(so101, P, A, reach_distance=False)
    assert np.array_equal(full.cost, fast.cost)
    assert np.all(np.isnan(fast.distance_to_reach_m[~fast.reachable]))
    assert np.all(fast.distance_to_reach_m[fast.reachable] == 0.0)
    assert np.all(full.distance_to_reach_m[~full.reachable] > 0.0)


def test_concatenate_and_empty(so101):
    P, A = _problems(so101, 6, seed=15)
    whole = solve_ik_batch(so101, P, A)
    parts = IKBatch.concatenate(
        [solve_ik_batch(so101, P[:2], A[:2]), solve_ik_batch(so101, P[2:], A[2:])]
    )
    assert np.array_equal(whole.cost, parts.cost) and np.array_equal(whole.q, parts.q)
    empty = solve_ik_batch(so101, np.zeros((0, 3)), [0.0, 0.0, -1.0])
    assert len(empty) == 0 and empty.q.shape == (0, 5)


@pytest.mark.slow
def test_never_worse_than_brute_force(so101):
    """16 random targets (half out of reach) in one batch: no row's cost (recomputed with
    the brute force's FK) is above 120-start L-BFGS-B's by more than 1e-9."""
    poe = poe_arm(so101)
    P, A = _problems(so101, 16, seed=16)
    b = solve_ik_batch(so101, P, A, WEIGHTS)
    worse = []
    for i in range(len(P)):
        p, a = poe.position_axis(b.q[i])
        mine = WEIGHTS[0] * float(np.sum((p - P[i]) ** 2)) + float(np.sum((a - A[i]) ** 2))
        ref, _ = weighted_multistart(poe, P[i], A[i], WEIGHTS, starts=120, seed=3000 + i)
        if mine > ref + COST_TOL:
            worse.append((i, mine - ref))
    assert not worse, worse


@pytest.mark.parametrize(
    "targets,approach,match",
    [
        ([0.2, 0.0, 0.1], [1.0, 0.0, 0.0], "shape"),
        ([[0.2, 0.0]], [1.0, 0.0, 0.0], "shape"),
        ([[0.2, math.nan, 0.1]], [1.0, 0.0, 0.0], "finite"),
        ([[2e6, 0.0, 0.1]], [1.0, 0.0, 0.0], "too large"),
        ([["a", 0, 0]], [1.0, 0.0, 0.0], "numbers"),
        ([[0.2, 0.0, 0.1]], [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "shape"),
        ([[0.2, 0.0, 0.1]], [0.0, 0.0, 0.0], "zero"),
        ([[0.2, 0.0, 0.1], [0.2, 0.1, 0.1]], [ApproachSet.vertical()], "approach sets"),
    ],
)
def test_bad_input_raises(so101, targets, approach, match):
    with pytest.raises(InputError, match=match):
        solve_ik_batch(so101, targets, approach)


def test_bad_options_raise(so101):
    P = [[0.2, 0.0, 0.1]]
    with pytest.raises(InputError, match="solver"):
        solve_ik_batch(so101, P, [1, 0, 0], solver="fast")
    with pytest.raises(InputError, match="weights"):
        solve_ik_batch(so101, P, [1, 0, 0], weights=(1.0, -1.0))
    with pytest.raises(InputError, match="exact-position answers"):
        solve_ik_batch(so101, P, [1, 0, 0], exact=[])


def test_exact_position_answers_are_planner_ik_exact_position(so101):
    """The exact-position answers every caller uses (placement checks, diagnosis) are
    solve_ik's in exact-position mode, and never worse than the analysis alone."""
    from planner.approach import best_approach
    from planner.ik import exact_position_answers

    rng = np.random.default_rng(11)
    q = rng.uniform(so101.lower, so101.upper, size=(12, 5))
    P = so101.fk_position_axis(q)[0] + rng.normal(0.0, 0.01, (12, 3))
    axes = rng.normal(size=(12, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    sets = [ApproachSet.single(a) for a in axes]
    answers = exact_position_answers(so101, P, sets)
    for p, s, ex in zip(P, sets, answers, strict=True):
        r = solve_ik(so101, p, s, exact_position=True)
        raw = best_approach(so101, p, s)
        assert ex.reachable == (r.status != "out_of_reach")
        if not ex.reachable:
            continue
        assert ex.error_rad == pytest.approx(r.approach_error_rad, abs=1e-9)
        assert ex.lower_bound_rad == pytest.approx(r.lower_bound_rad, abs=1e-9)
        assert ex.error_rad <= raw.error_rad + 1e-12
        tp, ta = so101.fk_position_axis(ex.q)
        assert np.linalg.norm(tp - p) < 1e-8
        assert s.distance(ta) == pytest.approx(ex.error_rad, abs=1e-9)


def test_exact_mode_search_only_out_of_reach_loses_nothing(so101):
    """Exact-position mode runs the weighted search only where the analysis finds the
    target out of reach. On 300 random reachable targets with random axes, and on map-like
    targets along the arm plane (radial, pitched and down), the weighted mode's fully
    corrected exact-position answer (every candidate of the whole search checked) is
    never better than exact mode's by more than 1e-7 deg, and reaches the same targets."""
    rng = np.random.default_rng(23)
    P = so101.fk_position_axis(so101.random_configurations(300, seed=24))[0]
    A = rng.normal(size=(300, 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    r = np.linspace(0.02, 0.40, 12)
    z = np.linspace(-0.08, 0.28, 10)
    R, Z = np.meshgrid(r, z)
    Pm = np.stack([R.ravel(), np.zeros(R.size), Z.ravel()], axis=1)
    cases = [(P, A)]
    for pitch in (0.0, 45.0, 90.0):
        p = math.radians(pitch)
        cases.append((Pm, np.array([math.cos(p), 0.0, -math.sin(p)])))
    for PP, AA in cases:
        ex = solve_ik_batch(so101, PP, AA, WEIGHTS, exact_position=True, reach_distance=False)
        w = solve_ik_batch(so101, PP, AA, WEIGHTS, reach_distance=False)
        assert np.array_equal(ex.reachable, w.reachable)
        m = ex.reachable
        gain = np.degrees(ex.exact_error_rad[m] - w.exact_error_rad[m])
        assert gain.max(initial=0.0) <= 1e-7
        assert np.all(ex.lower_bound_rad[m] <= ex.approach_error_rad[m] + 1e-12)


def test_a_batch_is_solved_in_passes_with_the_same_answers(so101, monkeypatch):
    """Past _BATCH_CHUNK targets the batch runs in passes (a stop signal waits for one
    pass, not for the whole batch); the rows are those of one pass."""
    import planner.ik.solve as solve_mod

    P = so101.fk_position_axis(so101.random_configurations(20, seed=8))[0]
    rng = np.random.default_rng(8)
    A = rng.normal(size=(20, 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    whole = solve_ik_batch(so101, P, A)
    monkeypatch.setattr(solve_mod, "_BATCH_CHUNK", 7)
    passes = solve_ik_batch(so101, P, A)
    for field in ("q", "cost", "approach_error_rad", "lower_bound_rad", "position_error_m"):
        np.testing.assert_array_equal(getattr(passes, field), getattr(whole, field))
    assert list(passes.status) == list(whole.status)


def test_batch_inputs_that_cannot_be_right(so101, monkeypatch):
    import planner.ik.solve as solve_mod
    from planner.model import UnitsWarning

    with pytest.raises(InputError, match="robot must be a Robot, got the str 'so101'"):
        solve_ik_batch("so101", np.zeros((1, 3)), [1.0, 0.0, 0.0])
    with pytest.raises(InputError, match="robot must be a Robot"):
        solve_ik("so101", [0.2, 0.0, 0.1], [1.0, 0.0, 0.0])
    monkeypatch.setattr(solve_mod, "MAX_BATCH_TARGETS", 10)
    with pytest.raises(InputError, match="11 targets in one call; at most 10"):
        solve_ik_batch(so101, np.zeros((11, 3)), [1.0, 0.0, 0.0])
    # millimetres: said (the CLI refuses them; the library answers, out of reach)
    with pytest.warns(UnitsWarning, match="1 of 2 targets are more than 5 m .* millimetres"):
        b = solve_ik_batch(so101, [[250.0, 0.0, 100.0], [0.25, 0.0, 0.1]], [1.0, 0.0, 0.0])
    assert list(b.status[:1]) == ["out_of_reach"]


def test_truth_values_are_not_numbers(so101):
    """[True, False, True] was taken as the point (1, 0, 1) m, and exact_position="no" as
    True (a non-empty string)."""
    with pytest.raises(InputError, match="target must be numbers, got truth values"):
        solve_ik(so101, [True, False, True], [1.0, 0.0, 0.0])
    with pytest.raises(InputError, match="targets must be numbers, got truth values"):
        solve_ik_batch(so101, np.ones((2, 3), dtype=bool), [1.0, 0.0, 0.0])
    with pytest.raises(InputError, match="exact_position must be True or False, got 'no'"):
        solve_ik(so101, [0.25, 0.0, 0.1], [1.0, 0.0, 0.0], exact_position="no")
    r = solve_ik(so101, [0.25, 0.0, 0.1], [1.0, 0.0, 0.0], exact_position=np.bool_(True))
    assert r.position_error_m == pytest.approx(0.0, abs=1e-9)
