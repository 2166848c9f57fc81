"""The page's pure part: target pose and mode in, displayed state out (no browser, no viser)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from planner.approach import ApproachSet, best_approach
from planner.cli import main
from planner.errors import InputError
from planner.ik import solve_ik
from planner.viz import (
    VERDICT_COLOURS,
    ViewRequest,
    judge_view,
    reach_section,
    request_from_gizmo,
    solve_view,
    view_state,
)
from planner.viz.meshes import (
    box_mesh,
    capsule_mesh,
    cylinder_mesh,
    polygon_mesh,
    robot_geom_meshes,
    sphere_mesh,
)
from planner.viz.state import (
    approach_from_wxyz,
    body_poses,
    plane_pose,
    wxyz_for_axis,
    wxyz_to_matrix,
)

TOL = 1e-9  # the page shows what `planner ik` prints, to this (absolute, deg / mm / m)

CASES = [
    ((0.3388, 0.0, 0.15), (1.0, 0.0, 0.0)),  # radial: works
    ((0.3388, 0.0, 0.15), (0.866, 0.5, 0.0)),  # 30 deg off radial: impossible
    ((0.25, 0.0, 0.05), (0.0, 0.0, -1.0)),  # top-down
    ((0.2, 0.12, 0.1), (0.3, 0.9, -0.2)),
]


def planner_ik_json(capsys, robot: str, target, approach, exact: bool = False) -> dict:
    argv = ["ik", "--robot", robot, "--target", *map(repr, target)]
    argv += ["--approach", *map(repr, approach), "--json"]
    if exact:
        argv.append("--exact-position")
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def assert_figures_match(figures: dict, ref: dict) -> None:
    assert figures["status"] == ref["status"]
    for key in ("position_error_mm", "approach_error_deg"):
        assert figures[key] == pytest.approx(ref[key], abs=TOL), key
    if ref["lower_bound_deg"] is None:
        assert figures["lower_bound_deg"] is None
    else:
        assert figures["lower_bound_deg"] == pytest.approx(ref["lower_bound_deg"], abs=TOL)
    assert list(figures["q_deg"]) == list(ref["q_deg"])
    for name, v in ref["q_deg"].items():
        assert figures["q_deg"][name] == pytest.approx(v, abs=TOL), name


@pytest.mark.parametrize("exact", [False, True], ids=["weighted", "exact"])
@pytest.mark.parametrize("target,approach", CASES)
def test_solve_view_equals_planner_ik(so101, capsys, target, approach, exact):
    ref = planner_ik_json(capsys, "so101", target, approach, exact)
    state = solve_view(so101, ViewRequest(target, approach, exact_position=exact))
    assert_figures_match(state.figures, ref)
    assert state.verdict is None and state.verdict_name == "pending"
    np.testing.assert_allclose(state.T_world_tool[:3, 3], ref["tool_point_m"], atol=TOL)
    np.testing.assert_allclose(state.T_world_tool[:3, 2], ref["tool_axis"], atol=TOL)


def test_view_state_is_solve_then_judge(so101):
    rq = ViewRequest((0.3388, 0.0, 0.15), (1.0, 0.0, 0.0))
    a = view_state(so101, rq)
    b = judge_view(so101, solve_view(so101, rq))
    np.testing.assert_array_equal(a.q, b.q)
    assert a.verdict.verdict == b.verdict.verdict == "works"
    assert a.arrow_colour == VERDICT_COLOURS["works"]


def test_verdict_colours(so101):
    sideways = view_state(so101, ViewRequest((0.3388, 0.0, 0.15), (0.0, 1.0, 0.0)))
    assert sideways.verdict_name == "impossible"
    assert sideways.arrow_colour == VERDICT_COLOURS["impossible"]
    assert math.degrees(sideways.verdict.approach_error_rad) > 10.0


def test_body_poses_carry_the_tool(so101):
    """MuJoCo's body poses (what the page draws) put the tool site where the chain's FK
    puts the tool (1e-9 m, 1e-9)."""
    q = so101.random_configurations(5, seed=3)
    site = so101.model.site(so101.tool_frame)
    body = int(site.bodyid[0])
    T_body_site = np.eye(4)
    T_body_site[:3, :3] = wxyz_to_matrix(site.quat)
    T_body_site[:3, 3] = site.pos
    for qi in q:
        T = body_poses(so101, qi)[body] @ T_body_site
        np.testing.assert_allclose(T, so101.T_world_base @ so101.fk(qi), atol=TOL)


def test_lekiwi_gizmo_is_in_the_world(lekiwi):
    robot = lekiwi.with_base_pose(0.4, -0.2, math.radians(30))
    T = robot.T_world_base
    p_base, a_base = np.array([0.25, 0.05, 0.1]), np.array([1.0, 0.0, 0.0])
    wxyz = wxyz_for_axis(T[:3, :3] @ a_base)
    rq = request_from_gizmo(robot, T[:3, :3] @ p_base + T[:3, 3], wxyz)
    np.testing.assert_allclose(rq.target, p_base, atol=1e-12)
    np.testing.assert_allclose(rq.approach.axis, a_base, atol=1e-12)
    state = solve_view(robot, rq)
    np.testing.assert_allclose(state.T_world_tool, T @ robot.fk(state.q), atol=TOL)


def test_wxyz_for_axis():
    rng = np.random.default_rng(0)
    prev = None
    for _ in range(20):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        q = wxyz_for_axis(a, prev)
        np.testing.assert_allclose(approach_from_wxyz(q), a, atol=1e-12)
        R = wxyz_to_matrix(q)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        if prev is not None:  # the smallest turn: the old x moves only with the axis
            R0 = wxyz_to_matrix(prev)
            turn = math.acos(np.clip((np.trace(R @ R0.T) - 1) / 2, -1, 1))
            assert turn == pytest.approx(math.acos(np.clip(R0[:, 2] @ a, -1, 1)), abs=1e-9)
        prev = q
    same = wxyz_for_axis(approach_from_wxyz(prev), prev)
    np.testing.assert_allclose(same, prev, atol=1e-12)
    with pytest.raises(InputError, match="approach axis"):
        wxyz_for_axis([0, 0, 0])


def test_plane_holds_the_tool_axis(so101):
    # 1e-5: the model's flex axes are parallel, and square to the pan axis, only to the
    # ~1e-6 rad of the URDF's printed numbers
    for q in so101.random_configurations(10, seed=1):
        T = plane_pose(so101, q)
        T_tool = so101.fk(q)
        n, o = T[:3, 1], T[:3, 3]
        assert abs(n @ T_tool[:3, 2]) < 1e-5  # the approach lies in the sheet
        assert abs(n @ (T_tool[:3, 3] - o)) < 1e-9  # the tool point: exactly, by construction
        assert T[2, 2] == pytest.approx(1.0, abs=1e-9)  # upright
        assert (T_tool[:3, 3] - o) @ T[:3, 0] >= 0  # x points out towards the tool


def test_request_validation():
    with pytest.raises(InputError, match="target"):
        ViewRequest((0.1, float("nan"), 0.1), (1, 0, 0))
    with pytest.raises(InputError, match="zero vector"):
        ViewRequest((0.1, 0.0, 0.1), (0, 0, 0))
    with pytest.raises(InputError, match="weights"):
        ViewRequest((0.1, 0.0, 0.1), (1, 0, 0), weights=(0.0, 1.0))
    with pytest.raises(InputError, match="tolerance_deg"):
        ViewRequest((0.1, 0.0, 0.1), (1, 0, 0), tolerance_deg=-1.0)


def test_reach_section_cells_are_planner_ik_exact_position(so101):
    """Every cell is what planner ik --exact-position answers there (and never worse than
    the analysis alone)."""
    aset = ApproachSet.single([1.0, 0.0, 0.0])
    T = plane_pose(so101, np.zeros(5))
    sec = reach_section(so101, aset, T, radii=(0.1, 0.25, 0.6), heights=(0.05, 0.15))
    assert len(sec.points) == 6 and not sec.reachable[4:].any()  # 0.6 m is out of reach
    for p, e in zip(sec.points, sec.error_rad, strict=True):
        r = solve_ik(so101, p, aset, exact_position=True)
        ex = best_approach(so101, p, aset)
        if r.status == "out_of_reach":
            assert e == math.inf
            continue
        assert e == pytest.approx(r.approach_error_rad, abs=TOL)
        assert e <= ex.error_rad + TOL
    deg = np.degrees(sec.error_rad)
    cols = sec.colours(2.0)
    for d, c in zip(deg, cols, strict=True):
        want = (
            "pending"
            if not math.isfinite(d)
            else "works"
            if d <= 2.0
            else "marginal"
            if d <= 10
            else "impossible"
        )
        assert tuple(c) == VERDICT_COLOURS[want]
    assert reach_section(so101, aset, T, cancelled=lambda: True) is None


def _outward(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    return np.einsum("ij,ij->i", n, (a + b + c) / 3)


@pytest.mark.parametrize(
    "mesh",
    [
        box_mesh(np.array([0.1, 0.2, 0.3])),
        capsule_mesh(0.02, 0.05),
        cylinder_mesh(0.03, 0.04),
        sphere_mesh(0.05),
    ],
    ids=["box", "capsule", "cylinder", "sphere"],
)
def test_meshes_face_outwards(mesh):
    v, f = mesh
    area = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    keep = area > 1e-12  # the lathe's pole triangles have zero area
    assert np.all(_outward(v, f)[keep] > 0)


def test_polygon_mesh_of_a_non_convex_outline():
    L = np.array([[0, 0], [0.3, 0], [0.3, 0.1], [0.1, 0.1], [0.1, 0.3], [0, 0.3]])
    v, f = polygon_mesh(L[::-1], 0.0, 0.02)  # clockwise on purpose
    top = f[np.all(v[f][:, :, 2] == 0.02, axis=1)]
    a, b, c = v[top[:, 0]], v[top[:, 1]], v[top[:, 2]]
    cross = np.cross(b - a, c - a)[:, 2]
    assert np.all(cross > 0)  # every top triangle faces up
    assert 0.5 * cross.sum() == pytest.approx(0.05, abs=1e-12)  # the L's area [m^2]


def test_robot_meshes_cover_every_link(so101):
    meshes = robot_geom_meshes(so101)
    assert len(meshes) == so101.model.ngeom
    assert len({m.colour for m in meshes}) >= 6  # base, five links, jaw


def test_displayed_weighted_matches_solve_ik_with_a_set(so101):
    """A problem target's approach set goes through unchanged."""
    aset = ApproachSet.vertical()
    state = solve_view(so101, ViewRequest((0.22, 0.05, 0.04), aset))
    ref = solve_ik(so101, (0.22, 0.05, 0.04), aset)
    np.testing.assert_allclose(state.q, ref.q, atol=TOL)


def test_public_names_exist():
    import planner.viz

    for name in planner.viz.__all__:
        assert getattr(planner.viz, name) is not None, name


def test_missing_viser_is_a_one_line_hint(monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "viser", None)  # `import viser` now raises ImportError
    assert main(["viz", "--port", "0"]) == 2
    assert capsys.readouterr().err == (
        "planner viz: error: planner viz needs viser, which is not installed: "
        "pip install 'fiveaxis-planner[viz]'\n"
    )
