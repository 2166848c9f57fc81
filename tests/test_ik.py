"""Weighted IK: the issue's acceptance figures, the global optimum against a brute-force
reference, IPOPT against the default solver, and bad input.

The reference (``tests/brute_force.py``) is the common practice written for the test:
scipy L-BFGS-B from 120 uniform random starts inside the joint limits on the same cost
``w_p |p - p*|^2 + w_a |a - a*|^2``, with its own product-of-exponentials FK read from
MuJoCo and an analytic gradient. Every planner cost compared here is recomputed with that
FK from the planner's joint angles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from brute_force import poe_arm, reach_multistart, weighted_multistart

from planner import InputError, PlannerError, UnknownRobot, load_robot
from planner.approach import ApproachSet, best_approach
from planner.cli import main
from planner.ik import solve_ik
from planner.maps import DEFAULT_OFFSETS_DEG, azimuth_sweep

TARGET = np.array([0.3388, 0.0, 0.15])  # reference README: 0.30 m out from the pan axis
WEIGHTS = (1000.0, 1.0)
STARTS = 120  # brute-force starts per problem
MM_TOL = 0.02  # [mm] acceptance tolerance on position error
DEG_TOL = 0.1  # [deg] acceptance tolerance on approach error
COST_TOL = 1e-9  # planner cost never above the reference's by more than this
SOLVER_TOL = 1e-9  # IPOPT vs the default solver, cost
LIMIT_TOL = 1e-9  # [rad]
N_RANDOM = 200  # random targets and axes against the reference
CHUNKS = 8  # ... in this many tests, so that pytest -n 2 shares them out


def _axis_at_offset(robot, offset_deg: float) -> np.ndarray:
    """The horizontal axis offset_deg counter-clockwise (from above) from radial at TARGET,
    with the pan axis from MuJoCo (independent of planner.maps.sweep)."""
    c = poe_arm(robot).r[0]
    d = np.array([TARGET[0] - c[0], TARGET[1] - c[1], 0.0])
    base = math.atan2(d[1], d[0]) + math.radians(offset_deg)
    return np.array([math.cos(base), math.sin(base), 0.0])


def _cost(poe, q, p_star, a_star, weights=WEIGHTS) -> float:
    p, a = poe.position_axis(q)
    return float(weights[0] * np.sum((p - p_star) ** 2) + weights[1] * np.sum((a - a_star) ** 2))


def _errors(poe, q, p_star, a_star) -> tuple[float, float]:
    """(position error [mm], approach error [deg]) of q, independent FK."""
    p, a = poe.position_axis(q)
    angle = math.atan2(float(np.linalg.norm(np.cross(a, a_star))), float(a @ a_star))
    return 1000.0 * float(np.linalg.norm(p - p_star)), math.degrees(angle)


@pytest.fixture(scope="module")
def sweep(so101):
    return azimuth_sweep(so101, TARGET, DEFAULT_OFFSETS_DEG, WEIGHTS)


@pytest.fixture(scope="module")
def sweep_reference(so101):
    """Brute-force optimum per sweep row: offset -> (cost, q)."""
    poe = poe_arm(so101)
    return {
        o: weighted_multistart(poe, TARGET, _axis_at_offset(so101, o), WEIGHTS, STARTS, seed=60)
        for o in DEFAULT_OFFSETS_DEG
    }


# ----------------------------------------------------------------------- acceptance


def test_sweep_acceptance_figures(sweep):
    """Reference README: 0.00 mm / 0.0 deg at offset 0, 1.57 mm / 28.2 deg at offset 30."""
    rows = {row.offset_deg: row.result for row in sweep}
    assert [row.offset_deg for row in sweep] == list(DEFAULT_OFFSETS_DEG)
    assert rows[0.0].position_error_mm == pytest.approx(0.00, abs=MM_TOL)
    assert rows[0.0].approach_error_deg == pytest.approx(0.0, abs=DEG_TOL)
    assert rows[30.0].position_error_mm == pytest.approx(1.57, abs=MM_TOL)
    assert rows[30.0].approach_error_deg == pytest.approx(28.2, abs=DEG_TOL)
    for r in rows.values():
        assert r.status == "optimal" and r.reachable


def test_sweep_axes_are_the_offsets_from_radial(so101, sweep):
    for row in sweep:
        assert np.allclose(row.axis, _axis_at_offset(so101, row.offset_deg), atol=1e-12)


def test_sweep_rows_are_the_global_optimum(so101, sweep, sweep_reference):
    """Every offset's errors within 0.02 mm / 0.1 deg of the brute force's, and the cost
    never above it by more than 1e-9."""
    poe = poe_arm(so101)
    for row in sweep:
        ref_cost, ref_q = sweep_reference[row.offset_deg]
        r = row.result
        assert so101.within_limits(r.q, LIMIT_TOL)
        cost = _cost(poe, r.q, TARGET, row.axis)
        assert cost == pytest.approx(r.cost, abs=1e-12)
        assert cost <= ref_cost + COST_TOL, (row.offset_deg, cost - ref_cost)
        mm, deg = _errors(poe, r.q, TARGET, row.axis)
        ref_mm, ref_deg = _errors(poe, ref_q, TARGET, row.axis)
        assert mm == pytest.approx(r.position_error_mm, abs=1e-9)
        assert deg == pytest.approx(r.approach_error_deg, abs=1e-6)
        assert abs(mm - ref_mm) <= MM_TOL, row.offset_deg
        assert abs(deg - ref_deg) <= DEG_TOL, row.offset_deg


def test_sweep_weighted_never_worse_than_exact_position(sweep):
    """The exact-position answer is a candidate of the weighted problem (cost
    w_a |a - a*|^2 = 2 w_a (1 - cos error)), so the weighted cost is at most that, and its
    approach error at most the exact-position error (to 1e-10 rad: at a zero-error
    optimum the Newton solve stops at a scaled gradient of 1e-9, a cost of ~1e-21, which
    leaves approach errors of a few 1e-11 rad either way)."""
    for row in sweep:
        r = row.result
        exact_cost = WEIGHTS[1] * 2.0 * (1.0 - math.cos(r.exact_error_rad))
        assert r.cost <= exact_cost + 1e-12
        assert r.approach_error_rad <= r.exact_error_rad + 1e-10
        assert r.lower_bound_rad <= r.exact_error_rad + 1e-12


def _random_problems(robot, n: int, seed: int):
    """n (target, axis) pairs: tool points of random configurations, every second one
    pushed out from the pan axis by 0-20 % (near the edge of the workspace and beyond);
    axes uniform on the sphere."""
    poe = poe_arm(robot)
    rng = np.random.default_rng(seed)
    c, w = poe.r[0], poe.w[0]
    out = []
    for k, q in enumerate(robot.random_configurations(n, seed=seed + 1)):
        p = poe.position_axis(q)[0]
        if k % 2:
            d = p - c
            radial = d - (d @ w) * w
            p = p + radial * rng.uniform(0.0, 0.2)
        a = rng.normal(size=3)
        out.append((p, a / np.linalg.norm(a)))
    return out


# Reachable so101 problems whose weighted optimum lies in another basin than the
# exact-position branches (pan at a limit, the tool point far off): the planner's q and
# cost before its seeds spanned the joint box, then the reference's, for the record.
KNOWN_MISSES = [
    # p* [m], a* (normalised in the test); planner 1.3423 at [36.5, -46.3, -73.8, 66.5,
    # 111.6] deg, reference 1.1757 at [-110.0, 6.2, -73.8, -71.0, -75.3] deg
    ([0.01383, -0.00907, 0.46337], [0.62453, -0.7674, -0.14512]),
    # planner 3.6353 at [-57.0, 19.1, 96.8, 47.6, -61.7] deg, reference 2.0379 at
    # [110.0, -3.3, 24.6, 95.0, 87.5] deg
    ([-0.03302, -0.09056, 0.05071], [0.88092, 0.46391, -0.09363]),
    # Five more, from 1,300 further random problems (generated like _random_problems):
    # the optimum far from what the arm can do, most joints at a limit. The planner's cost
    # before its box spread took the box corners, roll re-solves and table picks, then
    # the reference's: 0.5431 / 0.4473 (reference at pan, shoulder_lift and wrist_flex
    # limits), 1.0533 / 1.0507 (wrist_flex), 1.7928 / 1.7907 (wrist_roll at the other
    # end of its range), 2.1828 / 1.8878 (pan and all three flex joints), 2.6138 / 2.3414.
    (
        [0.0903670435662706, 0.1280710397140907, 0.28935316411766754],
        [-0.4284263120609017, -0.14493113617916423, 0.8918777163376778],
    ),
    (
        [-0.041186987178358614, -0.042760095898704165, 0.4062229576200136],
        [0.167737126687037, -0.961440160103952, 0.2179382363654074],
    ),
    (
        [0.319770509675246, 0.06148504580660341, -0.0313819714217366],
        [0.12962456976795242, 0.026021641502209196, 0.9912216427651304],
    ),
    (
        [0.12004571656876148, -0.20388620403994956, 0.21537145178845496],
        [-0.466230318260737, 0.5914374641423166, 0.6578989408286033],
    ),
    (
        [-0.012897094091511824, 0.17925581551813388, 0.2447977420250084],
        [-0.04307023768703158, -0.9405085223827061, 0.33702918857434494],
    ),
]


def test_known_misses_are_found(so101):
    """The problems above: the planner's cost within 1e-9 of the reference's."""
    poe = poe_arm(so101)
    worse = []
    for p, a in KNOWN_MISSES:
        p, a = np.array(p), np.array(a) / np.linalg.norm(a)
        r = solve_ik(so101, p, a, WEIGHTS)
        ref, _ = weighted_multistart(poe, p, a, WEIGHTS, STARTS, seed=0)
        if _cost(poe, r.q, p, a) > ref + COST_TOL:
            worse.append((p.tolist(), _cost(poe, r.q, p, a) - ref))
    assert not worse, worse


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_random_targets_never_worse_than_brute_force(so101, chunk):
    """200 random targets and axes (inside and near the workspace), in 8 chunks: the
    planner's cost is never above the 120-start L-BFGS-B reference's by more than 1e-9."""
    poe = poe_arm(so101)
    problems = _random_problems(so101, N_RANDOM, seed=70)
    per = N_RANDOM // CHUNKS
    worse = []
    for k in range(chunk * per, (chunk + 1) * per):
        p, a = problems[k]
        r = solve_ik(so101, p, a, WEIGHTS)
        assert so101.within_limits(r.q, LIMIT_TOL)
        cost = _cost(poe, r.q, p, a)
        ref, _ = weighted_multistart(poe, p, a, WEIGHTS, STARTS, seed=1000 + k)
        if cost > ref + COST_TOL:
            worse.append((k, cost - ref))
    assert not worse, worse


# ------------------------------------------------------------------ the two solvers


def test_ipopt_and_default_solver_agree(so101, sweep):
    """Same cost to 1e-9 on the sweep rows and on reachable random problems."""
    for row in sweep:
        r = solve_ik(so101, TARGET, row.axis, WEIGHTS, solver="ipopt")
        assert r.solver == "ipopt"
        assert so101.within_limits(r.q, LIMIT_TOL)
        assert abs(r.cost - row.result.cost) <= SOLVER_TOL, row.offset_deg
    poe = poe_arm(so101)
    rng = np.random.default_rng(80)
    for q in so101.random_configurations(10, seed=81):
        p = poe.position_axis(q)[0]
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        default = solve_ik(so101, p, a, WEIGHTS)
        ipopt = solve_ik(so101, p, a, WEIGHTS, solver="ipopt")
        assert so101.within_limits(ipopt.q, LIMIT_TOL)
        assert abs(_cost(poe, default.q, p, a) - _cost(poe, ipopt.q, p, a)) <= SOLVER_TOL


def test_exact_position_mode(so101):
    """--exact-position: the tool point on the target (1e-9 m), the approach error the best
    exact-position error."""
    poe = poe_arm(so101)
    for offset in (0.0, 30.0):
        axis = _axis_at_offset(so101, offset)
        r = solve_ik(so101, TARGET, axis, exact_position=True)
        ex = best_approach(so101, TARGET, ApproachSet.single(axis))
        p, _ = poe.position_axis(r.q)
        assert np.linalg.norm(p - TARGET) <= 1e-9
        # the analysis' answer, or a verified better one (the weighted optimum on target)
        assert r.approach_error_rad <= ex.error_rad + 1e-12
        assert r.approach_error_rad == pytest.approx(ex.error_rad, abs=1e-6)
        assert r.lower_bound_rad <= min(ex.lower_bound_rad, r.approach_error_rad) + 1e-12


# -------------------------------------------------------------------- bad input

FAR = np.array([1.0, 0.0, 0.1])  # 0.96 m from the pan axis; the SO-101 reaches 0.44 m


@pytest.mark.parametrize(
    "kwargs",
    [
        {"target": [0.3, 0.0, math.nan]},
        {"target": [math.inf, 0.0, 0.1]},
        {"target": [0.3, 0.0]},
        {"approach": [0.0, 0.0, 0.0]},
        {"approach": [math.nan, 1.0, 0.0]},
        {"approach": [1.0, 0.0, math.inf]},
        {"weights": (0.0, 1.0)},
        {"weights": (1000.0, 0.0)},
        {"weights": (-1.0, 1.0)},
        {"weights": (1000.0, -1.0)},
        {"weights": (math.nan, 1.0)},
        {"weights": (1000.0,)},
        {"solver": "nope"},
    ],
    ids=lambda kw: "-".join(f"{k}={v}" for k, v in kw.items()),
)
def test_bad_input_raises_planner_error(so101, kwargs):
    args = {"target": TARGET, "approach": [1.0, 0.0, 0.0], "weights": WEIGHTS, "solver": "auto"}
    args.update(kwargs)
    with pytest.raises(InputError) as info:
        solve_ik(so101, args["target"], args["approach"], args["weights"], solver=args["solver"])
    assert isinstance(info.value, PlannerError)
    assert "\n" not in str(info.value) and str(info.value)


def test_bad_approach_sets_raise():
    for make in (
        lambda: ApproachSet.single([0.0, 0.0, 0.0]),
        lambda: ApproachSet.single([math.nan, 0.0, 1.0]),
        lambda: ApproachSet.symmetric_about([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        lambda: ApproachSet.within_cone([1.0, 0.0, 0.0], -5.0),
        lambda: ApproachSet.within_cone([1.0, 0.0, 0.0], math.nan),
    ):
        with pytest.raises(PlannerError):
            make()


def test_unknown_robot():
    with pytest.raises(UnknownRobot) as info:
        load_robot("so102")
    assert isinstance(info.value, PlannerError)
    assert "so101" in str(info.value)  # lists the valid names


def test_target_beyond_reach_is_a_result_with_the_distance(so101):
    """Not a crash: status out_of_reach, with the distance to the closest reachable point
    (against L-BFGS-B on |p - p*| from 60 starts: 1e-6 m)."""
    ref, _ = reach_multistart(poe_arm(so101), FAR, starts=60, seed=90)
    for exact in (False, True):
        r = solve_ik(so101, FAR, [1.0, 0.0, 0.0], WEIGHTS, exact_position=exact)
        assert r.status == "out_of_reach"
        assert not r.reachable
        assert math.isinf(r.lower_bound_rad)
        assert r.distance_to_reach_m == pytest.approx(ref, abs=1e-6)
        assert r.position_error_m >= r.distance_to_reach_m - 1e-9
        assert so101.within_limits(r.q, LIMIT_TOL)


def test_distance_to_reach_behind_the_arm(so101):
    """Behind the arm the closest reachable point needs another pan and reaching over the
    top (53.6 mm away here); searched from one pan only it came out as 335 mm. Against
    L-BFGS-B on |p - p*| from 60 starts, 1e-6 m."""
    p = np.array([-0.3731, 0.1298, 0.1568])
    ref, _ = reach_multistart(poe_arm(so101), p, starts=60, seed=91)
    r = solve_ik(so101, p, [-0.538, 0.745, 0.394], WEIGHTS)
    assert r.status == "out_of_reach"
    assert r.distance_to_reach_m == pytest.approx(ref, abs=1e-6)


def _run(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize(
    "argv",
    [
        ["ik", "--approach", "0", "0", "0"],
        ["ik", "--approach", "nan", "1", "0"],
        ["ik", "--target", "nan", "0", "0.1"],
        ["ik", "--target", "inf", "0", "0.1"],
        ["ik", "--weights", "0", "1"],
        ["ik", "--weights", "1000", "-1"],
        ["ik", "--weights", "nan", "1"],
        ["ik", "--robot", "so102"],
        ["ik", "--target", "0.3", "zero", "0.1"],
        ["sweep", "--weights", "-1", "1"],
        ["sweep", "--target", "0.3", "nan", "0.1"],
        ["sweep", "--offsets", "nan"],
        ["sweep", "--robot", "so102"],
    ],
    ids=lambda a: " ".join(a),
)
def test_cli_bad_input_exit_2_one_line(capsys, argv):
    defaults = {
        "ik": ["--target", "0.3388", "0", "0.15", "--approach", "1", "0", "0"],
        "sweep": ["--target", "0.3388", "0", "0.15"],
    }[argv[0]]
    full = [argv[0]] + defaults + argv[1:]  # argparse takes the last value of a repeat
    try:
        code = main(full)
    except SystemExit as exc:  # argparse's own errors exit through SystemExit
        code = exc.code
    out = capsys.readouterr()
    assert code == 2, out
    assert out.out == ""
    lines = out.err.strip().splitlines()
    assert len(lines) == 1, out.err
    assert "error" in lines[0]


def test_cli_out_of_reach_exits_0_with_the_status(capsys):
    import json

    code, out, err = _run(
        capsys, ["ik", "--target", *map(str, FAR), "--approach", "1", "0", "0", "--json"]
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["status"] == "out_of_reach"
    assert d["reachable"] is False
    assert d["distance_to_reach_mm"] > 400.0
    code, out, err = _run(
        capsys, ["sweep", "--target", *map(str, FAR), "--offsets", "0", "30", "--json"]
    )
    assert code == 0, err
    assert {row["status"] for row in json.loads(out)["rows"]} == {"out_of_reach"}
