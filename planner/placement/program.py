"""A small linear/second-order-cone program, built in blocks of rows and solved with cvxpy.

The placement problems have about a dozen variables and a few dozen rows, so they are
assembled as ``G x <= h`` plus second-order cones ``||V x + v|| <= a . x + a0`` and handed
to cvxpy (Clarabel) as one matrix constraint and one cone constraint per cone size.

Two ways to solve:

- :func:`solve_blocks` stacks independent programs into one block-diagonal program and
  solves them in one call (the yaw scan: a few dozen fixed-yaw programs at once);
- programs of a shape that keeps coming back (sequential convex programming re-solves
  programs of one shape many times, and a benchmark re-solves whole problems) go through
  a cvxpy problem whose data are parameters (DPP), cached by shape, so that cvxpy skips
  canonicalisation; the first few of a shape are built afresh (compiling a parametrised
  problem costs more than a few fresh builds).

Building and solving stay apart: :class:`Program` holds the data (a test can inspect it).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ..errors import SolverError

__all__ = ["Program", "Solution", "solve_blocks", "SOLVER", "unsolved"]

SOLVER = "CLARABEL"
_OK = ("optimal", "optimal_inaccurate")
_CACHE_SIZE = 32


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
        if not self.blocks:
            return np.zeros((0, self.n)), np.zeros(0), []
        G = np.vstack([b[0] for b in self.blocks])
        h = np.concatenate([b[1] for b in self.blocks])
        labels = [b[2] for b in self.blocks for _ in range(len(b[0]))]
        return G, h, labels

    def solve(self) -> Solution:
        """Solve (through a cached parametrised cvxpy problem once this shape recurs)."""
        return solve_blocks([self])[0]


@dataclass(frozen=True)
class Solution:
    """One program's answer: ``x`` (None unless solved), the objective, cvxpy's status
    and the wall time of the call."""

    x: np.ndarray | None
    objective: float
    status: str
    solve_time_s: float


_PARAMETRISED: OrderedDict = OrderedDict()
_SEEN: dict = {}
_PARAMETRISE_AFTER = 8  # solves of one shape before it pays to compile it with parameters


def _signature(p: Program) -> tuple:
    m = sum(len(b[1]) for b in p.blocks)
    return (p.n, m, tuple(len(v) for _, _, _, v in p.cones))


def _parametrised(programs: list[Program]):
    """The cached cvxpy problem for programs of these shapes (built on first use)."""
    key = tuple(_signature(p) for p in programs)
    entry = _PARAMETRISED.get(key)
    if entry is not None:
        _PARAMETRISED.move_to_end(key)
        return entry
    blocks = []
    cons = []
    objective = 0
    for n, m, dims in key:
        x = cp.Variable(n)
        Gp, hp, cpar = cp.Parameter((m, n)), cp.Parameter(m), cp.Parameter(n)
        cons.append(Gp @ x <= hp)
        cone_params = []
        for k in dims:
            ap, a0p = cp.Parameter(n), cp.Parameter()
            Vp, vp = cp.Parameter((k, n)), cp.Parameter(k)
            cons.append(cp.SOC(ap @ x + a0p, Vp @ x + vp))
            cone_params.append((ap, a0p, Vp, vp))
        objective = objective + cpar @ x
        blocks.append((x, Gp, hp, cpar, cone_params))
    entry = (cp.Problem(cp.Maximize(objective), cons), blocks)
    _PARAMETRISED[key] = entry
    if len(_PARAMETRISED) > _CACHE_SIZE:
        _PARAMETRISED.popitem(last=False)
    return entry


def _solve_cached(programs: list[Program]) -> list[Solution]:
    t0 = time.perf_counter()
    problem, blocks = _parametrised(programs)
    for p, (_x, Gp, hp, cpar, cone_params) in zip(programs, blocks, strict=True):
        G, h, _ = p.matrices()
        Gp.value, hp.value, cpar.value = G, h, p.c
        for (ap, a0p, Vp, vp), (a, a0, V, v) in zip(cone_params, p.cones, strict=True):
            ap.value, a0p.value, Vp.value, vp.value = a, a0, V, v
    _run(problem)
    elapsed = time.perf_counter() - t0
    out = []
    for p, (x, *_rest) in zip(programs, blocks, strict=True):
        if problem.status in _OK and x.value is not None:
            xv = np.array(x.value)
            out.append(Solution(xv, float(p.c @ xv), problem.status, elapsed))
        else:
            out.append(Solution(None, -np.inf, problem.status, elapsed))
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


def _run(problem: cp.Problem) -> None:
    try:
        problem.solve(solver=SOLVER)
    except cp.error.SolverError as exc:
        raise SolverError(f"{SOLVER} failed on a placement program: {exc}") from None


def solve_blocks(programs: list[Program], cached: bool = True) -> list[Solution]:
    """Solve independent programs together as one block-diagonal program.

    With ``cached``, through a parametrised cvxpy problem kept for programs of these
    shapes (fast when the same shapes come again); else built afresh with sparse data.
    An infeasible block makes the whole solve infeasible, so blocks are built elastic
    (slack variables on every hard row) by their callers.
    """
    key = tuple(_signature(p) for p in programs)
    _SEEN[key] = _SEEN.get(key, 0) + 1
    if cached and (key in _PARAMETRISED or _SEEN[key] >= _PARAMETRISE_AFTER):
        return _solve_cached(programs)
    t0 = time.perf_counter()
    sizes = np.array([p.n for p in programs])
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    N = int(offsets[-1])
    rows, cols, vals, hs = [], [], [], []
    r0 = 0
    by_dim: dict[int, list] = {}
    for p, off in zip(programs, offsets[:-1], strict=True):
        G, h, _ = p.matrices()
        i, j = np.nonzero(G)
        rows.append(i + r0)
        cols.append(j + off)
        vals.append(G[i, j])
        hs.append(h)
        r0 += len(h)
        for a, a0, V, v in p.cones:
            by_dim.setdefault(len(v), []).append((off, p.n, a, a0, V, v))
    G = sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r0, N)
    )
    x = cp.Variable(N)
    constraints = [G @ x <= np.concatenate(hs)]
    for k, items in by_dim.items():
        m = len(items)
        A = np.zeros((m, N))
        Vb = np.zeros((m * k, N))
        a0s = np.empty(m)
        vb = np.empty(m * k)
        for c_i, (off, n, a, a0_, V, v) in enumerate(items):
            A[c_i, off : off + n] = a
            a0s[c_i] = a0_
            Vb[c_i * k : (c_i + 1) * k, off : off + n] = V
            vb[c_i * k : (c_i + 1) * k] = v
        X = cp.reshape(sp.csc_matrix(Vb) @ x + vb, (m, k), order="C")
        constraints.append(cp.SOC(sp.csc_matrix(A) @ x + a0s, X, axis=1))
    c = np.concatenate([p.c for p in programs])
    problem = cp.Problem(cp.Maximize(c @ x), constraints)
    _run(problem)
    elapsed = time.perf_counter() - t0
    out = []
    xv = x.value
    for p, off in zip(programs, offsets[:-1], strict=True):
        if problem.status in _OK and xv is not None:
            xb = np.array(xv[off : off + p.n])
            out.append(Solution(xb, float(p.c @ xb), problem.status, elapsed))
        else:
            out.append(Solution(None, -np.inf, problem.status, elapsed))
    return out
