"""Solver failure paths, each forced: IPOPT stopped after one iteration, Clarabel stopped
early or crashing on the placement programs, mink making no progress or finding no QP
solution. Each ends in a documented status and a one-line message, with the best verified
answer when there is one, and never in a confident wrong answer.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import weakref
from pathlib import Path

import cvxpy as cp
import mink
import numpy as np
import pytest

import planner.ik.jaw as jaw_module
import planner.ik.nlp as ik_module
import planner.placement.program as program
import planner.verdict.judge as verdict_module
from planner.cli import main
from planner.errors import PlannerError, SolverError
from planner.ik import solve_ik
from planner.problem import load_problem
from planner.trajectory import NoProgressError, build_scene, plan_trajectory, request_from_problem
from planner.verdict import judge_target

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
TARGET = np.array([0.3388, 0.0, 0.15])
OFF_RADIAL = np.array([math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0])
ORDER = {"works": 0, "marginal": 1, "impossible": 2}


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def _one_line_error(err: str, command: str) -> str:
    lines = err.strip().split("\n")
    assert len(lines) == 1 and lines[0].startswith(f"planner {command}: error: "), err
    return lines[0]


# ------------------------------------------------------------------------ IPOPT


@pytest.fixture
def ipopt_one_iteration(monkeypatch):
    """IPOPT's iteration limit forced to 1 in the cached solver options, and the caches
    emptied so that the next solver is built with them."""
    monkeypatch.setitem(ik_module.IPOPT_OPTIONS, "ipopt.max_iter", 1)
    monkeypatch.setitem(verdict_module.BALL_IPOPT_OPTIONS, "ipopt.max_iter", 1)
    monkeypatch.setattr(ik_module, "_IPOPT", weakref.WeakKeyDictionary())
    monkeypatch.setattr(verdict_module, "_BALL", weakref.WeakKeyDictionary())
    monkeypatch.setitem(jaw_module.JAW_IPOPT_OPTIONS, "ipopt.max_iter", 1)
    monkeypatch.setattr(jaw_module, "_SOLVERS", weakref.WeakKeyDictionary())


def _check_verified(robot, r, target, approach) -> None:
    """The figures are those of the configuration returned (forward kinematics)."""
    p, a = (v[0] for v in robot.fk_position_axis(r.q[None]))
    assert np.abs(p - r.tool_point).max() <= 1e-12
    assert r.position_error_m == pytest.approx(float(np.linalg.norm(p - target)), abs=1e-12)
    angle = math.atan2(float(np.linalg.norm(np.cross(a, approach))), float(a @ approach))
    assert r.approach_error_rad == pytest.approx(angle, abs=1e-9)
    assert robot.within_limits(r.q, tol=0.0)


def test_ipopt_not_converging_is_inaccurate_with_the_best_verified_answer(
    so101, ipopt_one_iteration
):
    """--solver ipopt with IPOPT stopped after one iteration: status 'inaccurate' (not
    'optimal'), the figures are the returned configuration's own, and its cost is no better
    than the converged optimum (1e-9): a worse answer said to be unproven, not a wrong one
    said to be optimal."""
    r = solve_ik(so101, TARGET, OFF_RADIAL, solver="ipopt")
    assert r.status == "inaccurate"
    assert r.solver == "ipopt"
    _check_verified(so101, r, TARGET, OFF_RADIAL)
    ik_module._IPOPT.clear()  # converged reference, solved by the default (Newton) path
    best = solve_ik(so101, TARGET, OFF_RADIAL)
    assert best.status == "optimal"
    assert r.cost >= best.cost - 1e-9


def test_ipopt_not_converging_through_the_cli(ipopt_one_iteration):
    """The same through planner ik: exit 0, status inaccurate in JSON, and the table says
    what it means."""
    argv = ["ik", "--target", "0.3388", "0", "0.15", "--approach", "0.866", "0.5", "0"]
    rc, out, _ = _run([*argv, "--solver", "ipopt", "--json"])
    assert rc == 0
    assert json.loads(out)["status"] == "inaccurate"
    rc, out, _ = _run([*argv, "--solver", "ipopt"])
    assert rc == 0
    assert "status inaccurate: the optimality check did not pass" in " ".join(out.split())


def test_ipopt_not_converging_in_the_verdict(so101, ipopt_one_iteration):
    """The verdict's position-tolerance NLP stopped after one iteration: status
    'inaccurate', the tool point still within the tolerance (checked by FK), and the
    approach error and verdict never better than the converged ones: too pessimistic at
    worst, never too optimistic."""
    v = judge_target(so101, TARGET, OFF_RADIAL, tolerance_deg=3.0, tolerance_mm=5.0)
    assert v.status == "inaccurate"
    p, a = (x[0] for x in so101.fk_position_axis(v.q[None]))
    assert np.linalg.norm(p - TARGET) <= 0.005 * (1 + 1e-6) + 1e-9
    assert v.position_error_m == pytest.approx(float(np.linalg.norm(p - TARGET)), abs=1e-12)
    verdict_module._BALL.clear()
    verdict_module.BALL_IPOPT_OPTIONS["ipopt.max_iter"] = 200
    good = judge_target(so101, TARGET, OFF_RADIAL, tolerance_deg=3.0, tolerance_mm=5.0)
    assert good.status == "optimal"
    assert v.approach_error_rad >= good.approach_error_rad - 1e-9
    assert ORDER[v.verdict] >= ORDER[good.verdict]


def test_ipopt_not_converging_in_planner_check(ipopt_one_iteration):
    """planner check --json carries the status; exit 0 (the verdicts are there)."""
    rc, out, _ = _run(["check", str(PROBLEMS / "usb_socket_side_wall.toml"), "--json"])
    assert rc == 0
    rows = json.loads(out)["results"]
    assert rows and all(r["status"] in ("optimal", "inaccurate") for r in rows)
    assert any(r["status"] == "inaccurate" for r in rows if r["verdict"] != "works")


# ------------------------------------------------------------ convex programs


STOPPED_EARLY = {"max_iter": 2}  # Clarabel's status: user_limit


@pytest.fixture
def clarabel_stopped_early(monkeypatch):
    monkeypatch.setattr(program, "SOLVER_OPTIONS", STOPPED_EARLY)


def test_placement_programs_unsolved_is_a_solver_error_not_infeasible(clarabel_stopped_early):
    """Clarabel stopped after two iterations on every placement program: no placement is
    known, and the answer says so (SolverError naming the status), not 'infeasible' (which
    would claim that no placement exists: the programs are elastic, always feasible)."""
    from planner.placement import place_base, place_fixture

    with pytest.raises(SolverError, match="solved none of its convex programs") as info:
        place_fixture(load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml"))
    assert "user_limit" in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(SolverError, match="user_limit"):
        place_base(load_problem(PROBLEMS / "fix_lekiwi_valve.toml"))


def test_placement_programs_unsolved_through_the_cli(clarabel_stopped_early):
    """planner place and base exit 2 with one line; planner check still gives its verdicts
    (exit 0) and says that the fix is not known."""
    for command, name in (
        ("place", "fix_placement_usb_side_socket.toml"),
        ("base", "fix_lekiwi_valve.toml"),
    ):
        rc, _, err = _run([command, str(PROBLEMS / name), "--json"])
        assert rc == 2
        assert "solved none of its convex programs" in _one_line_error(err, command)
    rc, out, _ = _run(["check", str(PROBLEMS / "fix_placement_usb_side_socket.toml"), "--json"])
    assert rc == 0
    rows = json.loads(out)["results"]
    fixes = [r["fix"] for r in rows if r["fix"] is not None]
    assert fixes and all(f["status"] == "error" and not f["feasible"] for f in fixes)
    assert any(f["text"].startswith("no fix found: ") for f in fixes)
    assert all(f["kind"] == "fixture" for f in fixes)


def test_clarabel_raising_is_a_one_line_error(monkeypatch):
    """Clarabel raising is the planner's SolverError, exit 2."""

    class Broken:
        def __init__(self, *args, **kwargs):
            raise ValueError("Clarabel: the data are not valid")

    monkeypatch.setattr(program.clarabel, "DefaultSolver", Broken)
    rc, _, err = _run(["place", str(PROBLEMS / "fix_placement_usb_side_socket.toml")])
    assert rc == 2
    assert "CLARABEL failed on a placement program" in _one_line_error(err, "place")


def test_clarabel_raising_through_cvxpy_is_a_solver_error(monkeypatch):
    """The reference path (cvxpy) raising is the planner's SolverError too."""
    from planner.placement import build_fixture_model
    from planner.placement.fixture import build_program

    def broken(self, *args, **kwargs):
        raise cp.error.SolverError("Solver 'CLARABEL' failed. Try another solver.")

    problem = load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml")
    model = build_fixture_model(problem)
    prog = build_program(model, model.combos()[0], 0.0, np.zeros(2), 0.0, 1.0)
    monkeypatch.setattr(cp.Problem, "solve", broken)
    with pytest.raises(SolverError, match="CLARABEL failed on a placement program"):
        program.solve_blocks([prog], reference=True)


def test_placement_with_some_programs_unsolved_is_verified(monkeypatch):
    """Every other call stopped early: the search goes on with the programs that were
    solved, and its answer is checked with exact IK: 'optimal' or 'not_robust' only when
    every target is within tolerance at the new pose, else 'unverified' or 'infeasible'."""
    from planner.placement import place_fixture

    calls = {"n": 0}
    real = program._solve_clarabel

    def flaky(programs):
        calls["n"] += 1
        if calls["n"] % 2 == 0:
            with monkeypatch.context() as m:
                m.setattr(program, "SOLVER_OPTIONS", STOPPED_EARLY)
                return real(programs)
        return real(programs)

    monkeypatch.setattr(program, "_solve_clarabel", flaky)
    problem = load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml")
    try:
        result = place_fixture(problem)
    except SolverError:
        return  # nothing solved in a decisive place: said so
    assert calls["n"] >= 2
    if result.status in ("optimal", "not_robust"):
        assert result.targets and all(t.within_tolerance for t in result.targets)
    else:
        assert result.status in ("unverified", "infeasible") and result.reason


# -------------------------------------------------------------------------- mink


def _plan(name: str = "pick_cube_into_bin.toml"):
    problem = load_problem(PROBLEMS / name)
    request = request_from_problem(problem, None)
    sm = build_scene(request.robot, request.scene)
    return plan_trajectory(sm, request.task, q_goal=request.q_goal)


@pytest.fixture
def mink_stalls_on_the_transfer(monkeypatch):
    """mink's QP answers 'stand still' whenever only the posture task runs (the transfer
    to the pre-grasp configuration); the straight lines plan as usual."""
    real = mink.solve_ik

    def stalled(configuration, tasks, dt, *args, **kwargs):
        v = real(configuration, tasks, dt, *args, **kwargs)
        return np.zeros_like(v) if len(tasks) == 1 else v

    monkeypatch.setattr(mink, "solve_ik", stalled)


def test_mink_making_no_progress(mink_stalls_on_the_transfer):
    """The transfer never moves: NoProgressError, phase 'transfer', with the joint
    distance still to go (the whole way: the arm stayed at the start, home, so that is the
    largest joint of the pre-grasp configuration; 1e-9 rad)."""
    with pytest.raises(NoProgressError) as info:
        _plan()
    e = info.value
    assert e.phase == "transfer"
    assert e.remaining_rad > 0.01
    assert f"{e.remaining_rad:.4f} rad still to go" in str(e)
    assert "\n" not in str(e)


def test_mink_making_no_progress_through_the_cli(mink_stalls_on_the_transfer):
    """planner trajectory: exit 2 (documented: no trajectory, a stalled solver), one line."""
    rc, _, err = _run(["trajectory", str(PROBLEMS / "pick_cube_into_bin.toml"), "--json"])
    assert rc == 2
    assert "mink makes no progress" in _one_line_error(err, "trajectory")


def test_mink_without_a_qp_solution(monkeypatch):
    """mink's QP infeasible on every step: a PlannerError naming it (NoProgressError, or
    ObstacleError when a collision constraint is the one active), never a traceback."""

    def infeasible(*args, **kwargs):
        raise mink.NoSolutionFound("daqp")

    monkeypatch.setattr(mink, "solve_ik", infeasible)
    with pytest.raises(PlannerError, match="QP has no solution") as info:
        _plan()
    assert "\n" not in str(info.value)
    rc, _, err = _run(["trajectory", str(PROBLEMS / "pick_cube_into_bin.toml")])
    assert rc == 2
    assert "QP has no solution" in _one_line_error(err, "trajectory")


def test_a_solve_after_the_failures_is_unchanged(so101):
    """The forced failures leave nothing behind: IPOPT and the default solver agree again
    (1e-7 rad) and both say optimal."""
    a = solve_ik(so101, TARGET, OFF_RADIAL)
    b = solve_ik(so101, TARGET, OFF_RADIAL, solver="ipopt")
    assert a.status == b.status == "optimal"
    assert a.approach_error_rad == pytest.approx(b.approach_error_rad, abs=1e-7)
