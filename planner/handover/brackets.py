"""Monte Carlo figures from bracketed draws: a costly per-draw figure solved only where
its value decides the answer.

Each draw k and column m (a target) has a value v[k, m] known to lie in a bracket
``lower <= v <= upper`` that is cheap to compute; ``solve(k, m)`` gives v exactly, at a
cost. The figures are those of the solved values, exactly:

- the success rate, the share of draws with every column within its tolerance: a draw is
  decided when every upper bound is within tolerance (a success) or some lower bound is
  above it (a failure); in an undecided draw only the entries whose bracket straddles the
  tolerance are solved, until the draw is decided;
- a percentile per column, numpy's linear interpolation between the order statistics of
  ranks r = floor(h) and r + 1, h = (S - 1) q / 100: the r-th smallest value lies between
  the r-th smallest lower bound and the r-th smallest upper bound, so it is fixed when
  the two meet. Until they do, an unsolved draw whose bracket overlaps that interval is
  solved, the one with the largest upper bound first (with weak lower bounds the draws
  above the order statistic are the ones to settle), and its bracket closed.

A bracket that overlaps the interval always remains while it is open (were every
overlapping bracket closed, at least r + 1 upper bounds would lie at or below the r-th
smallest lower bound), so the refinement ends, after at most S solves per column.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.errors import InputError

__all__ = ["BracketedFigures", "bracketed_figures"]


@dataclass(frozen=True)
class BracketedFigures:
    """The figures of bracketed draws, with the brackets they were decided on.

    Attributes:
        success: share of draws with every column within tolerance.
        percentile: (M,) the q-th percentile per column (inf where it falls among infinite
            values: numpy's interpolation gives nan there).
        lower, upper: (S, M) the brackets at the end (equal where solved).
        solved: (S, M) which entries were solved.
    """

    success: float
    percentile: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    solved: np.ndarray


def bracketed_figures(
    lower,
    upper,
    tolerance,
    solve: Callable[[int, int], float],
    q: float = 95.0,
) -> BracketedFigures:
    """The success rate and the q-th percentile per column of values known to brackets,
    solving only the entries that decide them (see the module docstring).

    Args:
        lower, upper: (S, M) bounds on each draw's value (equal: the value is known; inf
            allowed).
        tolerance: (S, M) or (M,) a draw succeeds where every value <= its tolerance.
        solve: solve(k, m) -> the value of draw k, column m, within its bracket.
        q: the percentile, 0 to 100.

    Returns:
        The figures, as numpy gives them on the values: exactly, where every unsolved
        value lies in its bracket (a solved value is taken as it comes, even outside).
    """
    L = np.array(lower, dtype=float, ndmin=2)
    U = np.array(upper, dtype=float, ndmin=2)
    if L.shape != U.shape or L.ndim != 2:
        raise InputError(f"lower and upper must both be (S, M), got {L.shape} and {U.shape}")
    if np.isnan(L).any() or np.isnan(U).any() or (L > U).any():
        raise InputError("every bracket needs lower <= upper (no nan)")
    tol = np.broadcast_to(np.asarray(tolerance, dtype=float), L.shape)
    if not 0.0 <= q <= 100.0:
        raise InputError(f"the percentile must be within 0 to 100, got {q!r}")
    S, M = L.shape
    solved = np.zeros(L.shape, dtype=bool)

    def close(k: int, m: int) -> None:
        v = float(solve(k, m))
        if math.isnan(v):
            raise InputError(f"solve({k}, {m}) gave nan")
        L[k, m] = U[k, m] = v
        solved[k, m] = True

    for k in range(S):
        for m in range(M):
            if (L[k] > tol[k]).any() or (U[k] <= tol[k]).all():
                break  # decided
            if L[k, m] <= tol[k, m] < U[k, m]:
                close(k, m)
    success = float((U <= tol).all(axis=1).mean()) if S else math.nan
    for m in range(M):
        for r in _ranks(S, q):
            while True:
                a, b = np.partition(L[:, m], r)[r], np.partition(U[:, m], r)[r]
                if a == b:
                    break
                open_ = (L[:, m] < U[:, m]) & (U[:, m] >= a) & (L[:, m] <= b)
                k = int(np.flatnonzero(open_)[np.argmax(U[open_, m])])
                close(k, m)
    with np.errstate(invalid="ignore"):
        p = np.percentile(L, q, axis=0) if S else np.full(M, math.nan)
    return BracketedFigures(
        success=success,
        percentile=np.where(np.isnan(p) & (S > 0), np.inf, p),
        lower=L,
        upper=U,
        solved=solved,
    )


def _ranks(S: int, q: float) -> list[int]:
    """The order statistics numpy's linear percentile reads: floor(h) and the next,
    h = (S - 1) q / 100, and a neighbour where h is within rounding of an integer."""
    if S == 0:
        return []
    h = (S - 1) * q / 100.0
    lo, hi = math.floor(h - 1e-9), math.floor(h + 1e-9) + 1
    return sorted({min(max(r, 0), S - 1) for r in range(lo, hi + 1)})
