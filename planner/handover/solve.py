"""The hand-over optimiser: :func:`plan_handover`.

1. Starts from the structure (:func:`planner.handover.handover_seeds`): holds where each
   target's approach comes out radial or top-down for the working arm, within its reach,
   mapped through the working arm's exact IK; both variants of the grasp (jaw reversed).
2. The NLP (:func:`planner.handover.build_handover_nlp`) from the best starts in turn
   until one converges: the targets exact, the arms apart, the smallest joint margin and
   the clearance largest.
3. The best converged answer verified on the models: forward kinematics of both arms
   (numpy), the working arm's exact IK at the part's pose (approach error and certified
   bound), the helper's exact IK at the tool pose the hold needs, MuJoCo's distances
   between the arms' geoms and to the scene.
4. The grasp error's effect (:func:`planner.handover.grasp_robustness`).

Where no hold exists the reason says which constraint stands in the way: the helper
cannot bring the targets into the working arm's reach, cannot turn the part so that their
approaches become radial or top-down, or every such hold makes the arms collide.
"""

from __future__ import annotations

import math
import time
from typing import cast

import numpy as np

from planner.analytic import planar_arm
from planner.approach import ApproachSet, ExactApproach, best_approach, best_approaches
from planner.handover.cell import HandoverCell, build_cell
from planner.handover.nlp import (
    CLEARANCE_SCALE_M,
    SELF_CLEARANCE_M,
    clearance_slots,
    margin_objective,
    self_slots_of,
    setup_nlp,
    setup_parameters,
)
from planner.handover.reach import ReachGap, reach_gap
from planner.handover.result import HandoverPlan, HandoverTarget, Residual, SolverFigures
from planner.handover.robustness import grasp_robustness
from planner.handover.seeds import Seed, handover_seeds, map_holds, working_reach
from planner.handover.setup import HandoverSetup, handover_setup
from planner.handover.spheres import pair_gaps, self_gaps, sphere_centres
from planner.kinematics import joint_frames
from planner.problem import Problem
from planner.settings import PlacementStatus

__all__ = [
    "ARM_CLEARANCE_M",
    "DEFAULT_STARTS",
    "hold_slots",
    "plan_handover",
    "rank_seeds",
    "solve_nlp",
]

ARM_CLEARANCE_M = 0.005
"""The smallest distance between the two arms a hold may leave [m] (as the replay asks)."""
DEFAULT_STARTS = 1
"""NLP answers :func:`plan_handover` asks for by default (the starts are tried in turn until
this many converge)."""
_MAX_TRIES = 9  # starts tried at most (three per answer asked for, if more)
_PROBES = 3  # starts tried without the arms' clearance when none converged, for the reason
_POSITION_CHECK_M = 1e-6
_FEASIBLE_G = 1e-6
_IN_REACH_M = 1e-5  # a reach gap this small is the reach NLP's tolerance, not a gap


def _joint_margin(robot, q) -> float:
    q = np.asarray(q, dtype=float)
    return float(np.min(np.minimum(q - robot.lower, robot.upper - q)))


def hold_slots(
    setup: HandoverSetup, q_helper: np.ndarray, q_working: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The NLP's collision slots for a configuration: ``(slots, smallest, self_slots,
    smallest_self)``: per target the closest sphere pairs between the helper at
    ``q_helper`` and the working arm at ``q_working[m]`` (M, N_SLOTS, 19) and the smallest
    gap over all pairs (M,); each arm configuration's closest self pairs (M + 1, N_SELF,
    19), the helper's first, and the smallest self gap over all of them [m]."""
    Fh = joint_frames(setup.helper.chain, np.asarray(q_helper, dtype=float)[None])
    Sh = sphere_centres(setup.helper_spheres, Fh, setup.T_world_helper)[0]
    Fw = joint_frames(setup.working.chain, np.asarray(q_working, dtype=float).reshape(-1, 5))
    Sw = sphere_centres(setup.working_spheres, Fw, np.asarray(setup.working.T_world_base))
    slots, smallest = [], []
    g = self_gaps(setup.helper_spheres, Sh)
    selfs = [self_slots_of(setup.helper_spheres, g)]
    small_self = float(g.min()) if len(g) else np.inf
    for m in range(len(Sw)):
        gaps = pair_gaps(setup.helper_spheres, Sh, setup.working_spheres, Sw[m])
        slots.append(clearance_slots(setup.helper_spheres, setup.working_spheres, gaps))
        smallest.append(float(gaps.min()))
        g = self_gaps(setup.working_spheres, Sw[m])
        selfs.append(self_slots_of(setup.working_spheres, g))
        small_self = min(small_self, float(g.min()) if len(g) else np.inf)
    return np.array(slots), np.array(smallest), np.array(selfs), small_self


def solve_nlp(
    setup: HandoverSetup, seed: Seed, d_min: float = ARM_CLEARANCE_M, rounds: int = 3
) -> tuple[np.ndarray, dict, bool, float]:
    """IPOPT on the hand-over NLP from one start.

    The NLP keeps the N_SLOTS closest sphere pairs per target apart (closest at the
    start); when another pair is closer than d_min at the answer, the slots are renewed
    there and IPOPT runs again from it (at most ``rounds`` times in all).

    Returns:
        (x, stats, feasible, objective): the variables [q_h, q_w..., t_j, t_c], IPOPT's
        statistics (of the last run; ``iter_count`` summed), whether the answer meets
        every constraint (to 1e-6) with every sphere pair apart, and its margin objective
        (:func:`planner.handover.margin_objective`; -inf when not feasible).
    """
    nlp = setup_nlp(setup)
    M = len(setup.part_sets)
    lbx, ubx = nlp.bounds(setup.working, setup.helper)
    x = np.concatenate([seed.q_helper, seed.q_working.reshape(-1), [0.0, 0.0]])
    x = np.clip(x, lbx, ubx)
    _roll_to_jaws(setup, seed, x)
    iters = 0
    stats: dict = {}
    ok = False
    for _ in range(max(1, rounds)):
        slots, _, selfs, _ = hold_slots(setup, x[:5], x[5 : 5 + 5 * M])
        p = setup_parameters(setup, seed.grasp, d_min, slots, selfs)
        j, c, _ = (float(v) for v in nlp.margins(x, p))
        x[-2], x[-1] = min(j, 0.5), min(1.0, max(0.0, c / CLEARANCE_SCALE_M))
        sol = nlp.solver(x0=x, p=p, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        stats = dict(nlp.solver.stats())
        iters += int(stats.get("iter_count", 0))
        x = np.array(sol["x"]).reshape(-1)
        g = np.array(sol["g"]).reshape(-1)
        viol = max(float(np.max(nlp.lbg - g, initial=0.0)), float(np.max(g - nlp.ubg, initial=0.0)))
        ok = bool(stats.get("success", False)) and viol <= _FEASIBLE_G
        _, smallest, _, small_self = hold_slots(setup, x[:5], x[5 : 5 + 5 * M])
        if not ok or (
            float(smallest.min()) >= d_min - _FEASIBLE_G
            and small_self >= SELF_CLEARANCE_M - _FEASIBLE_G
        ):
            break
        ok = False  # a pair outside the slots came too close: renew them here
    stats["iter_count"] = iters
    if not ok:
        return x, stats, False, -math.inf
    slots, _, selfs, _ = hold_slots(setup, x[:5], x[5 : 5 + 5 * M])
    p = setup_parameters(setup, seed.grasp, d_min, slots, selfs)
    j, c, _ = (float(v) for v in nlp.margins(x, p))
    return x, stats, True, margin_objective(j, c)


def _roll_to_jaws(setup: HandoverSetup, seed: Seed, x: np.ndarray) -> None:
    """Where a target on the part requires a jaw line, turn the working arm's roll in the
    start x (in place) to the sample of its range (73) whose jaw line is nearest the one
    required at the seed's hold: the starts come from exact IK with the roll free, and
    IPOPT from a roll half a turn from any jaw-true pose did not converge."""
    if not any(s.jaw is not None for s in setup.part_sets):
        return
    resolved = setup.resolve(setup.T_world_part(seed.q_helper, seed.grasp))
    by_index = {t.index: t for t in resolved}
    robot = setup.working
    rolls = np.linspace(robot.lower[4], robot.upper[4], 73)
    for m, ti in enumerate(setup.part_targets):
        aset = by_index[ti].approach
        if aset.jaw is None:
            continue
        Q = np.repeat(x[None, 5 + 5 * m : 10 + 5 * m], len(rolls), axis=0)
        Q[:, 4] = rolls
        T = robot.fk(Q)
        off = [
            abs(float(T[k, :3, 0] @ np.cross(T[k, :3, 2], aset.jaw_for(aset.nearest(T[k, :3, 2])))))
            for k in range(len(rolls))
        ]
        x[5 + 5 * m + 4] = rolls[int(np.argmin(off))]


def rank_seeds(setup: HandoverSetup, seeds: list[Seed]) -> list[Seed]:
    """The starts in the order they are tried: those whose arms collide (with each other or
    themselves, on the spheres) last, then by the working arm's exact-IK error; the gaps
    of every start in one batch (those :func:`hold_slots` measures one at a time)."""
    if not seeds:
        return []
    hs, ws = setup.helper_spheres, setup.working_spheres
    N, M = len(seeds), len(setup.part_targets)
    Qh = np.array([s.q_helper for s in seeds], dtype=float)
    Qw = np.array([s.q_working for s in seeds], dtype=float).reshape(N * M, 5)
    Sh = sphere_centres(hs, joint_frames(setup.helper.chain, Qh), setup.T_world_helper)
    Sw = sphere_centres(
        ws, joint_frames(setup.working.chain, Qw), np.asarray(setup.working.T_world_base)
    )
    Sw4 = Sw.reshape(N, M, len(ws.link), 3)
    gap = np.linalg.norm(Sh[:, None, :, None, :] - Sw4[:, :, None, :, :], axis=-1)
    gap = gap - hs.radius[:, None] - ws.radius[None, :]
    base_pairs = np.ix_(hs.link < 0, ws.link < 0)
    gap[:, :, base_pairs[0], base_pairs[1]] = np.inf
    collides = gap.reshape(N, -1).min(axis=1) < 0.0

    def self_min(spheres, S):
        if not len(spheres.self_pairs):
            return np.full(len(S), np.inf)
        i, j = spheres.self_pairs[:, 0], spheres.self_pairs[:, 1]
        g = np.linalg.norm(S[:, i] - S[:, j], axis=-1) - spheres.radius[i] - spheres.radius[j]
        return g.min(axis=1)

    collides |= self_min(hs, Sh) < 0.0
    collides |= (self_min(ws, Sw).reshape(N, M) < 0.0).any(axis=1)
    keys = [(bool(c), float(s.exact_error_rad.sum())) for c, s in zip(collides, seeds, strict=True)]
    order = sorted(range(N), key=lambda k: keys[k])
    return [seeds[k] for k in order]


def _before(setup: HandoverSetup):
    """Per target, as :func:`_residuals`, with the helper at its start configuration and
    the figures of ``planner check`` (the best approach with the tool point within the
    position tolerance, :func:`planner.verdict.judge_target`)."""
    from planner.verdict import judge_target

    resolved = setup.resolve(setup.T_world_part(setup.q_start, setup.grasps[0]))
    arm = planar_arm(setup.working)
    exact = best_approaches(
        arm, np.array([t.point for t in resolved]), [t.approach for t in resolved]
    )
    out = []
    for t, ex in zip(resolved, exact, strict=True):
        v = judge_target(
            setup.working, t.point, t.approach, t.tolerance_deg, t.tolerance_mm, exact=ex
        )
        out.append(
            (
                Residual(
                    v.approach_error_rad, v.position_error_m, v.lower_bound_rad, v.jaw_error_rad
                ),
                ex,
                t,
                None,
            )
        )
    return out


def _residuals(setup: HandoverSetup, T_world_part: np.ndarray, qs: dict[int, np.ndarray] | None):
    """Per target: (Residual, exact-IK result, resolved target, q reported)."""
    resolved = setup.resolve(T_world_part)
    arm = planar_arm(setup.working)
    exact = best_approaches(
        arm, np.array([t.point for t in resolved]), [t.approach for t in resolved]
    )
    out = []
    for t, ex in zip(resolved, exact, strict=True):
        q = None
        if qs is not None and t.index in qs:
            q = qs[t.index]
        elif ex.q is not None:
            q = np.asarray(ex.q)
        if t.approach.jaw is not None:  # the jaw line too: the best pose for both
            from planner.ik import best_jaw_pose

            jp = best_jaw_pose(
                setup.working, t.point, t.approach, 0.0, exact=ex, seeds=[] if q is None else [q]
            )
            if jp is not None:
                r = Residual(
                    jp.axis_error_rad,
                    jp.position_error_m,
                    float(ex.lower_bound_rad),
                    jp.jaw_error_rad,
                )
                out.append((r, ex, t, np.asarray(jp.q)))
                continue
            q = None
        if q is not None:
            pos, ax = setup.working.fk_position_axis(q)
            r = Residual(
                float(t.approach.distance(ax)),
                float(np.linalg.norm(pos - t.point)),
                float(ex.lower_bound_rad),
            )
        else:
            r = Residual(math.inf, math.inf, float(ex.lower_bound_rad))
        out.append((r, ex, t, q))
    return out


def plan_handover(
    problem: Problem | HandoverSetup,
    *,
    starts: int = DEFAULT_STARTS,
    d_min: float = ARM_CLEARANCE_M,
    samples: int = 100,
    seed: int = 0,
) -> HandoverPlan:
    """Where the helper should hold the part so that every target on it becomes exact.

    Args:
        problem: a problem file with a helper arm (or its :class:`HandoverSetup`).
        starts: NLP answers wanted: the best holds of the scan (both grasp variants
            together) are tried in order until this many converge (at most nine tries,
            or three per answer asked for if that is more); the best answer is kept.
            One by default (the speed target): on the shipped files further answers
            never raised the objective by more than 1e-6, but on some variants of them
            three answers raise the margins (docs/handover.md says by how much).
        d_min: the smallest distance the arms' covering spheres keep [m].
        samples: Monte Carlo draws of the grasp error.
        seed: their seed.

    Returns:
        The :class:`HandoverPlan`; ``status`` infeasible with the reason when no hold
        exists (not an error).
    """
    t0 = time.perf_counter()
    setup = problem if isinstance(problem, HandoverSetup) else handover_setup(problem)
    cell = build_cell(setup)
    if cell.base_distance_m < 0.0:
        from planner.errors import ProblemFileError

        raise ProblemFileError(
            setup.problem.source,
            "helper_arm.base",
            f"the helper's base overlaps the working arm's base by "
            f"{-1000 * cell.base_distance_m:.0f} mm; put it further away",
        )
    build0 = time.perf_counter()
    setup_nlp(setup)  # built once per pair of arms and kinds of target, then cached
    build_ms = 1000 * (time.perf_counter() - build0)
    t_scan = time.perf_counter()
    scans = [handover_seeds(setup, g) for g in setup.grasps]
    all_seeds = rank_seeds(setup, [s for sc in scans for s in sc.seeds])
    scan_ms = 1000 * (time.perf_counter() - t_scan)
    t_nlp = time.perf_counter()
    statuses, iters = [], []
    best = None
    solved = 0
    for s in all_seeds[: max(_MAX_TRIES, 3 * starts)]:
        x, stats, ok, obj = solve_nlp(setup, s, d_min)
        statuses.append(str(stats.get("return_status", "unknown")))
        iters.append(int(stats.get("iter_count", 0)))
        if ok and (best is None or obj > best[2]):
            best = (s, x, obj)
        solved += ok
        if solved >= starts:
            break
    gap = None
    if not all_seeds:
        # no scanned hold brings every target in reach; between the grid's holds one may
        # still do: the reach NLP finds it, and the hand-over starts there
        nearest = [
            (g, q) for g, sc in zip(setup.grasps, scans, strict=True) for q in sc.nearest_holds
        ]
        gap = reach_gap(setup, nearest)
        if gap is not None and gap.distance_m <= _IN_REACH_M:
            for s in map_holds(setup, gap.grasp, gap.q_helper[None]):  # one start at most
                x, stats, ok, obj = solve_nlp(setup, s, d_min)
                statuses.append(str(stats.get("return_status", "unknown")))
                iters.append(int(stats.get("iter_count", 0)))
                all_seeds.append(s)
                if ok:
                    best = (s, x, obj)
    nlp_ms = 1000 * (time.perf_counter() - t_nlp)
    converged = sum(st in ("Solve_Succeeded", "Solved_To_Acceptable_Level") for st in statuses)
    holds = sum(sc.holds for sc in scans)

    t_before = time.perf_counter()
    before = _before(setup)
    before_ms = 1000 * (time.perf_counter() - t_before)

    def solver_figures(verify_ms: float, rob_ms: float) -> SolverFigures:
        return SolverFigures(
            holds,
            len(statuses),
            converged,
            tuple(statuses),
            tuple(iters),
            build_ms,
            scan_ms,
            nlp_ms,
            verify_ms,
            rob_ms,
            1000 * (time.perf_counter() - t0),
            before_ms,
        )

    t_ver = time.perf_counter()
    reason = ""
    if best is None:
        reason = _why_not(setup, scans, all_seeds, max(_PROBES, starts), d_min, gap)
        targets = tuple(_target_row(setup, cell, r_b, None, None) for r_b in before)
        figures = solver_figures(1000 * (time.perf_counter() - t_ver), 0.0)
        return HandoverPlan(
            PlacementStatus.INFEASIBLE,
            reason,
            setup.workpiece,
            setup.helper_side,
            setup.working_side,
            None,
            setup.q_start,
            False,
            None,
            math.inf,
            -math.inf,
            targets,
            -math.inf,
            None,
            figures,
            setup.helper.joint_names,
            setup.working.joint_names,
        )

    s, x, obj = best
    grasp = s.grasp
    qh = x[:5]
    M = len(setup.part_targets)
    qw = x[5 : 5 + 5 * M].reshape(M, 5)
    T_wp = setup.T_world_part(qh, grasp)
    qs = {ti: qw[m] for m, ti in enumerate(setup.part_targets)}
    after = _residuals(setup, T_wp, qs)
    targets = tuple(
        _target_row(setup, cell, rb, ra, qh) for rb, ra in zip(before, after, strict=True)
    )
    # the helper's exact IK at the tool pose the hold needs
    T_tool = setup.helper.fk(qh)
    hex_ = cast(
        ExactApproach,
        best_approach(setup.helper, T_tool[:3, 3], ApproachSet.single(T_tool[:3, 2])),
    )
    verify_ms = 1000 * (time.perf_counter() - t_ver)
    t_rob = time.perf_counter()
    rob = grasp_robustness(setup, grasp, qh, qw, samples=samples, seed=seed)
    rob_ms = 1000 * (time.perf_counter() - t_rob)

    moved = [t for t in targets if t.moved]
    verified = (
        all(t.within_tolerance for t in moved)
        and all(
            t.after.position_error_m <= max(_POSITION_CHECK_M, 1e-3 * t.tolerance_mm) for t in moved
        )
        and all(t.arm_clearance_m >= d_min - 1e-4 for t in moved)
        and all(t.scene_clearance_m >= -1e-4 for t in moved)
        and hex_.reachable
        and math.degrees(hex_.error_rad) <= 0.01
    )
    if not verified:
        status = PlacementStatus.UNVERIFIED
        reason = _unverified_reason(moved, hex_, d_min)
    elif not rob.robust:
        status = PlacementStatus.NOT_ROBUST
        reason = (
            f"the stated grasp error ({rob.error_mm:g} mm, {rob.error_deg:g} deg) moves the "
            f"targets by up to {max(rob.linear_position_mm):.1f} mm and "
            f"{rob.linear_approach_deg:.1f} deg; re-aimed with exact IK, "
            f"{100 * rob.reaimed_success:.0f} % of {rob.samples} draws stay within tolerance"
        )
    else:
        status = PlacementStatus.OPTIMAL
    figures = solver_figures(verify_ms, rob_ms)
    return HandoverPlan(
        status,
        reason,
        setup.workpiece,
        setup.helper_side,
        setup.working_side,
        qh.copy(),
        setup.q_start,
        grasp.flipped,
        T_wp,
        float(hex_.error_rad),
        _joint_margin(setup.helper, qh),
        targets,
        obj,
        rob,
        figures,
        setup.helper.joint_names,
        setup.working.joint_names,
    )


def _target_row(setup: HandoverSetup, cell: HandoverCell, before, after, qh) -> HandoverTarget:
    rb, _, t, _ = before
    moved = t.index in setup.part_targets
    if after is None:
        r = Residual(math.inf, math.inf, math.inf)
        return HandoverTarget(
            t.name,
            moved,
            None,
            r,
            math.inf,
            rb,
            False,
            t.tolerance_deg,
            t.tolerance_mm,
            -math.inf,
            -math.inf,
            -math.inf,
            ("", ""),
            -math.inf,
        )
    ra, ex, t, q = after
    if q is None:
        return HandoverTarget(
            t.name,
            moved,
            None,
            ra,
            math.inf,
            rb,
            False,
            t.tolerance_deg,
            t.tolerance_mm,
            -math.inf,
            -math.inf,
            -math.inf,
            ("", ""),
            -math.inf,
        )
    ok = (
        math.degrees(ra.error_rad) <= t.tolerance_deg
        and 1000 * ra.position_error_m <= t.tolerance_mm
    )
    reach = working_reach(setup.working).margin(t.point, q)
    clear, gw, gh = cell.clearance(q, qh)
    scene, _ = cell.scene_clearance(q, qh)
    return HandoverTarget(
        t.name,
        moved,
        np.asarray(q),
        ra,
        float(ex.error_rad),
        rb,
        bool(ok),
        t.tolerance_deg,
        t.tolerance_mm,
        _joint_margin(setup.working, q),
        reach,
        clear,
        (gw, gh),
        scene,
    )


def _unverified_reason(moved, hex_, d_min: float) -> str:
    bad = []
    for t in moved:
        if not t.within_tolerance:
            bad.append(
                f"{t.name}: {math.degrees(t.after.approach_error_rad):.2f} deg, "
                f"{1000 * t.after.position_error_m:.2f} mm"
            )
        if t.arm_clearance_m < d_min - 1e-4:
            bad.append(
                f"{t.name}: the arms {1000 * t.arm_clearance_m:.1f} mm apart "
                f"({t.closest_geoms[0]} and {t.closest_geoms[1]})"
            )
        if t.scene_clearance_m < -1e-4:
            bad.append(f"{t.name}: an arm {-1000 * t.scene_clearance_m:.1f} mm into the scene")
    if not hex_.reachable or math.degrees(hex_.error_rad) > 0.01:
        bad.append("the helper's exact IK does not confirm its hold")
    return "the models do not confirm the NLP's answer: " + "; ".join(bad)


def _why_not(
    setup: HandoverSetup, scans, seeds, starts: int, d_min: float, gap: ReachGap | None
) -> str:
    if gap is not None and gap.distance_m > _IN_REACH_M:
        return (
            "out of the helper's reach: no hold of the helper puts every target on the part "
            "inside the working arm's reach; the best hold leaves a target "
            f"{1000 * gap.distance_m:.1f} mm out of it (both arms' joints within their "
            "limits and the part above the table; the approach and the arms' collisions "
            "not counted)"
        )
    if gap is None and not seeds and not any(len(sc.nearest_holds) for sc in scans):
        return (
            "out of the helper's reach: no hold of the helper puts every target on the "
            f"part inside the working arm's reach (no hold of the {sum(sc.holds for sc in scans)} "
            "scanned keeps the helper and the part above the table)"
        )
    if not seeds:
        return (
            "no hold puts every target where the working arm's exact IK reaches it; "
            "the helper cannot bring the part into the working arm's workspace"
        )
    # exact without the arms' clearance? then the arms are what stands in the way
    for s in seeds[: max(1, starts)]:
        x, _, ok, _ = solve_nlp(setup, s, d_min=-1.0)
        if ok:
            M = len(setup.part_targets)
            qh, qw = x[:5], x[5 : 5 + 5 * M].reshape(M, 5)
            cell = build_cell(setup)
            d, gw, gh = min(cell.clearance(q, qh) for q in qw)
            return (
                "the arms collide: the holds that make every target exact bring the arms "
                f"within {max(0.0, 1000 * d):.0f} mm of each other ({gw} and {gh}); the "
                f"hand-over needs {1000 * d_min:.0f} mm"
            )
    err = min(float(s.exact_error_rad.max()) for s in seeds)
    return (
        "the helper cannot turn the part so that every target's approach becomes radial "
        f"or top-down for the working arm within reach: the best hold leaves "
        f"{math.degrees(err):.1f} deg"
    )
