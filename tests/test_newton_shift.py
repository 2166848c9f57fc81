"""The Newton step's Cholesky shift: the least s0 * 2**k that makes H + s I positive
definite, found from the failed factorisations' own bounds
(``planner.ik.kernels._least_shift``), against trying k = 0, 1, 2, ... in turn, on random
symmetric matrices from mildly to badly indefinite, and on hostile ones."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.ik import kernels as K


def _sequential(H: np.ndarray, s0: float) -> float:
    """The slow path: the first s0 * 2**k (k = 0, 1, ...) whose Cholesky succeeds."""
    k = 0
    while True:
        s = math.ldexp(s0, k)
        try:
            np.linalg.cholesky(H + s * np.eye(5))
            return s
        except np.linalg.LinAlgError:
            k += 1


def _solve(H: np.ndarray, s0: float) -> tuple[float, np.ndarray]:
    L, x = np.empty((5, 5)), np.empty(5)
    rhs = np.arange(1.0, 6.0)
    H = np.ascontiguousarray(H)
    need = K._factor_spd(H, 0.0, L, x)
    assert need > 0.0  # every test matrix is indefinite: the shift 0 fails
    return K._least_shift(H, rhs, s0, L, x, need), x.copy()


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e6])
def test_least_shift_is_the_sequential_one(scale):
    rng = np.random.default_rng(int(math.log10(scale)) + 10)
    checked = 0
    for _ in range(400):
        M = rng.normal(size=(5, 5))
        H = scale * (M + M.T) / 2.0
        if np.linalg.eigvalsh(H)[0] >= 0.0:
            continue
        s0 = 10.0 ** rng.uniform(-10, 0) * scale
        s, x = _solve(H, s0)
        assert s == _sequential(H, s0)
        # the solution returned is the one at that shift
        np.testing.assert_allclose((H + s * np.eye(5)) @ x, np.arange(1.0, 6.0), rtol=1e-8)
        checked += 1
    assert checked > 300


def test_least_shift_stops_on_hostile_matrices():
    """A huge negative diagonal, a tiny indefinite one and huge entries: it answers."""
    for H in (
        np.diag([-1e300, 1.0, 1.0, 1.0, 1.0]),
        -1e-300 * np.eye(5),
        np.full((5, 5), 1e200) - 3e200 * np.eye(5),
    ):
        s, _ = _solve(H, 1e-8)
        assert np.linalg.eigvalsh(H + s * np.eye(5))[0] > 0.0 or s > 1e299
