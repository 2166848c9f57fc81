"""A small linear/second-order-cone program, built row by row and solved with cvxpy.

The placement problems have a handful of variables and a few dozen rows, so they are
assembled as ``G x <= h`` plus second-order cones ``||V x + v|| <= a . x + a0`` and handed
to cvxpy (Clarabel) as one matrix constraint each: cvxpy's compile time then stays small.
Several independent programs of the same kind can be stacked into one block-diagonal
program (:func:`solve_blocks`), which solves them all in one call.

Building and solving stay apart: :class:`Program` holds the data (a test can inspect it),
:meth:`Program.solve` solves it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ..errors import SolverError

__all__ = ["Program", "Solution", "solve_blocks", "SOLVER"]

SOLVER = "CLARABEL"
_OK = ("optimal", "optimal_inaccurate")


@dataclass
class Program:
    """maximise ``c . x`` subject to ``G x <= h`` and cones ``||V x + v|| <= a . x + a0``.

    Attributes:
        names: the variables' names (their order is x's).
        rows, rhs: the linear rows.
        cones: (a, a0, V, v) per cone.
        c: (n,) the objective (maximised).
        labels: one label per linear row (which constraint group it belongs to).
    """

    names: tuple[str, ...]
    rows: list[np.ndarray] = field(default_factory=list)
    rhs: list[float] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)
    cones: list[tuple[np.ndarray, float, np.ndarray, np.ndarray]] = field(default_factory=list)
    c: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.index = {n: i for i, n in enumerate(self.names)}
        if self.c is None:
            self.c = np.zeros(len(self.names))

    @property
    def n(self) -> int:
        return len(self.names)

    def vec(self, **coeffs: float) -> np.ndarray:
        v = np.zeros(self.n)
        for k, val in coeffs.items():
            v[self.index[k]] += val
        return v

    def le(self, row: np.ndarray, rhs: float, label: str = "") -> None:
        """Add ``row . x <= rhs``."""
        self.rows.append(np.asarray(row, dtype=float))
        self.rhs.append(float(rhs))
        self.labels.append(label)

    def cone(self, a: np.ndarray, a0: float, V: np.ndarray, v: np.ndarray) -> None:
        """Add ``||V x + v|| <= a . x + a0``."""
        self.cones.append(
            (np.asarray(a, float), float(a0), np.asarray(V, float), np.asarray(v, float))
        )

    def matrices(self):
        G = np.array(self.rows) if self.rows else np.zeros((0, self.n))
        return G, np.array(self.rhs)

    def solve(self) -> Solution:
        return solve_blocks([self])[0]


@dataclass(frozen=True)
class Solution:
    """One program's answer: ``x`` (None unless the status is optimal), the objective,
    cvxpy's status and the solver's time."""

    x: np.ndarray | None
    objective: float
    status: str
    solve_time_s: float

    def __getitem__(self, name_index):
        return self.x[name_index]


def solve_blocks(programs: list[Program]) -> list[Solution]:
    """Solve independent programs together as one block-diagonal program.

    Every block must be bounded; an infeasible block makes the whole solve infeasible, so
    blocks are built elastic (slack variables on every hard row) by their callers.
    """
    t0 = time.perf_counter()
    sizes = [p.n for p in programs]
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    N = int(offsets[-1])
    Gs, hs, cs = [], [], []
    cone_a, cone_a0, cone_V, cone_v, cone_dim = [], [], [], [], []
    for p, off in zip(programs, offsets[:-1], strict=True):
        G, h = p.matrices()
        Gs.append(sp.csr_matrix(G))
        hs.append(h)
        cs.append(p.c)
        for a, a0, V, v in p.cones:
            row = np.zeros(N)
            row[off : off + p.n] = a
            Vb = np.zeros((len(v), N))
            Vb[:, off : off + p.n] = V
            cone_a.append(row)
            cone_a0.append(a0)
            cone_V.append(Vb)
            cone_v.append(v)
            cone_dim.append(len(v))
    x = cp.Variable(N)
    G = sp.block_diag(Gs, format="csr")
    constraints = [G @ x <= np.concatenate(hs)]
    if cone_a:
        dims = set(cone_dim)
        if len(dims) == 1:
            A = sp.csr_matrix(np.array(cone_a))
            k = dims.pop()
            V = sp.csr_matrix(np.vstack(cone_V))
            X = cp.reshape(V @ x + np.concatenate(cone_v), (len(cone_a), k), order="C")
            constraints.append(cp.SOC(A @ x + np.array(cone_a0), X, axis=1))
        else:
            for a, a0, V, v in zip(cone_a, cone_a0, cone_V, cone_v, strict=True):
                constraints.append(cp.SOC(a @ x + a0, V @ x + v))
    problem = cp.Problem(cp.Maximize(np.concatenate(cs) @ x), constraints)
    try:
        problem.solve(solver=SOLVER)
    except cp.error.SolverError as exc:
        raise SolverError(f"{SOLVER} failed on a placement program: {exc}") from None
    elapsed = time.perf_counter() - t0
    out = []
    status = problem.status
    for p, off in zip(programs, offsets[:-1], strict=True):
        if status in _OK and x.value is not None:
            xb = np.array(x.value[off : off + p.n])
            out.append(Solution(xb, float(p.c @ xb), status, elapsed))
        else:
            out.append(Solution(None, -np.inf, status, elapsed))
    return out
