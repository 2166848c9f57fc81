"""The outer loop every pose placement shares: scan, bound, branch, sweep, SCP, polish.

A placement decides a planar pose (a point and a yaw) of the thing it moves: the
workpiece (:mod:`planner.placement.fixture`) or the LeKiwi base
(:mod:`planner.placement.base`). For a fixed yaw and fixed discrete choices (the region
piece, one option per target, a separating edge per keep-out) its problem is one convex
program in the point; the yaw enters through one rotation, linearised with a trust
region. Both solvers hand this module a :class:`PlacementSearch` (how to build and judge
their programs) and it runs the same search on it:

1. **scan**: fixed-yaw programs over a grid of yaws and every discrete choice, keep-outs
   left out (a relaxation), solved in the order of an upper bound on their merit until
   no program left can change the seeds (:func:`scan_in_bound_order`);
2. **seeds**: the best scan candidates that differ in their choices or by 20 deg of yaw
   (:func:`distinct_seeds`), and the best of every region piece they leave out
   (:func:`piece_seeds`);
3. **branch**: best-first branch and bound over the separating edge of each keep-out a
   seed overlaps, at its fixed yaw (:func:`branch_keep_outs`), and from the scan
   candidates of highest bound above the seeds' best merit (:func:`promising`: the least
   overlap at the scan says little of what branching makes of a pose);
4. **sweep**: every point the scan found, turned through a fine grid of yaws and judged
   by the exact merit (:func:`sweep`): the scan's yaws can step over a window of a few
   degrees where a large footprint clears the keep-outs. The best distinct of these
   (:data:`N_MORE`) and every promising one join the seeds, and so does branch and bound
   from the best swept poses that overlap a keep-out (:func:`swept_overlapping`);
5. **SCP**: sequential convex programming in the yaw from the seeds in lock step, the
   trust region grown on good agreement and cut on a worse merit or a program below its
   start (:func:`scp`), the candidates near the best going on longest;
6. **polish**: a last program at each fixed yaw, which has no linearisation left;
7. **re-choice**: at the best pose, the discrete choice of best exact merit there; where
   it is another, branch and bound and the SCP again from it (:func:`rechosen`).

Every program's exact merit is recomputed by the caller's own function, so a step is
accepted on the real objective, never on the model of it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from planner.errors import InputError
from planner.placement.program import Program, Solution, solve_blocks

__all__ = [
    "Candidate",
    "PlacementSearch",
    "search",
    "rechosen",
    "wrapped_yaws",
    "scan",
    "scan_in_bound_order",
    "distinct_seeds",
    "piece_seeds",
    "sweep",
    "swept_overlapping",
    "promising",
    "N_SWEPT",
    "N_PROMISING",
    "N_MORE",
    "branch_keep_outs",
    "scp",
    "solve_counted",
    "merit_row",
    "new_stats",
    "best_combos",
    "N_SEEDS",
    "SCAN_BATCH",
    "SCP_ITERATIONS",
    "SCP_TOL",
    "MAX_NODES",
    "MAX_COMBOS",
    "MAX_PLACED_TARGETS",
    "check_target_count",
    "FEAS_TOL",
]

N_SEEDS = 2
"""Scan candidates (distinct choices, or 20 deg apart) taken on to the SCP. (A third found
one more optimum of an audit of 260 random problems against a dense grid, a region piece
whose basin was the scan's third best, and took the 500-keep-out fixture file over its
100 ms.)"""
N_PROMISING = 2
"""Scan candidates beyond the seeds that branch and bound may try (their bound above the
seeds' best merit)."""
N_MORE = 2
"""Seeds beyond the scan's N_SEEDS the SCP runs: the best distinct of branch and bound's
from :func:`promising` and of :func:`sweep`'s."""
PROMISING_NODES = 12
"""Programs branch and bound may solve for each of them."""
N_SWEPT = 2
"""Poses the sweep offers (distinct from each other and better than the scan's seeds
near them)."""
SWEEP_STEP_RAD = math.radians(2.5)
"""[rad] The sweep's yaw step."""
SWEEP_EXACT = 96
"""Swept poses the sweep judges with the keep-outs at most."""
SWEEP_BATCH = 32
"""Swept poses judged with the keep-outs per merit evaluation."""
SCAN_BATCH = 2
"""Scan programs per solve (the shape the SCP's pairs compile)."""
SCP_ITERATIONS = 64
"""SCP steps at most (16 stopped five of 260 audited problems while they still gained, up
to 0.0002 below the grid's best; switching keep-out edges takes steps)."""
SCP_ALL_ITERATIONS = 16
"""SCP steps every candidate may take; past them only those within :data:`SCP_BEHIND` of
the best merit go on (a seed far below creeps on at a small trust region)."""
SCP_BEHIND = 1e-3
"""[merit] How far below the best a candidate may be to go on past
:data:`SCP_ALL_ITERATIONS`."""
SCP_TOL = 1e-8
"""[merit] An SCP step must promise at least this much to be taken."""
PROMISE_NOISE = 1e-6
"""[merit] A step that promised less than this and lost merit stops the candidate: the
promise is within the conic solver's accuracy, and smaller steps promise less."""
TRUST_START_RAD = math.radians(20.0)
TRUST_MAX_RAD = math.radians(45.0)
TRUST_MIN_RAD = 1e-4
POLISH_MIN_STEP_RAD = 1e-5
"""A last step smaller than this (with the keep-out edges unchanged) leaves nothing for
the fixed-yaw polish to gain."""
MAX_NODES = 40
"""Programs branch and bound may solve per seed."""
FEAS_TOL = 1e-6
"""[m, rad] A pose whose summed violation (or keep-out overlap) is below this counts as
clear."""
MAX_PLACED_TARGETS = 32
"""Targets one placement moves at most (on the workpiece placed, or fixed in the world for
the base): each brings its reach intervals and rows to every program."""
MAX_COMBOS = 48
"""Discrete choices (region piece x one option per target) the scan may try: the widest."""
_SEED_APART_RAD = math.radians(20.0)


def _near(choice_a, yaw_a: float, choice_b, yaw_b: float) -> bool:
    """One discrete choice, and yaws within 20 deg (:data:`_SEED_APART_RAD`) of each other
    on the circle: the rule by which seeds, promising starts and swept picks keep apart."""
    return choice_a == choice_b and abs(math.remainder(yaw_a - yaw_b, 2 * math.pi)) <= (
        _SEED_APART_RAD
    )


@dataclass
class Candidate:
    """A pose the search has judged.

    Attributes:
        combo: the discrete choice (region piece, option index per target).
        yaw: the yaw [rad] of the thing placed.
        point: (2,) the program's point variable there (the pan axis, in the frame of
            the thing placed or in the world) [m].
        merit: the exact merit (the caller's function), larger is better.
        edges: {keep-out piece: the separating edge its rows use}.
        info: the caller's merit evaluation at this pose (one-row arrays).
        bound: an upper bound on the merit of every pose below this one in the branch
            and bound (the program's objective), or inf.
    """

    combo: tuple
    yaw: float
    point: np.ndarray
    merit: float
    edges: dict
    info: dict
    bound: float = math.inf


class PlacementSearch(Protocol):
    """What a placement solver gives the outer loop.

    Attributes:
        stats: counters the loop updates ({"statuses", "programs", "calls", "scp",
            "nodes"}, see :func:`new_stats`).
        combos: the discrete choices (region piece, option index per target) searched.
        scan_again: solve a scan program whose pose violates a row once more, linearised
            at its own point (:func:`scan`).
    """

    stats: dict
    combos: list
    scan_again: bool

    def scan_keys(self) -> tuple[list[tuple[tuple, float]], np.ndarray]:
        """The scan's (combo, yaw) programs and an upper bound (K,) on the exact merit of
        every pose each stands for."""
        ...

    def scan_program(self, combo: tuple, yaw: float) -> Program:
        """The fixed-yaw program of the scan (keep-outs left out)."""
        ...

    def program(
        self, combo: tuple, yaw: float, point: np.ndarray, trust: float, edges: dict
    ) -> Program:
        """The program at yaw ``yaw + d``, ``|d| <= trust`` (0: exact at that yaw), its
        rotation linearised about ``point``, with the keep-out rows of ``edges``. Its
        variables start with the point (two) and include the yaw step "d"."""
        ...

    def programs(
        self, combo: tuple, yaw: float, point: np.ndarray, trust: float, edges: Sequence[dict]
    ) -> list[Program]:
        """:meth:`program` for each of several keep-out edge choices (branch and bound's
        children), built together."""
        ...

    def sweep_yaws(self, step: float) -> np.ndarray:
        """(Y,) the yaws [rad] the sweep turns the scan's points through, about ``step``
        apart over the yaws allowed."""
        ...

    def merits(
        self, combo: tuple, points: np.ndarray, yaws: np.ndarray, keep_outs: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """(N,) the exact merit at points (N, 2) and yaws (N,) with one discrete choice
        (what :meth:`evaluate` puts in a candidate's ``merit``), and (N,) the summed
        violation, vectorised; ``keep_outs=False`` leaves the keep-outs out (an upper
        bound on the merit, a lower bound on the violation)."""
        ...

    def evaluate(
        self,
        combos: Sequence[tuple],
        points: np.ndarray,
        yaws: Sequence[float],
        edges: Sequence[dict],
        bounds: Sequence[float] | None = None,
    ) -> list[Candidate]:
        """Candidates with their exact merit at points (N, 2) and yaws (N,)."""
        ...

    def violated_keep_out(self, cand: Candidate) -> int | None:
        """The keep-out piece (not in ``cand.edges``) the pose overlaps most, or None."""
        ...

    def edge_choices(self, cand: Candidate, piece: int) -> list:
        """The separating edges branch and bound may give one keep-out piece."""
        ...

    def refresh_edges(self, cand: Candidate) -> dict:
        """The keep-out edges an SCP step from this pose should carry."""
        ...


def wrapped_yaws(yaws: np.ndarray, yaw0: float) -> np.ndarray:
    """Yaws [rad] as the turns from ``yaw0`` within half a turn either way: the same poses,
    with the turn the merit counts the short way (an SCP step past yaw0 - 180 deg was a
    turn of 183.5 deg where 176.5 reach the same pose)."""
    return (
        yaw0 + np.remainder(np.asarray(yaws, dtype=float) - yaw0 + math.pi, 2 * math.pi) - math.pi
    )


def check_target_count(count: int, what: str) -> None:
    """Raise InputError when a placement would move more than MAX_PLACED_TARGETS targets
    (``what``: the one-line error's subject, e.g. "FILE: workpiece 'hub'")."""
    if count > MAX_PLACED_TARGETS:
        raise InputError(
            f"{what}: {count} targets to place; a placement takes at most {MAX_PLACED_TARGETS}"
        )


def new_stats() -> dict:
    """Fresh counters for :attr:`PlacementSearch.stats`."""
    return {"statuses": [], "programs": 0, "calls": 0, "scp": 0, "nodes": 0}


def solve_counted(stats: dict, programs: list[Program]) -> list[Solution]:
    """:func:`planner.placement.program.solve_blocks`, counted in ``stats``."""
    sols = solve_blocks(programs)
    stats["programs"] += len(programs)
    stats["calls"] += 1
    stats["statuses"].append(sols[0].status)
    return sols


def merit_row(ev: dict, r: int) -> dict:
    """Row r of a merit evaluation (a dict of (N,) arrays and of dicts of them) as one-row
    arrays: a :class:`Candidate`'s ``info``."""
    return {
        k: (v[r : r + 1] if isinstance(v, np.ndarray) else {g: a[r : r + 1] for g, a in v.items()})
        for k, v in ev.items()
    }


def search(s: PlacementSearch) -> Candidate | None:
    """Scan, seeds, branch and bound, sweep, SCP and polish (the module docstring); the
    best candidate found, or None when the solver solved no scan program."""
    cands = scan(s)
    if not cands:
        return None
    chosen = distinct_seeds(cands)
    seeds = [branch_keep_outs(s, c) for c in chosen + piece_seeds(cands, chosen)]
    more = promising(s, cands, seeds)
    rows = _swept(s, cands)  # the scan's points turned through the sweep's yaws
    swept = sweep(s, cands, seeds + more, swept=rows)  # clear of every keep-out
    more += swept_overlapping(s, cands, seeds + more, swept=rows)
    # the seeds stay (the SCP from a worse start can end higher), and so does every
    # start of branch and bound (the highest bound's can end below the sweep's picks and
    # its SCP above them); the sweep adds the best of its own
    seeds += more + distinct_seeds(swept, N_MORE)
    done = scp(s, seeds)
    return rechosen(s, max(done, key=lambda c: c.merit))


def rechosen(s: PlacementSearch, best: Candidate) -> Candidate:
    """``best``, or better: the discrete choice of highest exact merit at its pose, and
    where that is another one, branch and bound and the SCP again from it there.

    The SCP keeps its start's choice (one option per target), and at the pose it ends
    at another option of a target can be better, or the only one that holds (a cone
    target's: "infeasible" where that pose with the other option was clear)."""
    pts, yaw = best.point[None], np.array([best.yaw])
    top, choice = best.merit, None
    for combo in s.combos:
        m = float(s.merits(combo, pts, yaw)[0][0])
        if m > top + 1e-12:
            top, choice = m, combo
    if choice is None or choice == best.combo:
        return best
    start = branch_keep_outs(s, s.evaluate([choice], pts, [best.yaw], [{}])[0])
    return max([best, *scp(s, [start])], key=lambda c: c.merit)


# ------------------------------------------------------------------------------ scan


def distinct_seeds(cands: Sequence[Candidate], n: int = N_SEEDS) -> list[Candidate]:
    """The n candidates of highest merit that differ from every one taken before in
    their discrete choices (``combo``) or by more than 20 deg of yaw: the seeds taken on
    to the SCP."""
    seeds: list[Candidate] = []
    for c in sorted(cands, key=lambda c: -c.merit):
        if not any(_near(c.combo, c.yaw, s.combo, s.yaw) for s in seeds):
            seeds.append(c)
        if len(seeds) >= n:
            break
    return seeds


def piece_seeds(cands: Sequence[Candidate], seeds: Sequence[Candidate]) -> list[Candidate]:
    """The best scan candidate of each region piece (``combo[0]``) that the seeds
    (:func:`distinct_seeds`) leave out: a piece of an L-shaped region whose basin ranked
    third was never searched (0.0708 where 0.0714 was possible, in an audit of 260 random
    problems). None for a convex region."""
    taken = {c.combo[0] for c in seeds}
    best: dict = {}
    for c in cands:
        k = c.combo[0]
        if k not in taken and (k not in best or c.merit > best[k].merit):
            best[k] = c
    return [best[k] for k in sorted(best)]


def promising(
    s: PlacementSearch, cands: Sequence[Candidate], seeds: Sequence[Candidate], n: int = N_PROMISING
) -> list[Candidate]:
    """Branch and bound (:func:`branch_keep_outs`) from up to n more scan candidates: those
    whose bound (their program's objective, keep-outs left out) is above the best merit
    of the seeds after theirs, highest bound first, each away from the seeds and from
    those taken (another discrete choice, or 20 deg of yaw).

    The seeds are the scan candidates of highest exact merit, and a candidate's merit
    counts what its pose overlaps: among keep-outs every scan pose may overlap one, and
    the least overlap says little of what branch and bound makes of it (the yaw that puts
    pan at the middle of its range can overlap more, and clear far better).
    """
    if n <= 0 or not seeds:
        return []
    best = max(c.merit for c in seeds)
    taken: list[Candidate] = list(seeds)
    out = []
    for c in sorted(cands, key=lambda c: -c.bound):
        if len(out) >= n or c.bound <= best + SCP_TOL:
            break
        if any(_near(c.combo, c.yaw, t.combo, t.yaw) for t in taken):
            continue
        taken.append(c)
        out.append(branch_keep_outs(s, c, PROMISING_NODES))
    return out


def sweep(
    s: PlacementSearch,
    cands: Sequence[Candidate],
    seeds: Sequence[Candidate],
    n: int = N_SWEPT,
    swept: tuple | None = None,
) -> list[Candidate]:
    """Up to n more seeds: the scan's points turned through the yaws of
    ``s.sweep_yaws`` (each point with its own discrete choice), judged by the exact merit.

    For a fixed discrete choice the target rows hold at the scan's point whatever the
    yaw (they are in the frame of the thing placed, or in the world); the yaw moves what
    the footprint covers, where it stands in the region and pan. The scan's 20-deg yaws
    can step over a window of yaws a few degrees wide in which the footprint clears the
    keep-outs, and branch and bound and the SCP, at their seeds' yaws, cannot cross the
    keep-outs to it.

    Only poses that violate nothing (:data:`FEAS_TOL`) are picked. They are judged in the
    order of their merit without the keep-outs (an upper bound), at most
    :data:`SWEEP_EXACT` of them with the keep-outs, skipping those whose bound is no better
    than a seed or a pick of the same discrete choice within 20 deg. Returned: the best
    picks, each better than every seed of its discrete choice within 20 deg of it and
    than every other pick there.
    """
    if n <= 0:
        return []
    combos, ci, pts, yy, ub = _swept(s, cands) if swept is None else swept
    if not len(ub):
        return []
    order = np.argsort(-ub, kind="stable")
    # (merit, combo index, yaw, row): the seeds (row -1) and the picks, one per window
    held = [(c.merit, combos.index(c.combo), c.yaw, -1) for c in seeds if c.combo in combos]
    picks: list = []

    def close(h, k: int, yaw: float) -> bool:
        return _near(h[1], h[2], k, yaw)

    def beaten(row: int, merit: float) -> bool:
        k, yaw = int(ci[row]), float(yy[row])
        return any(close(h, k, yaw) and h[0] >= merit - 1e-12 for h in held + picks)

    judged, at = 0, 0
    while at < len(order) and judged < SWEEP_EXACT:
        if len(picks) >= n and ub[order[at]] <= min(p[0] for p in picks):
            break
        batch = []
        while at < len(order) and len(batch) < SWEEP_BATCH:
            row = int(order[at])
            at += 1
            if not beaten(row, float(ub[row])):
                batch.append(row)
        if not batch:
            continue
        judged += len(batch)
        rows = np.array(batch)
        merit, viol = np.empty(len(rows)), np.empty(len(rows))
        for k in np.unique(ci[rows]):
            sel = ci[rows] == k
            merit[sel], viol[sel] = s.merits(combos[k], pts[rows[sel]], yy[rows[sel]])
        for row, m, v in zip(batch, merit, viol, strict=True):
            if v > FEAS_TOL or beaten(row, float(m)):
                continue
            k, yaw = int(ci[row]), float(yy[row])
            picks = [p for p in picks if not close(p, k, yaw)]
            picks.append((float(m), k, yaw, row))
        picks = sorted(picks, key=lambda p: -p[0])[:n]
    if not picks:
        return []
    rows = [p[3] for p in picks]
    return s.evaluate([combos[ci[r]] for r in rows], pts[rows], yy[rows], [{}] * len(rows))


def _swept(s: PlacementSearch, cands: Sequence[Candidate]) -> tuple:
    """The scan's points turned through ``s.sweep_yaws``, those that violate nothing with
    the keep-outs left out: (the discrete choices, each row's choice index, points (R, 2),
    yaws (R,), merits without the keep-outs (R,), an upper bound on the merit): what
    :func:`sweep` and :func:`swept_overlapping` take (``swept``) from one evaluation."""
    yaws = s.sweep_yaws(SWEEP_STEP_RAD)
    by_combo: dict = {}
    for c in cands:
        by_combo.setdefault(c.combo, {})[tuple(np.round(c.point, 4))] = c.point
    combos = list(by_combo)
    ci, pts, yy, ub = [np.zeros(0, int)], [np.zeros((0, 2))], [np.zeros(0)], [np.zeros(0)]
    for k, combo in enumerate(combos):
        if not len(yaws):
            break
        P = np.array(list(by_combo[combo].values()))
        pp, ys = np.repeat(P, len(yaws), axis=0), np.tile(yaws, len(P))
        m, v = s.merits(combo, pp, ys, keep_outs=False)
        ok = v <= FEAS_TOL
        ci.append(np.full(int(ok.sum()), k))
        pts.append(pp[ok])
        yy.append(ys[ok])
        ub.append(m[ok])
    ci, pts, yy, ub = (np.concatenate(a) for a in (ci, pts, yy, ub))
    return combos, ci, pts, yy, ub


def swept_overlapping(
    s: PlacementSearch,
    cands: Sequence[Candidate],
    seeds: Sequence[Candidate],
    n: int = N_SWEPT,
    swept: tuple | None = None,
) -> list[Candidate]:
    """Branch and bound (:func:`branch_keep_outs`) from up to n of the swept poses
    (:func:`sweep`'s) that overlap a keep-out, highest bound first, each above the seeds'
    best merit and away from them and from those taken (another discrete choice, or 20
    deg of yaw).

    The sweep takes only poses clear of every keep-out; with a large footprint among
    keep-outs the yaws where one fits can be a window no swept pose clears at the scan's
    point, while a separating edge from a swept yaw finds it (0.0856 where 0.0961 was
    possible, in an audit of 260 random problems against a dense grid)."""
    if n <= 0 or not seeds:
        return []
    combos, ci, pts, yy, ub = _swept(s, cands) if swept is None else swept
    best = max(c.merit for c in seeds)
    taken: list = [(c.combo, c.yaw) for c in seeds]
    out: list[Candidate] = []
    for row in np.argsort(-ub, kind="stable"):
        if len(out) >= n or ub[row] <= best + SCP_TOL:
            break
        combo, yaw = combos[ci[row]], float(yy[row])
        if any(_near(t[0], t[1], combo, yaw) for t in taken):
            continue
        c = s.evaluate([combo], pts[row][None], [yaw], [{}], [float(ub[row])])[0]
        if s.violated_keep_out(c) is None:
            continue  # clear of every keep-out: the sweep's own
        taken.append((combo, yaw))
        out.append(branch_keep_outs(s, c, PROMISING_NODES))
    return out


def scan_in_bound_order(
    ub: np.ndarray,
    solve: Callable[[list[int]], dict],
    seeds_of: Callable[[list], list] = distinct_seeds,
    batch: int = SCAN_BATCH,
) -> dict:
    """Programs solved from the highest upper bound on their merit down.

    Args:
        ub: (K,) an upper bound on the exact merit of every pose each program stands for.
        solve: indices (a batch) -> {index: candidate} for those solved (each candidate
            has a ``merit``).
        seeds_of: candidates -> the seeds the search goes on with, best first, at most
            N_SEEDS.
        batch: programs per solve.

    Returns:
        {index: candidate} of the programs solved: enough that solving the rest could not
        change the seeds (the next bound is below the merit of the last of N_SEEDS seeds,
        so every candidate left sorts after it).
    """
    order = np.argsort(-ub, kind="stable")
    found: dict = {}
    for s in range(0, len(order), batch):
        seeds = seeds_of(list(found.values()))
        if len(seeds) == N_SEEDS and ub[order[s]] < seeds[-1].merit:
            break
        found.update(solve([int(i) for i in order[s : s + batch]]))
    return found


def scan(s: PlacementSearch) -> list[Candidate]:
    """The scan's candidates (:func:`scan_in_bound_order` over ``s.scan_keys()``), in
    the order of the keys."""
    keys, ub = s.scan_keys()

    def solve(batch: list[int]) -> dict[int, Candidate]:
        sols = solve_counted(s.stats, [s.scan_program(*keys[i]) for i in batch])
        done = [(i, sol) for i, sol in zip(batch, sols, strict=True) if sol.x is not None]
        if not done:
            return {}
        cands = s.evaluate(
            [keys[i][0] for i, _ in done],
            np.array([sol.x[:2] for _, sol in done]),
            [keys[i][1] for i, _ in done],
            [{}] * len(done),
            [sol.objective for _, sol in done],
        )
        found = {i: c for (i, _), c in zip(done, cands, strict=True)}
        if s.scan_again:
            _scan_again(s, keys, found)
        return found

    found = scan_in_bound_order(ub, solve)
    return [found[i] for i in sorted(found)]


def _scan_again(s: PlacementSearch, keys: list, found: dict) -> None:
    """Solve once more, linearised at its own point, each scan program whose pose violates
    a row (in place, where the merit rises). A top-down target's inner reach bound is a
    tangent line at the program's point, and the scan draws it at one point for every
    yaw: a LeKiwi base yaw whose pose is clear was judged 0.04 m out of reach, and the
    search ended 0.074 of merit below it."""
    again = [i for i, c in found.items() if c.info["violation"][0] > FEAS_TOL]
    if not again:
        return
    progs = [s.program(keys[i][0], keys[i][1], found[i].point, 0.0, {}) for i in again]
    done = [
        (i, sol)
        for i, sol in zip(again, solve_counted(s.stats, progs), strict=True)
        if sol.x is not None
    ]
    if not done:
        return
    news = s.evaluate(
        [keys[i][0] for i, _ in done],
        np.array([sol.x[:2] for _, sol in done]),
        [keys[i][1] for i, _ in done],
        [{}] * len(done),
        [max(sol.objective, found[i].bound) for i, sol in done],  # either bounds it
    )
    for (i, _), new in zip(done, news, strict=True):
        if new.merit > found[i].merit:
            found[i] = new


# --------------------------------------------------------------------- branch and bound


def branch_keep_outs(s: PlacementSearch, root: Candidate, max_nodes: int = MAX_NODES) -> Candidate:
    """Best-first branch and bound over the separating edge of each keep-out piece the
    pose overlaps, at the candidate's fixed yaw, at most ``max_nodes`` programs; the
    root is the candidate itself (its program has no rows for those pieces, so its
    objective bounds every node below it). Returns the best clear node, or the root."""
    if s.violated_keep_out(root) is None:
        return root
    frontier = [root]
    best: Candidate | None = None
    nodes = 0
    while frontier and nodes < max_nodes:
        frontier.sort(key=lambda c: -c.bound)
        node = frontier.pop(0)
        if best is not None and node.bound <= best.merit + 1e-9:
            break
        piece = s.violated_keep_out(node)
        if piece is None:
            if best is None or node.merit > best.merit:
                best = node
            continue
        kids = [{**node.edges, piece: ch} for ch in s.edge_choices(node, piece)]
        progs = s.programs(node.combo, node.yaw, node.point, 0.0, kids)
        sols = solve_counted(s.stats, progs)
        nodes += len(kids)
        done = [(sol, e) for sol, e in zip(sols, kids, strict=True) if sol.x is not None]
        if done:
            frontier += s.evaluate(
                [node.combo] * len(done),
                np.array([sol.x[:2] for sol, _ in done]),
                [node.yaw] * len(done),
                [e for _, e in done],
                [sol.objective for sol, _ in done],
            )
    s.stats["nodes"] += nodes
    return best if best is not None else root


# ---------------------------------------------------------------------------- SCP


def scp(s: PlacementSearch, cands: list[Candidate]) -> list[Candidate]:
    """Sequential convex programming in the yaw from several candidates in lock step (one
    block-diagonal solve per iteration), then the fixed-yaw polish of each.

    A step is taken when its program promises at least :data:`SCP_TOL` and the exact merit
    does not fall (1e-12); the trust region doubles (to 45 deg) when the merit gains more
    than 3/4 of the promise and shrinks to 0.3x on a fall, stopping below 1e-4 rad or when
    the fallen step had promised less than :data:`PROMISE_NOISE`; a program whose optimum
    lies below the merit it starts from (by more than :data:`PROMISE_NOISE`) shrinks the
    region too, where the candidate had stopped. The polish re-solves each
    candidate at its yaw with its edges refreshed, unless the last step was below 1e-5 rad
    and the edges did not change, and is kept when the merit does not fall.
    """
    cur = list(cands)
    trust = [TRUST_START_RAD] * len(cur)
    last = [TRUST_START_RAD] * len(cur)
    live = list(range(len(cur)))
    for it in range(SCP_ITERATIONS):
        if it >= SCP_ALL_ITERATIONS:  # past these, only the candidates near the best go on
            top = max(c.merit for c in cur)
            live = [i for i in live if cur[i].merit >= top - SCP_BEHIND]
        if not live:
            break
        for i in live:
            cur[i] = replace(cur[i], edges=s.refresh_edges(cur[i]))
        progs = [
            s.program(cur[i].combo, cur[i].yaw, cur[i].point, trust[i], cur[i].edges) for i in live
        ]
        sols = solve_counted(s.stats, progs)
        s.stats["scp"] += 1
        done = [(i, p, x) for i, p, x in zip(live, progs, sols, strict=True) if x.x is not None]
        steps = [float(sol.x[prog.index["d"]]) for _, prog, sol in done]
        news = s.evaluate(
            [cur[i].combo for i, _, _ in done],
            np.array([sol.x[:2] for _, _, sol in done]).reshape(-1, 2),
            [cur[i].yaw + d for (i, _, _), d in zip(done, steps, strict=True)],
            [cur[i].edges for i, _, _ in done],
        )
        still = []
        for (i, _prog, sol), d, new in zip(done, steps, news, strict=True):
            last[i] = d
            predicted = sol.objective - cur[i].merit
            actual = new.merit - cur[i].merit
            if predicted < SCP_TOL:  # nothing left to gain within the trust region
                if predicted < -PROMISE_NOISE and trust[i] * 0.3 > TRUST_MIN_RAD:
                    # the program is below the merit where it stands: its trust-region
                    # rows are more conservative than the exact merit at this radius
                    # (the pan cones shrink with it), and a smaller region less so
                    trust[i] *= 0.3
                    still.append(i)
                continue
            if actual >= -1e-12:
                cur[i] = new
                if actual > 0.75 * predicted:
                    trust[i] = min(2 * trust[i], TRUST_MAX_RAD)
                if actual > SCP_TOL:
                    still.append(i)
            else:
                trust[i] *= 0.3
                if trust[i] > TRUST_MIN_RAD and predicted >= PROMISE_NOISE:
                    still.append(i)
        live = still
    redo = []
    for i, c in enumerate(cur):
        edges = s.refresh_edges(c)
        if abs(last[i]) > POLISH_MIN_STEP_RAD or edges != c.edges:
            cur[i] = replace(c, edges=edges)
            redo.append(i)
    if redo:
        progs = [s.program(cur[i].combo, cur[i].yaw, cur[i].point, 0.0, cur[i].edges) for i in redo]
        polished = [
            (i, sol)
            for i, sol in zip(redo, solve_counted(s.stats, progs), strict=True)
            if sol.x is not None
        ]
        news = s.evaluate(
            [cur[i].combo for i, _ in polished],
            np.array([sol.x[:2] for _, sol in polished]).reshape(-1, 2),
            [cur[i].yaw for i, _ in polished],
            [cur[i].edges for i, _ in polished],
        )
        for (i, _), new in zip(polished, news, strict=True):
            if new.merit >= cur[i].merit - 1e-12:
                cur[i] = new
    return cur


# ------------------------------------------------------------------ discrete choices


def best_combos(widths: Sequence[Sequence[float]], pieces: int, cap: int = MAX_COMBOS) -> list:
    """The discrete choices (region piece, option index per target) the scan tries.

    Every choice when there are at most ``cap``; otherwise the ``cap`` whose narrowest
    interval is widest (``widths[i][j]``: the width of target i's option j), ties in the
    order of ``itertools.product``. The work is bounded by about ``2 cap`` choices
    whatever the number of targets and options (never the full product).
    """
    per = [list(w) for w in widths]
    total = pieces * math.prod(len(w) for w in per)
    if total == 0:
        return []

    def choices(keep) -> Iterator:
        idx = [[j for j, w in enumerate(ws) if keep(w)] for ws in per]
        return ((r, opts) for r in range(pieces) for opts in itertools.product(*idx))

    if total <= cap:
        return list(choices(lambda w: True))

    def count(pred) -> int:
        return pieces * math.prod(sum(1 for w in ws if pred(w)) for ws in per)

    def width(c) -> float:
        return min(per[i][j] for i, j in enumerate(c[1])) if per else math.inf

    levels = sorted({w for ws in per for w in ws}, reverse=True)
    t = next(w for w in levels if count(lambda x, w=w: x >= w) >= cap)
    above = list(choices(lambda x: x > t))  # fewer than cap
    need = cap - len(above)
    ties = list(itertools.islice((c for c in choices(lambda x: x >= t) if width(c) == t), need))
    return sorted(sorted(above + ties), key=width, reverse=True)
