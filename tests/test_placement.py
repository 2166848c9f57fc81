"""Fixture placement, and the acceptance check of every shipped file that allows a fix.

Tolerances: the fix leaves the approach error under 0.5 deg and the tool point within
0.5 mm (exact IK, recomputed here). After turning the scene, the objective and the margins
agree to 1e-7 and 0.01 mm, and the pose to 1.5 mm and 0.25 deg: the optimum is flat along
the poses that keep the target on its radial line (a 1 mm slide costs 1e-5 of merit, the
price of moving it), and the SCP stops when a step promises less than 1e-8. Small input
changes (1-2 mm) move the answer by at most 5 mm and 1 deg.
"""

from __future__ import annotations

import glob
import math

import numpy as np
import pytest
from placement_helpers import (
    PROBLEMS,
    exact_residuals,
    inside,
    polygons_overlap,
    problem_from,
    rotate_polygon,
    rotate_xy,
    toml_data,
    tomllib,
)

import planner.placement.program as program
from planner.placement import build_fixture_model, fix_for, fix_kinds, place_fixture
from planner.placement.convex import convex_pieces
from planner.placement.fixture import build_program, build_programs, fixture_merit
from planner.problem import load_problem, resolve_targets, robot_for
from planner.problem.polygon import polygon_area, validate_polygon

SIDE = "fix_placement_usb_side_socket.toml"
PAN_AXIS = (0.0388353, 0.0)  # SO-101, reference figures


PLACEMENT_KINDS = {"fixture", "turntable", "base"}


def _fixable():
    """The shipped files with a placement fix (a hand-over's exactness is
    tests/test_handover.py's)."""
    out = []
    for f in sorted(glob.glob(str(PROBLEMS / "*.toml"))):
        if set(fix_kinds(load_problem(f))) & PLACEMENT_KINDS:
            out.append(f)
    return out


@pytest.fixture(scope="module")
def side():
    problem = load_problem(PROBLEMS / SIDE)
    robot = robot_for(problem)
    return problem, robot, place_fixture(problem, robot=robot)


def test_the_library_ships_a_fix_of_every_kind():
    files = sorted(glob.glob(str(PROBLEMS / "*.toml")))
    kinds = {k for f in files for k in fix_kinds(load_problem(f))}
    assert kinds == PLACEMENT_KINDS | {"handover"}


@pytest.mark.parametrize("path", _fixable(), ids=lambda p: p.split("/")[-1])
def test_every_shipped_fix_is_exact(path):
    problem = load_problem(path)
    robot = robot_for(problem)
    fix = fix_for(problem, robot)
    assert fix is not None and fix.feasible, fix.result.reason if fix else "no fix"
    r = fix.result
    if fix.kind == "fixture":
        after = resolve_targets(problem, robot, workpiece_poses={r.workpiece: r.pose})
        moved = robot
    elif fix.kind == "turntable":
        tt = problem.scene.turntable
        poses = {
            n: tt.carry(
                problem.workpieces[n].x,
                problem.workpieces[n].y,
                math.radians(problem.workpieces[n].yaw_deg),
                r.angle_deg,
            )
            for n in tt.carries
        }
        after = resolve_targets(problem, robot, workpiece_poses=poses)
        moved = robot
    else:
        moved = robot.with_base_pose(*r.pose)
        after = resolve_targets(problem, moved)
    for (err_deg, pos_mm), t in zip(exact_residuals(moved, after), after, strict=True):
        assert err_deg < 0.5, (t.name, err_deg)
        assert pos_mm < 0.5, (t.name, pos_mm)
    # and the fix was needed: some target was outside its tolerance before
    before = exact_residuals(robot, resolve_targets(problem, robot))
    assert any(
        e > t.tolerance_deg
        for (e, _), t in zip(before, resolve_targets(problem, robot), strict=True)
    )
    assert "approach error" in fix.summary()


def test_fixture_pose_keeps_to_region_and_keep_outs(side):
    problem, _robot, r = side
    assert r.status == "optimal"
    wp = problem.workpieces["hub"]
    x, y, yaw = r.pose
    assert inside((x, y), wp.placement.region)
    c, s = math.cos(yaw), math.sin(yaw)
    foot = [(x + c * fx - s * fy, y + s * fx + c * fy) for fx, fy in wp.footprint]
    for K in wp.placement.keep_outs:
        assert not polygons_overlap(foot, K)
    # the margins the result claims, against the stated placement error (3 mm, 2 deg)
    assert r.margins["keep_out_m"] > 0.003
    assert r.margins["reach_after_error_m"] > 0
    assert r.margins["pan_from_limits_rad"] > math.radians(5)


def test_fixture_target_ends_on_the_radial_line(side):
    problem, robot, r = side
    t = resolve_targets(problem, robot, workpiece_poses={"hub": r.pose})[0]
    radial = t.point[:2] - np.array(PAN_AXIS)
    axis = np.asarray(t.approach.axis)
    # the required approach (horizontal) is along the radial direction, to 1 deg
    cosang = float(radial @ axis[:2]) / (np.linalg.norm(radial) * np.linalg.norm(axis[:2]))
    assert math.degrees(math.acos(min(1.0, cosang))) < 1.0


def _out_of_reach() -> dict:
    """The side-wall socket with its placement region beyond the arm's reach."""
    data = toml_data(SIDE)
    wp = data["workpieces"]["hub"]
    wp["x"], wp["y"] = 0.65, 0.0
    wp["placement"]["region"] = [[0.60, -0.05], [0.70, -0.05], [0.70, 0.05], [0.60, 0.05]]
    wp["placement"]["keep_outs"] = []
    return data


def test_no_feasible_placement_is_reported(side):
    problem = problem_from(_out_of_reach())
    r = place_fixture(problem, robot=side[1])
    assert r.status == "infeasible"
    assert r.pose is None and not r.feasible
    assert r.reason.startswith("no placement exists")
    fix = fix_for(problem, side[1])
    assert fix is not None and not fix.feasible and "no placement" in fix.summary()


def test_a_keep_out_over_the_best_pose_is_avoided(side):
    problem, robot, r0 = side
    data = toml_data(SIDE)
    x, y, _ = r0.pose
    block = [[x - 0.06, y - 0.06], [x + 0.06, y - 0.06], [x + 0.06, y + 0.06], [x - 0.06, y + 0.06]]
    data["workpieces"]["hub"]["placement"]["keep_outs"].append(block)
    problem2 = problem_from(data)
    r = place_fixture(problem2, robot=robot)
    assert r.feasible
    x2, y2, yaw2 = r.pose
    c, s = math.cos(yaw2), math.sin(yaw2)
    foot = [
        (x2 + c * fx - s * fy, y2 + s * fx + c * fy)
        for fx, fy in problem2.workpieces["hub"].footprint
    ]
    for K in problem2.workpieces["hub"].placement.keep_outs:
        assert not polygons_overlap(foot, K)
    assert max(math.degrees(t.approach_error_rad) for t in r.targets) < 0.5


def test_branch_and_bound_finds_a_side_of_a_keep_out(side):
    from planner.placement import fixture as F
    from planner.placement import outer

    _problem, robot, r0 = side
    data = toml_data(SIDE)
    x, y, _ = r0.pose
    block = [[x - 0.03, y - 0.03], [x + 0.03, y - 0.03], [x + 0.03, y + 0.03], [x - 0.03, y + 0.03]]
    data["workpieces"]["hub"]["placement"]["keep_outs"].append(block)
    model = F.build_fixture_model(problem_from(data), robot=robot)
    model._stats = outer.new_stats()
    search = F.FixtureSearch(model, 1.0)
    # the scan leaves keep-outs out: its best candidate at the old yaw overlaps the block
    cands = outer.scan(search)
    root = min(cands, key=lambda c: abs(c.yaw - r0.pose[2]))
    assert search.violated_keep_out(root) is not None
    node = outer.branch_keep_outs(search, root)
    assert model._stats["nodes"] > 0 and node.edges
    assert search.violated_keep_out(node) is None
    assert node.merit <= root.bound + 1e-9  # the relaxation bounds the branch


@pytest.mark.parametrize("angle_deg", [-12.0, 15.0])
def test_turning_the_scene_about_the_pan_axis_turns_the_answer(side, angle_deg):
    _problem, robot, r0 = side
    a = math.radians(angle_deg)
    data = toml_data(SIDE)
    wp = data["workpieces"]["hub"]
    wp["x"], wp["y"] = rotate_xy((wp["x"], wp["y"]), a, PAN_AXIS)
    wp["yaw_deg"] += angle_deg
    pl = wp["placement"]
    pl["region"] = rotate_polygon(pl["region"], a, PAN_AXIS)
    pl["keep_outs"] = [rotate_polygon(K, a, PAN_AXIS) for K in pl["keep_outs"]]
    r = place_fixture(problem_from(data), robot=robot)
    assert r.feasible
    want = rotate_xy(r0.pose[:2], a, PAN_AXIS)
    assert np.hypot(r.pose[0] - want[0], r.pose[1] - want[1]) < 1.5e-3
    assert abs(math.degrees(math.remainder(r.pose[2] - r0.pose[2] - a, 2 * math.pi))) < 0.25
    assert abs(r.objective - r0.objective) < 1e-7
    for key in ("reach_m", "reach_after_error_m"):
        assert abs(r.margins[key] - r0.margins[key]) < 1e-5


@pytest.mark.parametrize(
    "edit",
    ["target_x", "current_pose", "region"],
)
def test_small_input_changes_give_small_answer_changes(side, edit):
    _problem, robot, r0 = side
    data = toml_data(SIDE)
    if edit == "target_x":
        data["targets"][0]["point"][0] += 0.001
    elif edit == "current_pose":
        data["workpieces"]["hub"]["x"] += 0.002
    else:
        data["workpieces"]["hub"]["placement"]["region"][1][0] += 0.002
    r = place_fixture(problem_from(data), robot=robot)
    assert r.feasible
    assert np.hypot(r.pose[0] - r0.pose[0], r.pose[1] - r0.pose[1]) < 5e-3
    assert abs(math.degrees(r.pose[2] - r0.pose[2])) < 1.0


def test_the_optimiser_beats_a_grid_over_the_same_variables(side):
    problem, robot, r = side
    model = build_fixture_model(problem, robot=robot)
    kappa = 1.0 if r.status == "optimal" else 0.0
    region = np.array(problem.workpieces["hub"].placement.region)
    xs = np.linspace(region[:, 0].min(), region[:, 0].max(), 31)
    ys = np.linspace(region[:, 1].min(), region[:, 1].max(), 31)
    yaws = r.current[2] + np.radians(np.arange(-180, 180, 7.5))
    X, Y, T = np.meshgrid(xs, ys, yaws, indexing="ij")
    ev = fixture_merit(model, None, np.column_stack([X.ravel(), Y.ravel()]), T.ravel(), kappa)
    mine = fixture_merit(model, None, np.array([r.pose[:2]]), r.pose[2], kappa)
    assert float(mine["merit"][0]) >= float(ev["merit"].max()) - 1e-9


# A large footprint (212 x 299 mm) among three keep-outs: at the scan's yaws (20 deg apart)
# the footprint overlaps a keep-out wherever the socket is radial and mid-reach; a window of
# a few degrees near -237 deg clears them all. Found by an audit against a dense grid.
_WINDOW = """
robot = "so101"
[workpieces.wp]
x = 0.32
y = -0.03
yaw_deg = -167.1551
footprint = [[-0.106259, -0.149721], [0.106259, -0.149721], [0.106259, 0.149721],
             [-0.106259, 0.149721]]
[workpieces.wp.placement]
region = [[0.15, -0.332123], [0.450527, -0.332123], [0.450527, 0.329707], [0.15, 0.329707]]
keep_outs = [
    [[0.32926, -0.188536], [0.346254, -0.091026], [0.251993, -0.074598], [0.234999, -0.172108]],
    [[0.418226, -0.02622], [0.343566, 0.158643], [0.185034, 0.094617], [0.259694, -0.090246]],
    [[0.416415, -0.267481], [0.49806, -0.256138], [0.478003, -0.111769], [0.396357, -0.123112]],
]
error_mm = 0.0
error_deg = 2.0
[[targets]]
name = "plug_in"
frame = "wp"
point = [-0.033974, 0.169721, 0.102055]
approach = { kind = "axis_free_roll", axis = [0.0, -1.0, 0.0] }
tolerance_deg = 5.0
tolerance_mm = 2.0
[scene.table]
height = 0.0
region = [[-0.35, -0.6], [0.85, -0.6], [0.85, 0.6], [-0.35, 0.6]]
"""
_WINDOW_GRID = 0.105236
"""The best merit of an independent judge over that file: the documented objective on a
6 mm x 3 deg grid of poses (x, y, yaw), refined locally, every pose clear of the keep-outs,
robust to the placement error, and exact by exact IK at the best one. Before the sweep
the planner answered 0.0555 (a pose squeezed between two keep-outs)."""


def test_a_narrow_yaw_window_clear_of_the_keep_outs_is_found(so101):
    """The sweep's seeds: the answer is at least the judge's best grid pose (every grid
    pose is a pose the planner could return: to 1e-6) and above it by no more than the
    refined grid could hide (1 mm of margin: 1e-3)."""
    problem = problem_from(tomllib.loads(_WINDOW), "window.toml")
    r = place_fixture(problem, robot=so101)
    assert r.status == "optimal"
    assert _WINDOW_GRID - 1e-6 <= r.objective <= _WINDOW_GRID + 1e-3
    assert all(t.within_tolerance for t in r.targets)


def test_the_program_is_built_apart_and_its_rows_hold_at_its_solution(side):
    problem, robot, r = side
    model = build_fixture_model(problem, robot=robot)
    combo = model.combos()[0]
    y = model.y_of(np.array(r.pose[:2]), r.pose[2])
    prog = build_program(model, combo, r.pose[2], y, 0.0, 1.0)
    G, h, labels = prog.matrices()
    assert {"region", "reach", "lateral", "pan", "margin"} <= set(labels)
    sol = prog.solve()
    assert sol.status == "optimal"
    assert np.all(G @ sol.x <= h + 1e-6)
    assert abs(sol.x[prog.index["d"]]) < 1e-9  # the yaw is fixed at trust 0


def test_clarabel_direct_solves_as_cvxpy_does(side):
    """The programs handed to Clarabel directly (program.conic_data) give the answer cvxpy
    gives for the same programs (program.to_cvxpy, the reference): block-diagonal pairs
    at several yaws, with and without keep-out rows and cones, to 1e-9."""
    problem, robot, r = side
    model = build_fixture_model(problem, robot=robot)
    combo = model.combos()[0]
    y = model.y_of(np.array(r.pose[:2]), r.pose[2])
    edges = {0: ("K", 0), 1: ("F", 0, 2)}
    progs = [
        build_program(model, combo, r.pose[2] + d, y, 0.1, 1.0, e)
        for d, e in ((0.0, None), (0.4, edges), (-0.3, None), (0.2, edges))
    ]
    for pair in (progs[:2], progs[2:], progs):
        reference = program.solve_blocks(pair, reference=True)
        direct = program.solve_blocks(pair)
        for a, b in zip(direct, reference, strict=True):
            assert a.status == b.status == "optimal"
            assert abs(a.objective - b.objective) < 1e-9
            assert np.allclose(a.x, b.x, atol=1e-9)


def test_programs_built_together_are_the_ones_built_apart(side):
    """build_programs (branch and bound's children, their keep-out rows computed in one
    pass) gives each program build_program gives for its edges, row for row (to the last
    bit or two: the one pass sums in another order)."""
    problem, robot, r = side
    model = build_fixture_model(problem, robot=robot)
    combo = model.combos()[0]
    y = model.y_of(np.array(r.pose[:2]), r.pose[2])
    kids = [{}, {0: ("K", 0)}, {0: ("K", 1), 1: ("F", 0, 2)}, {0: ("F", 0, 1), 1: ("K", 2)}]
    together = build_programs(model, combo, r.pose[2], y, 0.0, 1.0, kids)
    for edges, P in zip(kids, together, strict=True):
        Q = build_program(model, combo, r.pose[2], y, 0.0, 1.0, edges)
        assert P.names == Q.names
        for a, b in zip(P.matrices(), Q.matrices(), strict=True):
            a, b = np.asarray(a), np.asarray(b)
            assert a.shape == b.shape
            if a.dtype.kind == "f":
                assert np.allclose(a, b, rtol=0.0, atol=1e-15)
            else:
                assert np.array_equal(a, b)
        assert np.array_equal(P.c, Q.c)


def test_convex_pieces_of_an_l_shape_cover_it():
    L = validate_polygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])
    pieces = convex_pieces(L)
    assert len(pieces) >= 2
    assert abs(sum(polygon_area(p) for p in pieces) - polygon_area(L)) < 1e-12
    rng = np.random.default_rng(0)
    for p in rng.uniform(0, 2, size=(400, 2)):
        assert (
            inside(p, L) == any(inside(p, P) for P in pieces)
            or min(abs(p[0] - 1), abs(p[1] - 1)) < 1e-9
        )


def test_fix_for_is_none_when_nothing_may_move():
    problem = load_problem(PROBLEMS / "usb_socket_side_wall.toml")
    assert fix_kinds(problem) == []
    assert fix_for(problem) is None


def _tray(targets, x=0.42, y=0.0, yaw_deg=0.0):
    return {
        "robot": "so101",
        "workpieces": {
            "tray": {
                "x": x,
                "y": y,
                "yaw_deg": yaw_deg,
                "footprint": [[-0.04, -0.04], [0.04, -0.04], [0.04, 0.04], [-0.04, 0.04]],
                "placement": {
                    "region": [[0.10, -0.25], [0.46, -0.25], [0.46, 0.25], [0.10, 0.25]],
                    "error_mm": 2.0,
                    "error_deg": 1.0,
                },
            }
        },
        "targets": targets,
    }


def test_top_down_targets_are_brought_into_the_top_down_reach(side):
    robot = side[1]
    targets = [
        {
            "name": "grasp_block",
            "frame": "tray",
            "point": [0.0, 0.0, 0.015],
            "approach": {"kind": "vertical_any_yaw"},
            "tolerance_deg": 3.0,
            "tolerance_mm": 2.0,
        },
        {
            "name": "drop_in_cup",
            "frame": "tray",
            "point": [0.03, 0.02, 0.08],
            "approach": {"kind": "cone", "axis": [0.0, 0.0, -1.0], "half_angle_deg": 15.0},
            "tolerance_deg": 3.0,
            "tolerance_mm": 2.0,
        },
    ]
    problem = problem_from(_tray(targets))
    before = exact_residuals(robot, resolve_targets(problem, robot))
    assert before[0][0] > 3.0  # 0.38 m out: beyond the top-down reach at that height
    r = place_fixture(problem, robot=robot)
    assert r.feasible and r.status == "optimal", r.reason
    after = resolve_targets(problem, robot, workpiece_poses={"tray": r.pose})
    for err, pos in exact_residuals(robot, after):
        assert err < 0.5 and pos < 0.5
    assert inside(r.pose[:2], problem.workpieces["tray"].placement.region)


def _button_and_slot(slot_axis_y: float) -> dict:
    """The tray with a button pressed from above at its origin and a slot 40 mm to its
    side pushed along y (its sign given)."""
    targets = [
        {
            "name": "press_button",
            "frame": "tray",
            "point": [0.0, 0.0, 0.03],
            "approach": {"kind": "vertical_any_yaw"},
            "tolerance_deg": 3.0,
            "tolerance_mm": 2.0,
        },
        {
            "name": "push_slot",
            "frame": "tray",
            "point": [0.0, 0.04, 0.06],
            "approach": {"kind": "axis_free_roll", "axis": [0.0, slot_axis_y, 0.0]},
            "tolerance_deg": 3.0,
            "tolerance_mm": 2.0,
        },
    ]
    return _tray(targets, x=0.30, y=0.05, yaw_deg=0.0)


@pytest.mark.parametrize("slot_axis_y, feasible", [(1.0, True), (-1.0, False)])
def test_a_radial_and_a_top_down_target_on_one_workpiece(side, slot_axis_y, feasible):
    """A button pressed from above at the tray's origin and a slot 40 mm to its side,
    pushed along +-y. Along +y the pan axis sits beyond the button, which then lies
    between it and the slot (both reachable); along -y the button lies 40 mm beyond the
    slot, out of the top-down reach whenever the slot is in its radial interval."""
    robot = side[1]
    problem = problem_from(_button_and_slot(slot_axis_y))
    r = place_fixture(problem, robot=robot)
    if not feasible:
        assert r.status == "infeasible"
        assert "press_button" in r.reason or "push_slot" in r.reason
        return
    assert r.feasible, r.reason
    after = resolve_targets(problem, robot, workpiece_poses={"tray": r.pose})
    for err, pos in exact_residuals(robot, after):
        assert err < 0.5 and pos < 0.5


def _scan_variants():
    """The side-wall socket as shipped, with its region out of reach, with a yaw range,
    and the tray with a radial and a top-down target."""
    ranged = toml_data(SIDE)
    ranged["workpieces"]["hub"]["placement"]["yaw_range_deg"] = [-40.0, 50.0]
    return [toml_data(SIDE), _out_of_reach(), ranged, _button_and_slot(1.0)]


@pytest.mark.parametrize("index", range(4), ids=["side", "far", "yaw_range", "tray"])
def test_the_scan_bounds_hold_and_pruning_keeps_the_seeds(side, monkeypatch, index):
    """Every pose at a scan yaw has an exact merit at most the yaw's bound (20,000 random
    origins over the region's box and 0.3 m round it, per yaw, robust and nominal, to
    1e-12), and the scan that stops at the bounds hands the SCP the seeds that solving
    every scan program gives (same choice and yaw, merit to 1e-5: the pairs solved
    together differ, by up to 2.6e-6 on the third seed of the tray)."""
    from planner.placement import fixture as F
    from planner.placement import outer

    model = build_fixture_model(problem_from(_scan_variants()[index]), robot=side[1])
    rng = np.random.default_rng(index)
    lo, hi = model.region.min(axis=0) - 0.3, model.region.max(axis=0) + 0.3
    origins = rng.uniform(lo, hi, size=(20_000, 2))
    for kappa in (0.0, 1.0):
        search = F.FixtureSearch(model, kappa)
        thetas = search.scan_thetas()
        for combo in model.combos():
            ub = search.scan_bounds(combo, thetas)
            for th, bound in zip(thetas, ub, strict=True):
                merit = fixture_merit(model, combo, origins, th, kappa)["merit"]
                assert merit.max() <= bound + 1e-12
        model._stats = outer.new_stats()
        search = F.FixtureSearch(model, kappa)
        pruned = outer.distinct_seeds(outer.scan(search))
        with monkeypatch.context() as m:
            m.setattr(search, "scan_bounds", lambda combo, th: np.full(len(th), np.inf))
            every = outer.distinct_seeds(outer.scan(search))
        assert [(c.combo, c.yaw) for c in pruned] == [(c.combo, c.yaw) for c in every]
        assert np.allclose([c.merit for c in pruned], [c.merit for c in every], atol=1e-5)


def test_public_names_exist():
    import planner.placement as pl

    for name in pl.__all__:
        assert hasattr(pl, name), name


def test_best_combos_is_the_widest_of_the_full_product_and_bounded():
    """best_combos equals sorting the full product of choices by their narrowest width
    (ties in product order) and keeping MAX_COMBOS, on random small cases with ties; and
    with 40 targets of 4 options (4**40 choices) it answers without the product."""
    import itertools

    from planner.placement.outer import MAX_COMBOS, best_combos

    rng = np.random.default_rng(0)
    for _ in range(200):
        n_t = int(rng.integers(1, 5))
        widths = [
            list(rng.choice([0.01, 0.02, 0.05], size=int(rng.integers(1, 5)))) for _ in range(n_t)
        ]
        pieces = int(rng.integers(1, 4))
        full = [
            (r, o)
            for r in range(pieces)
            for o in itertools.product(*[range(len(w)) for w in widths])
        ]
        if len(full) > MAX_COMBOS:

            def width(c, widths=widths):
                return min(widths[i][j] for i, j in enumerate(c[1]))

            full = sorted(full, key=width, reverse=True)[:MAX_COMBOS]
        assert best_combos(widths, pieces) == full
    big = best_combos([[0.01, 0.02, 0.02, 0.03]] * 40, 3)
    assert len(big) == MAX_COMBOS and big[0] == (0, (3,) * 40)


@pytest.mark.parametrize("side_m", [0.010, 0.014])
def test_two_targets_side_by_side_get_the_wider_lateral_band(side_m):
    """Two sockets 10-14 mm apart side by side: the options, which hold across the middle
    60 % of the lateral range the roll allows, found no pose ('short by 0.3 mm') where an
    independent grid found hundreds of exact ones. The second search over a wider band
    finds one, and exact IK confirms every target there."""
    data = toml_data("fix_placement_usb_side_socket.toml")
    del data["targets"][0]["approach"]["jaw"]  # the roll free: the pose can be exact
    second = dict(data["targets"][0])
    second["name"] = "second"
    second["point"] = [side_m, 0.083, 0.06]
    data["targets"].append(second)
    result = place_fixture(problem_from(data))
    assert result.status == "optimal", result.reason
    assert len(result.targets) == 2
    assert all(t.within_tolerance for t in result.targets)
    for t in result.targets:
        assert math.degrees(t.approach_error_rad) == pytest.approx(0.0, abs=0.01)
