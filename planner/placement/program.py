"""A small linear/second-order-cone program, built in blocks of rows, solved by Clarabel.

The placement problems have about a dozen variables and a few dozen rows, so they are
assembled as ``G x <= h`` plus second-order cones ``||V x + v|| <= a . x + a0``
(:class:`Program`), and independent programs are stacked into one block-diagonal program
and solved in one call (:func:`solve_blocks`: the scans' and the SCP's pairs).

The solve hands Clarabel its data directly (:func:`conic_data`: minimise ``-c . x``
subject to ``A x + s = b``, the rows ``G x + s = h`` with s >= 0, then per cone
``-[a; V] x + s = [a0; v]`` with s in the second-order cone), with Clarabel's default
settings (as cvxpy passes them) and cvxpy's names for its statuses. The same programs
build as cvxpy problems (:func:`to_cvxpy`), which are the reference: the tests solve both
and compare, and ``solve_blocks(..., reference=True)`` solves through cvxpy. Going round
cvxpy's canonicalisation saves its per-shape compile (about 150 ms, paid on every new
shape, so on the first solve of every run) and its memory (a parametrised problem keeps a
coefficient tensor that grows with rows x variables squared).

Building and solving stay apart: :class:`Program` holds the data (a test can inspect it).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import clarabel
import numpy as np
import scipy.sparse as sp

from planner.errors import SolverError

__all__ = ["Program", "Solution", "solve_blocks", "conic_data", "to_cvxpy", "SOLVER", "unsolved"]

SOLVER = "CLARABEL"
SOLVER_OPTIONS: dict = {}
"""Clarabel settings passed on every solve (empty: Clarabel's defaults); tests set
``max_iter`` here to force a solver that stops early."""
_OK = ("optimal", "optimal_inaccurate")
_ZERO: dict = {}


@dataclass
class Program:
    """maximise ``c . x`` subject to ``G x <= h`` and cones ``||V x + v|| <= a . x + a0``.

    Attributes:
        names: the variables' names (their order is x's); ``index`` maps them.
        blocks: the linear rows as (G (k, n), h (k,), label) blocks.
        cones: (a (n,), a0, V (k, n), v (k,)) per cone.
        c: (n,) the objective (maximised).
    """

    names: tuple[str, ...]
    blocks: list[tuple[np.ndarray, np.ndarray, str]] = field(default_factory=list)
    cones: list[tuple[np.ndarray, float, np.ndarray, np.ndarray]] = field(default_factory=list)
    c: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        self.index = {n: i for i, n in enumerate(self.names)}
        if len(self.c) != len(self.names):
            self.c = np.zeros(len(self.names))

    @property
    def n(self) -> int:
        return len(self.names)

    def zeros(self, k: int = 1) -> np.ndarray:
        return np.zeros((k, self.n))

    def le(self, G: np.ndarray, h, label: str = "") -> None:
        """Add the rows ``G x <= h`` (G: (n,) or (k, n))."""
        G = np.atleast_2d(np.asarray(G, dtype=float))
        h = np.atleast_1d(np.asarray(h, dtype=float))
        self.blocks.append((G, np.broadcast_to(h, (len(G),)).copy(), label))

    def cone(self, a: np.ndarray, a0: float, V: np.ndarray, v: np.ndarray) -> None:
        """Add ``||V x + v|| <= a . x + a0``."""
        self.cones.append(
            (np.asarray(a, float), float(a0), np.asarray(V, float), np.asarray(v, float))
        )

    def matrices(self) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """(G, h, row labels)."""
        G, h = self.rows()
        return G, h, [b[2] for b in self.blocks for _ in range(len(b[0]))]

    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(G, h): the linear rows, every block's in turn."""
        if not self.blocks:
            return np.zeros((0, self.n)), np.zeros(0)
        return np.vstack([b[0] for b in self.blocks]), np.concatenate([b[1] for b in self.blocks])

    def solve(self) -> Solution:
        """Solve with Clarabel (:func:`solve_blocks`)."""
        return solve_blocks([self])[0]


@dataclass(frozen=True)
class Solution:
    """One program's answer: ``x`` (None unless solved), the objective, cvxpy's status
    and the wall time of the call."""

    x: np.ndarray | None
    objective: float
    status: str
    solve_time_s: float


STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal_inaccurate",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "unbounded_inaccurate",
    "MaxIterations": "user_limit",
    "MaxTime": "user_limit",
}
"""Clarabel's statuses in cvxpy's words (cvxpy's own map); any other is solver_error."""


def conic_data(programs: list[Program]) -> tuple[sp.csc_array, np.ndarray, np.ndarray, list]:
    """Clarabel's ``A``, ``b``, ``c`` and cones (minimise ``c . x`` subject to
    ``A x + s = b``, s in the cones) of the block-diagonal program: every block's linear
    rows (one nonnegative cone), then every block's cones (``s = [a . x + a0; V x + v]``),
    the variables block after block.

    Assembled block by block: each block's own columns (its variables) are dense over its
    own rows only, so the memory is the sum of the blocks' sizes, never the product of the
    whole program's rows and variables (branch and bound solves dozens of children
    together, each with every target's rows)."""
    m_lin = sum(len(blk[1]) for p in programs for blk in p.blocks)
    m_cone = sum(1 + len(v) for p in programs for _, _, _, v in p.cones)
    N = sum(p.n for p in programs)
    b = np.empty(m_lin + m_cone)
    cones: list = [clarabel.NonnegativeConeT(m_lin)] if m_lin else []
    soc: list = []
    cols, rows, vals = [], [], []
    r_lin, r_cone, off = 0, m_lin, 0
    for p in programs:
        G, h = p.rows()
        k_lin = len(h)
        k_cone = sum(1 + len(v) for _, _, _, v in p.cones)
        # this block's columns of A, transposed (its rows are A's columns): its linear
        # rows, then its cones' rows; dense, the block is small
        At = np.zeros((p.n, k_lin + k_cone))
        At[:, :k_lin] = G.T
        b[r_lin : r_lin + k_lin] = h
        r = k_lin
        for a, a0, V, v in p.cones:
            At[:, r] = -a
            At[:, r + 1 : r + 1 + len(v)] = -V.T
            b[r_cone + r - k_lin] = a0
            b[r_cone + r - k_lin + 1 : r_cone + r - k_lin + 1 + len(v)] = v
            r += 1 + len(v)
            soc.append(clarabel.SecondOrderConeT(1 + len(v)))
        # zeros left out: stored, they would enter Clarabel's factorisation (twice the
        # time); nonzero() of the transpose walks A column by column, rows ascending
        # (CSC's order), and the map to the whole program's rows keeps that order
        col, row = np.nonzero(At)
        vals.append(At[col, row])
        cols.append(col + off)
        rows.append(np.where(row < k_lin, row + r_lin, row - k_lin + r_cone))
        r_lin += k_lin
        r_cone += k_cone
        off += p.n
    cones += soc
    col = np.concatenate(cols) if cols else np.zeros(0, dtype=int)
    row = np.concatenate(rows) if rows else np.zeros(0, dtype=int)
    data = np.concatenate(vals) if vals else np.zeros(0)
    indptr = np.zeros(N + 1, dtype=np.int32)  # scipy's own choice at these sizes
    np.cumsum(np.bincount(col, minlength=N), out=indptr[1:])
    A = sp.csc_array((data, row.astype(np.int32), indptr), shape=(m_lin + m_cone, N))
    return A, b, -np.concatenate([p.c for p in programs]), cones


def _solve_clarabel(programs: list[Program]) -> tuple[str, np.ndarray | None]:
    A, b, c, cones = conic_data(programs)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for key, value in SOLVER_OPTIONS.items():
        setattr(settings, key, value)
    n = A.shape[1]
    P = _ZERO.get(n)
    if P is None:  # the objective's quadratic part: none (Clarabel keeps no reference to it)
        P = _ZERO[n] = sp.csc_array((n, n))
        if len(_ZERO) > 64:
            _ZERO.clear()
            _ZERO[n] = P
    try:
        solution = clarabel.DefaultSolver(P, c, A, b, cones, settings).solve()
    except Exception as exc:  # Clarabel's errors on bad data have no common type
        raise SolverError(f"{SOLVER} failed on a placement program: {exc}") from None
    status = STATUS.get(str(solution.status), "solver_error")
    if status not in _OK:
        return status, None
    if status == "optimal_inaccurate":
        warnings.warn(
            "Solution may be inaccurate (Clarabel: almost solved).", UserWarning, stacklevel=3
        )
    return status, np.asarray(solution.x, dtype=float)


def to_cvxpy(programs: list[Program]):
    """The block-diagonal program as a cvxpy problem and its variable x (the reference
    formulation: maximise ``c . x`` subject to ``G x <= h`` and the cones)."""
    import cvxpy as cp

    sizes = np.array([p.n for p in programs])
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    N = int(offsets[-1])
    x = cp.Variable(N)
    constraints = []
    for p, off in zip(programs, offsets[:-1], strict=True):
        G, h, _ = p.matrices()
        xb = x[int(off) : int(off) + p.n]
        if len(h):
            constraints.append(sp.csc_matrix(G) @ xb <= h)
        for a, a0, V, v in p.cones:
            constraints.append(cp.SOC(a @ xb + a0, V @ xb + v))
    c = np.concatenate([p.c for p in programs])
    return cp.Problem(cp.Maximize(c @ x), constraints), x


def _solve_cvxpy(programs: list[Program]) -> tuple[str, np.ndarray | None]:
    import cvxpy as cp

    problem, x = to_cvxpy(programs)
    try:
        problem.solve(solver=SOLVER, **SOLVER_OPTIONS)
    except cp.error.SolverError as exc:
        raise SolverError(f"{SOLVER} failed on a placement program: {exc}") from None
    if problem.status in _OK and x.value is not None:
        return problem.status, np.array(x.value)
    return problem.status, None


def solve_blocks(programs: list[Program], reference: bool = False) -> list[Solution]:
    """Solve independent programs together as one block-diagonal program.

    Clarabel on :func:`conic_data`; with ``reference``, through cvxpy (:func:`to_cvxpy`).
    An infeasible block makes the whole solve infeasible, so blocks are built elastic
    (slack variables on every hard row) by their callers.
    """
    t0 = time.perf_counter()
    status, xv = (_solve_cvxpy if reference else _solve_clarabel)(programs)
    elapsed = time.perf_counter() - t0
    out = []
    off = 0
    for p in programs:
        if xv is not None:
            xb = np.array(xv[off : off + p.n])
            out.append(Solution(xb, float(p.c @ xb), status, elapsed))
        else:
            out.append(Solution(None, -np.inf, status, elapsed))
        off += p.n
    return out


def unsolved(what: str, statuses) -> SolverError:
    """The error for a placement none of whose programs the solver solved.

    The programs are built elastic (slack on every hard row), so each is feasible: a status
    other than optimal means numerical trouble, not "no placement exists", and the search
    says so rather than report an infeasible task.
    """
    seen = sorted(set(statuses)) or ["none"]
    return SolverError(
        f"{what}: {SOLVER} solved none of its convex programs (status {', '.join(seen)}); "
        "no answer, which is not the same as no placement existing"
    )
