"""The hand-over optimiser: answers re-checked by forward kinematics independent of the
solver (both arms), the working arm's error against its exact IK at the part's pose, the
NLP against a dense grid over the helper's joints, collisions between the arms caught,
and the grasp-error figures."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from placement_helpers import problem_from, toml_data
from utils import read_urdf

from planner.analytic import planar_arm
from planner.approach import best_approach
from planner.handover import (
    ARM_CLEARANCE_M,
    build_cell,
    dense_search,
    handover_seeds,
    handover_setup,
    hold_objective,
    hold_slots,
    plan_handover,
    rank_seeds,
    sphere_centres,
)
from planner.handover.spheres import pair_gaps
from planner.kinematics import joint_frames
from planner.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
FEASIBLE = ("handover_usb_side_socket", "handover_mug_sideways", "handover_peg_tangential_pitched")
POS_TOL_M = 1e-6  # tool point on the target, re-checked [m]
AXIS_TOL_DEG = 1e-3  # approach in its set, re-checked [deg]
EXACT_TOL_DEG = 0.01  # the NLP's error against the working arm's exact IK [deg]


@pytest.fixture(scope="module", params=FEASIBLE)
def solved(request):
    setup = handover_setup(load_problem(PROBLEMS / f"{request.param}.toml"))
    return setup, plan_handover(setup, samples=40, seed=3)


def _site_pose(model, data, name):
    sid = model.site(name).id
    T = np.eye(4)
    T[:3, :3] = data.site_xmat[sid].reshape(3, 3)
    T[:3, 3] = data.site_xpos[sid]
    return T


def test_shipped_files_are_solved_exact(solved):
    setup, plan = solved
    assert plan.status in ("optimal", "not_robust")
    assert plan.feasible
    for t in plan.targets:
        assert t.moved and t.within_tolerance
        assert math.degrees(t.after.approach_error_rad) <= AXIS_TOL_DEG
        assert t.after.position_error_m <= POS_TOL_M
        assert t.arm_clearance_m >= ARM_CLEARANCE_M
        assert t.scene_clearance_m >= 0.0
    assert math.degrees(plan.helper_exact_error_rad) <= EXACT_TOL_DEG
    assert plan.objective > 0.0


def test_answer_rechecked_by_mujoco_forward_kinematics_of_both_arms(solved):
    """Both arms posed in the two-arm MuJoCo model (its own FK, not the planner's): the
    part hangs where the helper's tool site puts it, and the working arm's tool site is on
    each target with its approach in the set."""
    setup, plan = solved
    cell = build_cell(setup)
    grasp = setup.grasps[1] if plan.jaw_reversed else setup.grasps[0]
    for t in plan.targets:
        d = cell.data(t.q, plan.q_helper)
        T_helper_tool = _site_pose(cell.model, d, cell.prefixes[1] + "tool")
        T_part = T_helper_tool @ grasp.T_tool_part
        assert np.abs(T_part - plan.T_world_part).max() <= 1e-9
        resolved = {r.name: r for r in setup.resolve(T_part)}[t.name]
        T_tool = _site_pose(cell.model, d, cell.prefixes[0] + "tool")
        assert np.linalg.norm(T_tool[:3, 3] - resolved.point) <= POS_TOL_M
        assert math.degrees(float(resolved.approach.distance(T_tool[:3, 2]))) <= AXIS_TOL_DEG


def test_answer_rechecked_by_the_reference_urdf(solved, reference_dir):
    """The same with the test suite's own URDF reader and FK (standard library + numpy)
    on the reference SO-101 description, for both arms."""
    setup, plan = solved
    urdf = read_urdf(reference_dir / "so101/so101_new_calib.urdf")
    names = setup.helper.joint_names

    def tool(q):
        frames = urdf.link_frames({n: np.array([v]) for n, v in zip(names, q, strict=True)}, 1)
        return frames["gripper_frame_link"][0]

    grasp = setup.grasps[1] if plan.jaw_reversed else setup.grasps[0]
    T_part = setup.T_world_helper @ tool(plan.q_helper) @ grasp.T_tool_part
    assert np.abs(T_part - plan.T_world_part).max() <= 1e-8
    for t in plan.targets:
        resolved = {r.name: r for r in setup.resolve(T_part)}[t.name]
        T_tool = tool(t.q)
        assert np.linalg.norm(T_tool[:3, 3] - resolved.point) <= POS_TOL_M
        assert math.degrees(float(resolved.approach.distance(T_tool[:3, 2]))) <= AXIS_TOL_DEG


def test_working_arm_error_equals_its_exact_ik_at_the_part_pose(solved):
    setup, plan = solved
    arm = planar_arm(setup.working)
    for t, r in zip(plan.targets, setup.resolve(plan.T_world_part), strict=True):
        ex = best_approach(arm, r.point, r.approach)
        assert ex.reachable
        assert math.degrees(abs(ex.error_rad - t.after.approach_error_rad)) <= EXACT_TOL_DEG
        assert t.exact_error_rad == pytest.approx(ex.error_rad, abs=1e-12)
        assert ex.lower_bound_rad <= t.after.approach_error_rad + 1e-9


def test_nlp_reaches_at_least_the_dense_grid_objective():
    """Dense grids over the helper's five joints, each hold scored with the working arm's
    exact IK and the NLP's own objective. Over the whole joint box (4 per joint, both grasp
    variants, 2,048 holds) no hold even brings the target within 1 deg; on the small case
    of the box 6 deg either side of the NLP's hold (4 per joint, its grasp, 1,024 holds;
    holds within 1 deg, looser than the NLP's exact target) the NLP's answer is at least
    as good as the grid's best, which is some way from the joint limits too. (The grid
    scores the approach axis alone, so the target's jaw line is left out of both here;
    with it the NLP's answer is exact too: test_shipped_files_are_solved_exact.)"""
    data = toml_data("handover_usb_side_socket.toml")
    for t in data["targets"]:
        t["approach"].pop("jaw", None)
    setup = handover_setup(problem_from(data))
    plan = plan_handover(setup, samples=0)
    grasp = setup.grasps[1] if plan.jaw_reversed else setup.grasps[0]
    full = dense_search(setup, 4, max_error_deg=1.0)
    assert full.points == 2 * 4**5
    assert plan.objective >= full.objective - 1e-9
    local = dense_search(
        setup, 4, max_error_deg=1.0, around=plan.q_helper, half_width_deg=6.0, grasps=[grasp]
    )
    assert local.points == 4**5 and local.qualified > 0
    assert local.objective > 0.0
    assert plan.objective >= local.objective - 1e-9
    # the grid's objective is the NLP's objective function at the grid's hold
    again = hold_objective(setup, local.grasp, local.q_helper, local.q_working)
    assert again == pytest.approx(local.objective, abs=1e-12)
    # and the NLP's objective re-evaluated on its own answer
    qw = np.array([t.q for t in plan.targets])
    assert hold_objective(setup, grasp, plan.q_helper, qw) == pytest.approx(
        plan.objective, abs=1e-9
    )


def test_spheres_contain_the_arms_geometry_so_collisions_are_caught():
    """On random configurations of both arms 0.25 m apart, the spheres' smallest gap is
    never larger than MuJoCo's distance between the arms' geoms, so every collision of
    the geoms (a negative distance) is a negative sphere gap too; some draws collide."""
    setup = handover_setup(load_problem(PROBLEMS / "handover_usb_side_socket.toml"))
    cell = build_cell(setup)
    rng = np.random.default_rng(7)
    collided = 0
    for _ in range(150):
        qh = rng.uniform(setup.helper.lower, setup.helper.upper)
        qw = rng.uniform(setup.working.lower, setup.working.upper)
        Sh = sphere_centres(
            setup.helper_spheres, joint_frames(setup.helper.chain, qh[None]), setup.T_world_helper
        )[0]
        Sw = sphere_centres(
            setup.working_spheres, joint_frames(setup.working.chain, qw[None]), np.eye(4)
        )[0]
        gap = float(pair_gaps(setup.helper_spheres, Sh, setup.working_spheres, Sw).min())
        d, _, _ = cell.clearance(qw, qh)
        assert gap <= d + 1e-9
        if d < 0:
            collided += 1
            assert gap < 0
            assert hold_objective(setup, setup.grasps[0], qh, qw[None]) == -math.inf
    assert collided > 0


def test_colliding_arms_are_reported_by_the_cell():
    """The two arms folded into the same space: MuJoCo's distance is negative and names
    the geoms."""
    setup = handover_setup(load_problem(PROBLEMS / "handover_usb_side_socket.toml"))
    cell = build_cell(setup)
    # both arms reaching to the middle between their bases at the same height
    target = np.array([0.15, 0.20, 0.10])
    arm = planar_arm(setup.working)
    from planner.approach import ApproachSet

    qw = best_approach(arm, target, ApproachSet.single([0.0, 0.0, -1.0])).q
    qh = best_approach(
        planar_arm(setup.helper),
        target - setup.T_world_helper[:3, 3],
        ApproachSet.single([0.0, 0.0, -1.0]),
    ).q
    d, gw, gh = cell.clearance(qw, qh)
    assert d < 0
    assert gw.startswith(cell.prefixes[0]) and gh.startswith(cell.prefixes[1])


def test_no_hand_over_says_why():
    plan = plan_handover(load_problem(PROBLEMS / "handover_out_of_reach.toml"), samples=0)
    assert plan.status == "infeasible"
    assert not plan.feasible
    assert plan.reason.startswith("out of the helper's reach")
    assert "mm out of it" in plan.reason
    d = plan.to_dict("x.toml")
    assert d["helper"]["q_deg"] is None and d["part_pose"] is None


GAP_TOL_M = 1e-5  # the planner's reach gap against the independent search [m]


def test_reach_gap_equals_an_independent_search(reference_dir):
    """How far out of reach handover_out_of_reach.toml leaves its target, against a
    search that shares nothing with the planner: the test suite's own URDF reader and FK
    on the reference SO-101 description, the file read with tomllib, SciPy's SLSQP over
    both arms' ten joints (within the URDF's limits) from seeded random starts, both
    grasp variants, the table not counted (the part is well above it at the answer, so
    the planner's figure, which keeps the part above the table, is the same). The
    scan's conservative test puts its nearest hold at 11 mm; the arms leave 2.48 mm."""
    import tomllib
    from scipy.optimize import minimize

    from planner.handover import reach_gap

    path = PROBLEMS / "handover_out_of_reach.toml"
    setup = handover_setup(load_problem(path))
    scans = [handover_seeds(setup, g) for g in setup.grasps]
    assert not any(sc.in_reach for sc in scans)
    starts = [(g, q) for g, sc in zip(setup.grasps, scans, strict=True) for q in sc.nearest_holds]
    gap = reach_gap(setup, starts)
    assert gap is not None

    urdf = read_urdf(reference_dir / "so101/so101_new_calib.urdf")
    names = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"]
    lo = np.array([urdf.joints[n].lower for n in names] * 2)
    hi = np.array([urdf.joints[n].upper for n in names] * 2)

    def tools(Q):
        frames = urdf.link_frames({n: Q[:, i] for i, n in enumerate(names)}, len(Q))
        return frames["gripper_frame_link"]

    data = tomllib.loads(path.read_text())
    base = np.array([data["helper_arm"]["base"]["x"], data["helper_arm"]["base"]["y"], 0.0])
    assert data["helper_arm"]["base"]["yaw_deg"] == 0.0
    held = data["workpieces"]["hub"]["held_by_helper"]
    target = np.array(data["targets"][0]["point"])
    z = np.array(held["approach"], dtype=float)
    rng = np.random.default_rng(0)
    best = math.inf
    for sign in (1.0, -1.0):
        x = sign * np.array(held["jaw"], dtype=float)
        R_part_tool = np.column_stack([x, np.cross(z, x), z])
        local = R_part_tool.T @ (target - np.array(held["point"]))  # in the helper's tool

        def squared(V, local=local):
            Th, Tw = tools(V[:, :5]), tools(V[:, 5:])
            t = Th[:, :3, :3] @ local + Th[:, :3, 3] + base
            return np.sum((Tw[:, :3, 3] - t) ** 2, axis=1)

        def f(v, squared=squared):
            return float(squared(v[None])[0])

        def jac(v, squared=squared, h=1e-7):
            g = squared(np.vstack([v, v + h * np.eye(10)]))
            return (g[1:] - g[0]) / h

        for _ in range(6):
            r = minimize(
                f,
                rng.uniform(lo, hi),
                jac=jac,
                method="SLSQP",
                bounds=list(zip(lo, hi, strict=True)),
                options={"ftol": 1e-16, "maxiter": 300},
            )
            best = min(best, math.sqrt(max(float(r.fun), 0.0)))
    assert abs(gap.distance_m - best) <= GAP_TOL_M
    assert abs(gap.distance_m - 0.00248) <= 5e-5  # the figure the reason prints, 2.5 mm


def test_grasp_error_figures(solved):
    """The linearised worst case bounds what the Monte Carlo run sees open loop (within
    the second-order term of a turn of error_deg: 1 %), and re-aiming never does worse
    than holding the plan, for the approach of a target with the roll free. (With a jaw
    line it can: re-aimed, the tool point is on the moved target and five joints pay for
    it in the axis or the jaw, while open loop it misses by millimetres.)"""
    setup, plan = solved
    r = plan.robustness
    assert r is not None and r.samples == 40
    for lin, p95 in zip(r.linear_position_mm, r.open_loop_position_p95_mm, strict=True):
        assert p95 <= 1.01 * lin + 1e-9
    for a_ol, a_re, s in zip(
        r.open_loop_approach_p95_deg, r.reaimed_approach_p95_deg, setup.part_sets, strict=True
    ):
        assert a_ol <= r.linear_approach_deg * 1.01 + 1e-9
        if s.jaw is None:
            assert a_re <= a_ol + 1e-6
    assert 0.0 <= r.open_loop_success <= r.reaimed_success <= 1.0


def test_json_follows_the_conventions(solved):
    setup, plan = solved
    d = plan.to_dict("f.toml")
    assert set(d["helper"]["q_deg"]) == set(setup.helper.joint_names)
    assert isinstance(d["targets"], list)
    for t in d["targets"]:
        assert set(t["q_deg"]) == set(setup.working.joint_names)
        for key in (
            "approach_error_deg",
            "position_error_mm",
            "lower_bound_deg",
            "residual_before",
            "residual_after",
            "arm_clearance_mm",
        ):
            assert key in t
    assert set(d["part_pose"]) == {"x_m", "y_m", "z_m", "rpy_deg"}
    assert all(k.endswith("_ms") for k in d["solver"] if "ms" in k)

    def keys(o):
        if isinstance(o, dict):
            for k, v in o.items():
                assert "-" not in k
                keys(v)
        elif isinstance(o, list):
            for v in o:
                keys(v)

    keys(d)


def test_rpy_of_the_part_pose_turns_back_into_its_rotation(solved):
    from planner.problem.poses import rpy_matrix

    _, plan = solved
    rpy = plan.part_pose()["rpy_deg"]
    R = rpy_matrix(*(math.radians(a) for a in rpy))
    assert np.abs(R - plan.T_world_part[:3, :3]).max() <= 1e-5


def test_mujoco_cell_has_bimanual_names():
    setup = handover_setup(load_problem(PROBLEMS / "handover_usb_side_socket.toml"))
    cell = build_cell(setup)
    names = {cell.model.joint(i).name for i in range(cell.model.njnt)}
    for n in setup.working.joint_names:
        assert "right_" + n in names and "left_" + n in names
    assert cell.base_distance_m > 0
    assert mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_GEOM, "scene/table") >= 0


@pytest.mark.parametrize("name", FEASIBLE)
def test_starts_ranked_in_one_batch_as_hold_slots_measures_them_one_by_one(name):
    """The batched ranking of the starts against :func:`hold_slots` on each start: the
    same order (arms' or an arm's own spheres overlapping last, then by exact-IK error)."""
    setup = handover_setup(load_problem(PROBLEMS / f"{name}.toml"))
    seeds = [s for g in setup.grasps for s in handover_seeds(setup, g).seeds]

    def key(s):
        _, smallest, _, small_self = hold_slots(setup, s.q_helper, s.q_working)
        return (float(smallest.min()) < 0.0 or small_self < 0.0, float(s.exact_error_rad.sum()))

    ranked = rank_seeds(setup, seeds)
    assert [id(s) for s in ranked] == [id(s) for s in sorted(seeds, key=key)]
    assert len({key(s)[0] for s in seeds}) == 2  # both kinds of start occur


def test_cell_clearances_of_a_batch_equal_one_by_one():
    """:meth:`HandoverCell.clearances` (pairs skipped by their bounding spheres) gives
    exactly :meth:`HandoverCell.clearance` per configuration, near and far ones alike."""
    setup = handover_setup(load_problem(PROBLEMS / "handover_usb_side_socket.toml"))
    cell = build_cell(setup)
    rng = np.random.default_rng(7)  # the draws of the sphere test above, some colliding
    Qh, Qw = [], []
    for _ in range(150):
        Qh.append(rng.uniform(setup.helper.lower, setup.helper.upper))
        Qw.append(rng.uniform(setup.working.lower, setup.working.upper))
    Qh, Qw = np.array(Qh), np.array(Qw)
    got = cell.clearances(Qw, Qh)
    want = np.array([cell.clearance(qw, qh)[0] for qw, qh in zip(Qw, Qh, strict=True)])
    assert np.array_equal(got, want)
    assert (want < 0).any() and (want > 0.05).any()


P95_TOL_DEG = 1e-6  # the Monte Carlo percentiles against the same draws solved here [deg]


def test_grasp_error_honours_the_jaw_line():
    """A target with a required jaw line (the USB stick's jaws close vertically): open loop
    and re-aimed, the Monte Carlo figures count the larger of the approach and jaw errors,
    as the rest of the hand-over does. Re-aimed, against best_jaw_pose with its full
    search (the global weighted solves too) on the same draws; the approach alone, the
    figure before, is several times smaller there."""
    from planner.handover import grasp_robustness, perturbed_grasps
    from planner.ik import best_jaw_pose, jaw_error_rad

    setup = handover_setup(load_problem(PROBLEMS / "handover_usb_side_socket.toml"))
    plan = plan_handover(setup, samples=0)
    grasp = setup.grasps[1] if plan.jaw_reversed else setup.grasps[0]
    (t_plan,) = [t for t in plan.targets if t.moved]
    qw = np.asarray(t_plan.q)[None]
    samples = 8
    rob = grasp_robustness(setup, grasp, plan.q_helper, qw, samples=samples, seed=5)
    T_tool = setup.T_world_helper @ setup.helper.fk(plan.q_helper)
    arm = planar_arm(setup.working)
    reaimed, axis_only, open_loop = [], [], []
    for T in perturbed_grasps(grasp, samples, 5):
        (t,) = [r for r in setup.resolve(T_tool @ T) if r.index == setup.part_targets[0]]
        assert t.approach.jaw is not None
        ex = best_approach(arm, t.point, t.approach)
        jp = best_jaw_pose(setup.working, t.point, t.approach, 0.0, exact=ex, seeds=[qw[0]])
        assert jp is not None and jp.position_error_m <= POS_TOL_M
        reaimed.append(math.degrees(jp.error_rad))
        axis_only.append(math.degrees(ex.error_rad))
        axis = setup.working.fk_position_axis(qw[0])[1]
        e = max(float(t.approach.distance(axis)), jaw_error_rad(setup.working, qw[0], t.approach))
        open_loop.append(math.degrees(e))
    assert abs(rob.reaimed_approach_p95_deg[0] - np.percentile(reaimed, 95)) <= P95_TOL_DEG
    assert abs(rob.open_loop_approach_p95_deg[0] - np.percentile(open_loop, 95)) <= P95_TOL_DEG
    assert np.percentile(reaimed, 95) >= 2.0 * np.percentile(axis_only, 95)
    tol = t_plan.tolerance_deg
    assert rob.reaimed_success == pytest.approx(np.mean(np.array(reaimed) <= tol), abs=1e-12)
