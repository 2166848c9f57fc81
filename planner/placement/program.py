"""A small linear/second-order-cone program, built in blocks of rows and solved with cvxpy.

The placement problems have about a dozen variables and a few dozen rows, so they are
assembled as ``G x <= h`` plus second-order cones ``||V x + v|| <= a . x + a0`` and handed
to cvxpy (Clarabel) as one matrix constraint and one cone constraint per cone size.

Two ways to solve:

- :func:`solve_blocks` stacks independent programs into one block-diagonal program and
  solves them in one call (the scans' and the SCP's pairs of programs);
- programs of a shape that keeps coming back (sequential convex programming re-solves
  programs of one shape many times, and a benchmark re-solves whole problems) go through
  a cvxpy problem whose data are parameters (DPP), compiled once per shape: cvxpy's
  ``get_problem_data`` gives Clarabel's data and the solving chain, and each later solve
  of the shape writes its numbers straight into Clarabel's ``A``, ``b`` and ``c``
  (:func:`_conic_data`: the rows ``G x + s = h``, s >= 0, then per cone ``-[a; V] x + s =
  [a0; v]``, s in the cone, the objective negated) and runs the chain's
  ``solve_via_data`` and ``unpack_results``, so that neither canonicalisation nor cvxpy's
  parameter stuffing is repeated. That layout is checked against the data cvxpy compiles
  for the first program of the shape; a shape whose data differ is solved by cvxpy's
  own ``Problem.solve`` every time. The first few programs of a shape are built afresh
  (compiling a parametrised problem costs more than a few fresh builds).

Building and solving stay apart: :class:`Program` holds the data (a test can inspect it).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from planner.errors import SolverError

__all__ = ["Program", "Solution", "solve_blocks", "SOLVER", "unsolved"]

SOLVER = "CLARABEL"
SOLVER_OPTIONS: dict = {}
"""Clarabel settings passed on every solve (empty: Clarabel's defaults); tests set
``max_iter`` here to force a solver that stops early."""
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
_PARAMETRISE_AFTER = 3  # solves of one shape before it pays to compile it with parameters
_PARAMETRISE_MAX = 20_000
"""Largest sum over the blocks of rows x variables compiled with parameters: cvxpy's
parametrised canonicalisation keeps a coefficient tensor that grows with the product of
the sizes (a program with 500 keep-out slacks asked for gigabytes), so larger programs are
built afresh with sparse data every time (a few milliseconds)."""
_LAYOUT_TOL = 1e-12  # [relative] _conic_data against the data cvxpy compiles


@dataclass(eq=False)
class _Compiled:
    """A parametrised cvxpy problem for programs of some shapes, and once compiled for
    Clarabel, its solving chain, the inverse data and the rest of the solver data
    (``fast`` None until the first solve, empty when _conic_data does not match cvxpy's
    layout). Solved through ``fast``, the parameters keep the first program's numbers:
    the solve reads the data written, and the variables and status it sets are that
    solve's."""

    problem: cp.Problem
    blocks: list
    fast: tuple | None = None


def _signature(p: Program) -> tuple:
    m = sum(len(b[1]) for b in p.blocks)
    return (p.n, m, tuple(len(v) for _, _, _, v in p.cones))


def _parametrised(programs: list[Program]) -> _Compiled:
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
    entry = _Compiled(cp.Problem(cp.Maximize(objective), cons), blocks)
    _PARAMETRISED[key] = entry
    if len(_PARAMETRISED) > _CACHE_SIZE:
        _PARAMETRISED.popitem(last=False)
    return entry


def _conic_data(programs: list[Program]) -> tuple[sp.csc_array, np.ndarray, np.ndarray]:
    """Clarabel's ``A``, ``b`` and ``c`` (minimise ``c . x`` subject to ``A x + s = b``,
    s in the cones) of the block-diagonal program, in the layout cvxpy compiles the
    parametrised problem to: every block's linear rows, then every block's cones
    (``s = [a . x + a0; V x + v]``), the variables block after block."""
    mats = [p.matrices()[:2] for p in programs]
    m_lin = sum(len(h) for _, h in mats)
    m_cone = sum(1 + len(v) for p in programs for _, _, _, v in p.cones)
    N = sum(p.n for p in programs)
    A = np.zeros((m_lin + m_cone, N))
    b = np.empty(m_lin + m_cone)
    r, rc, off = 0, m_lin, 0
    for p, (G, h) in zip(programs, mats, strict=True):
        A[r : r + len(h), off : off + p.n] = G
        b[r : r + len(h)] = h
        r += len(h)
        for a, a0, V, v in p.cones:
            A[rc, off : off + p.n] = -a
            A[rc + 1 : rc + 1 + len(v), off : off + p.n] = -V
            b[rc] = a0
            b[rc + 1 : rc + 1 + len(v)] = v
            rc += 1 + len(v)
        off += p.n
    # zeros left out: stored, they would enter Clarabel's factorisation (twice the time)
    return sp.csc_array(A), b, -np.concatenate([p.c for p in programs])


def _set_parameters(entry: _Compiled, programs: list[Program]) -> None:
    for p, (_x, Gp, hp, cpar, cone_params) in zip(programs, entry.blocks, strict=True):
        G, h, _ = p.matrices()
        Gp.value, hp.value, cpar.value = G, h, p.c
        for (ap, a0p, Vp, vp), (a, a0, V, v) in zip(cone_params, p.cones, strict=True):
            ap.value, a0p.value, Vp.value, vp.value = a, a0, V, v


def _compile_fast(entry: _Compiled, programs: list[Program]) -> None:
    """Compile the entry for Clarabel with the programs' numbers in its parameters, and
    keep the chain if _conic_data gives the same data as cvxpy."""
    _set_parameters(entry, programs)
    data, chain, inverse_data = entry.problem.get_problem_data(SOLVER)
    A, b, c = _conic_data(programs)
    same = data["A"].shape == A.shape and all(
        np.allclose(mine, theirs, rtol=_LAYOUT_TOL, atol=_LAYOUT_TOL)
        for mine, theirs in (
            (A.toarray(), data["A"].toarray()),
            (b, data["b"]),
            (c, data["c"]),
        )
    )
    rest = {k: v for k, v in data.items() if k not in ("A", "b", "c")}
    entry.fast = (chain, inverse_data, rest) if same else ()


def _solve_cached(programs: list[Program]) -> list[Solution]:
    t0 = time.perf_counter()
    entry = _parametrised(programs)
    if entry.fast is None:
        _compile_fast(entry, programs)
    problem = entry.problem
    if entry.fast:
        chain, inverse_data, rest = entry.fast
        A, b, c = _conic_data(programs)
        _run(problem, (chain, inverse_data, {**rest, "A": A, "b": b, "c": c}))
    else:
        _set_parameters(entry, programs)
        _run(problem)
    elapsed = time.perf_counter() - t0
    out = []
    for p, (x, *_rest) in zip(programs, entry.blocks, strict=True):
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


def _run(problem: cp.Problem, compiled: tuple | None = None) -> None:
    """Solve with Clarabel: cvxpy's ``Problem.solve``, or with ``compiled`` = (solving
    chain, inverse data, solver data) the chain's ``solve_via_data`` on those data and
    ``unpack_results`` (the problem's variables and status are set either way)."""
    try:
        if compiled is None:
            problem.solve(solver=SOLVER, **SOLVER_OPTIONS)
        else:
            chain, inverse_data, data = compiled
            options = dict(SOLVER_OPTIONS)
            inverse_data[-1].solver_options = options  # as Problem.solve records them
            solution = chain.solve_via_data(problem, data, solver_opts=options)
            problem.unpack_results(solution, chain, inverse_data)
    except cp.error.SolverError as exc:
        raise SolverError(f"{SOLVER} failed on a placement program: {exc}") from None


def solve_blocks(programs: list[Program], cached: bool = True) -> list[Solution]:
    """Solve independent programs together as one block-diagonal program.

    With ``cached``, through a parametrised cvxpy problem kept for programs of these
    shapes (fast when the same shapes come again) unless they are large
    (:data:`_PARAMETRISE_MAX`); else built afresh with sparse data.
    An infeasible block makes the whole solve infeasible, so blocks are built elastic
    (slack variables on every hard row) by their callers.
    """
    key = tuple(_signature(p) for p in programs)
    small = sum(n * (m + sum(1 + k for k in dims)) for n, m, dims in key) <= _PARAMETRISE_MAX
    if cached and small:
        if len(_SEEN) > 4 * _CACHE_SIZE and key not in _SEEN:  # a long run of new shapes
            _SEEN.clear()
        _SEEN[key] = _SEEN.get(key, 0) + 1
        if key in _PARAMETRISED or _SEEN[key] >= _PARAMETRISE_AFTER:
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
