"""Monte Carlo figures from bracketed draws (planner.handover.brackets): the success rate
and percentiles equal those of every draw solved, on synthetic brackets where many draws
straddle the tolerance and on the re-aimed jaw-line draws of the shipped hand-over files
(the brackets the grasp-error run uses: the exact analysis' bound below, batched Newton
poses above, best_jaw_pose as the solve)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from planner.analytic import planar_arm
from planner.approach import best_approaches
from planner.errors import InputError
from planner.handover import (
    bracketed_figures,
    handover_setup,
    perturbed_grasps,
    plan_handover,
)
from planner.ik import best_jaw_pose, jaw_error_upper_bounds
from planner.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
QUANTILE_TOL_DEG = 1e-6  # a percentile against every draw solved [deg]
BRACKET_TOL_RAD = 1e-9  # a solved value inside its bracket, to rounding [rad]
QS = (0.0, 5.0, 50.0, 90.0, 95.0, 100.0)


def _percentile(v: np.ndarray, q: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        p = np.percentile(v, q, axis=0)
    return np.where(np.isnan(p), np.inf, p)


def _lookup(values: np.ndarray, calls: list):
    def solve(k: int, m: int) -> float:
        calls.append((k, m))
        return float(values[k, m])

    return solve


def test_synthetic_draws_straddling_the_tolerance():
    """400 draws of two columns, brackets up to 2 wide about values spread over 1 to 3
    with the tolerance at 2 (about 40 % of the brackets straddle it), some values out of
    reach (inf) and some known: the figures equal those of the values, and only brackets
    that straddle the tolerance or overlap a percentile's interval are solved."""
    rng = np.random.default_rng(7)
    S, M, tol = 400, 2, 2.0
    v = rng.uniform(1.0, 3.0, (S, M))
    v[rng.random((S, M)) < 0.01] = math.inf
    lo = np.where(np.isinf(v), v, v - rng.uniform(0.0, 1.0, (S, M)))
    hi = np.where(np.isinf(v), v, v + rng.uniform(0.0, 1.0, (S, M)))
    known = rng.random((S, M)) < 0.1
    lo[known] = hi[known] = v[known]
    straddle = (lo <= tol) & (tol < hi)
    assert straddle.mean() >= 0.3
    for q in QS:
        calls: list = []
        got = bracketed_figures(lo, hi, tol, _lookup(v, calls), q)
        assert got.success == pytest.approx(np.mean((v <= tol).all(axis=1)), abs=0.0)
        np.testing.assert_allclose(got.percentile, _percentile(v, q), rtol=0, atol=1e-12)
        assert len(calls) == len(set(calls)) == got.solved.sum()
        assert got.solved.sum() < 0.6 * S * M
        # every solve was needed: it straddled the tolerance, or overlapped its column's
        # interval from the lower bounds' to the upper bounds' order statistic about the
        # percentile's (ranks floor(h) - 1 to floor(h) + 1, h = (S - 1) q / 100)
        r = math.floor((S - 1) * q / 100.0)
        a = np.sort(lo, axis=0)[max(r - 1, 0)]
        b = np.sort(hi, axis=0)[min(r + 1, S - 1)]
        for k, m in calls:
            assert straddle[k, m] or (hi[k, m] >= a[m] and lo[k, m] <= b[m])


def test_known_values_need_no_solve_and_inf_percentiles_give_no_warning():
    """Brackets closed from the start (lower = upper) are never solved; a percentile that
    falls among infinite values (re-aims out of reach) is inf, without numpy's
    RuntimeWarning for inf - inf."""
    v = np.array([[1.0, 2.0], [np.inf, 3.0], [np.inf, 4.0], [2.0, 5.0]])

    def never(k, m):
        raise AssertionError("solved a known value")

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = bracketed_figures(v, v, [2.0, 5.0], never, 95.0)
    assert got.percentile[0] == np.inf
    assert got.percentile[1] == pytest.approx(np.percentile(v[:, 1], 95), abs=1e-12)
    assert got.success == pytest.approx(0.5, abs=1e-15)
    assert not got.solved.any()


def test_bad_brackets_are_refused():
    with pytest.raises(InputError, match="lower <= upper"):
        bracketed_figures([[2.0]], [[1.0]], 1.0, lambda k, m: 1.5)
    with pytest.raises(InputError, match="percentile"):
        bracketed_figures([[1.0]], [[2.0]], 1.0, lambda k, m: 1.5, q=101.0)


@pytest.fixture(
    scope="module", params=[("handover_usb_side_socket", 40), ("handover_mug_sideways", 24)]
)
def jaw_draws(request):
    """The re-aimed jaw-line draws of a shipped file as the grasp-error run makes them,
    with the brackets it uses and every draw solved by best_jaw_pose [rad]."""
    name, samples = request.param
    setup = handover_setup(load_problem(PROBLEMS / f"{name}.toml"))
    plan = plan_handover(setup, samples=0)
    grasp = setup.grasps[1] if plan.jaw_reversed else setup.grasps[0]
    (t_plan,) = [t for t in plan.targets if t.moved]
    qw = np.asarray(t_plan.q)
    T_tool = setup.T_world_helper @ setup.helper.fk(plan.q_helper)
    targets = []
    for T in perturbed_grasps(grasp, samples, 0):
        (t,) = [r for r in setup.resolve(T_tool @ T) if r.index == setup.part_targets[0]]
        assert t.approach.jaw is not None
        targets.append(t)
    P = np.array([t.point for t in targets])
    sets = [t.approach for t in targets]
    exact = best_approaches(planar_arm(setup.working), P, sets, seeds=True)
    assert all(e.reachable for e in exact)
    lower = np.array([e.lower_bound_rad for e in exact])
    upper = jaw_error_upper_bounds(setup.working, P, sets, [[qw, *e.seeds] for e in exact])
    full = []
    for p, s, e in zip(P, sets, exact, strict=True):
        jp = best_jaw_pose(setup.working, p, s, 0.0, exact=e, seeds=[qw], search=False)
        full.append(jp.error_rad)
    return lower, upper, np.array(full), t_plan.tolerance_deg


def test_shipped_jaw_draws_lie_in_their_brackets(jaw_draws):
    lower, upper, full, _ = jaw_draws
    assert (lower <= full + BRACKET_TOL_RAD).all()
    assert (full <= upper + BRACKET_TOL_RAD).all()
    assert np.median(upper / full) <= 1.05  # the upper bounds are tight: few draws solved


def test_shipped_jaw_draws_figures_equal_every_draw_solved(jaw_draws):
    """At the file's tolerance and at the median error (half the draws then straddle it
    or come near), for several percentiles."""
    lower, upper, full, tol_deg = jaw_draws
    L, U, V = (np.degrees(x)[:, None] for x in (lower, upper, full))
    for tol in (tol_deg, float(np.median(V))):
        for q in QS:
            calls: list = []
            got = bracketed_figures(L, U, tol, _lookup(V, calls), q)
            assert got.success == pytest.approx(np.mean(V[:, 0] <= tol), abs=0.0)
            assert abs(got.percentile[0] - np.percentile(V, q)) <= QUANTILE_TOL_DEG
            assert len(calls) < len(V)
