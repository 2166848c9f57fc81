"""The shape of the placement's work at the size bounds: the block-diagonal programs are
assembled block by block (never one dense matrix of all their rows by all their
variables), and the keep-out gaps of many origins are computed for the pairs near each
other only, with the values of the all-pairs computation.

Tolerances: none; the assembled data and the gaps are compared exactly (the same numbers
in the same order), and the work is compared with counts of rows, variables and pairs
(the time and memory of the worst file the bounds allow are measured in
benchmarks/placement.py, not here).
"""

from __future__ import annotations

import math
import tracemalloc

import clarabel
import numpy as np
import scipy.sparse as sp
from placement_helpers import problem_from, toml_data

from planner.placement import program as program_module
from planner.placement.fixture import (
    KEEP_OUT_REACH_M,
    _feet,
    _keep_out_gaps,
    _near_gaps,
    build_fixture_model,
)
from planner.placement.program import Program, conic_data, solve_blocks

SIDE = "fix_placement_usb_side_socket.toml"


def _dense_reference(programs):
    """Clarabel's A, b, c and cone sizes built the plain way: one dense block-diagonal
    matrix (the linear rows of every block, then the cones of every block)."""
    rows = [p.rows() for p in programs]
    lin = [
        np.hstack([np.zeros((len(h), o)), G, np.zeros((len(h), n - o - p.n))])
        for p, (G, h), o, n in _offsets(programs, rows)
    ]
    cone_rows, cone_b, sizes = [], [], []
    for p, _, o, n in _offsets(programs, rows):
        for a, a0, V, v in p.cones:
            blk = np.zeros((1 + len(v), n))
            blk[0, o : o + p.n] = -a
            blk[1:, o : o + p.n] = -V
            cone_rows.append(blk)
            cone_b.append(np.concatenate([[a0], v]))
            sizes.append(1 + len(v))
    A = np.vstack(lin + cone_rows)
    b = np.concatenate([h for _, h in rows] + cone_b)
    return A, b, -np.concatenate([p.c for p in programs]), sizes


def _offsets(programs, rows):
    n = sum(p.n for p in programs)
    o = 0
    for p, r in zip(programs, rows, strict=True):
        yield p, r, o, n
        o += p.n


def _random_program(rng, n, k, cones, density=0.3):
    names = tuple(f"x{i}" for i in range(n))
    P = Program(names)
    G = rng.normal(size=(k, n)) * (rng.random((k, n)) < density)
    P.le(G[: k // 2], rng.normal(size=k // 2), "a")
    P.le(G[k // 2 :], rng.normal(size=k - k // 2), "b")
    for _ in range(cones):
        m = int(rng.integers(1, 4))
        V = rng.normal(size=(m, n)) * (rng.random((m, n)) < density)
        P.cone(rng.normal(size=n) * (rng.random(n) < density), 1.0, V, rng.normal(size=m))
    P.c = rng.normal(size=n)
    return P


def test_block_data_is_the_dense_block_diagonal_one():
    """conic_data block by block: the same CSC arrays (values, row indices, column
    pointers), right-hand side, objective and cones as the dense block-diagonal matrix."""
    rng = np.random.default_rng(7)
    progs = [
        _random_program(rng, int(rng.integers(3, 12)), int(rng.integers(0, 9)), c)
        for c in (0, 2, 1, 3, 0)
    ]
    A, b, c, cones = conic_data(progs)
    Ad, bd, cd, sizes = _dense_reference(progs)
    ref = sp.csc_array(Ad)
    ref.sort_indices()
    assert A.shape == Ad.shape
    assert np.array_equal(A.indptr, ref.indptr)
    assert np.array_equal(A.indices, ref.indices)
    assert np.array_equal(A.data, ref.data)
    assert np.array_equal(b, bd) and np.array_equal(c, cd)
    m_lin = sum(len(p.rows()[1]) for p in progs)
    assert isinstance(cones[0], clarabel.NonnegativeConeT)
    assert len(cones) == 1 + len(sizes)
    assert all(isinstance(k, clarabel.SecondOrderConeT) for k in cones[1:])
    assert sum(sizes) + m_lin == A.shape[0]


def test_many_large_blocks_are_assembled_in_the_memory_of_the_blocks():
    """72 blocks of 180 variables and 600 rows each (branch and bound's children at 32
    targets): the whole program's dense matrix would be 13,000 x 43,000 (4.5 GB); the
    assembly's peak is within a few times the blocks' own dense size."""
    rng = np.random.default_rng(3)
    one = _random_program(rng, 180, 600, 2, density=0.05)
    progs = [one] * 72
    per_block = 8 * one.n * (len(one.rows()[1]) + sum(1 + len(v) for *_, v in one.cones))
    nnz = sum(int(np.count_nonzero(one.rows()[0])) for _ in progs)
    tracemalloc.start()
    A, *_ = conic_data(progs)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert A.shape == (72 * (600 + sum(1 + len(v) for *_, v in one.cones)), 72 * 180)
    assert A.nnz >= nnz
    # the nonzeros (value, row, column: 8 + 8 + 8 bytes each, a few copies) plus one block
    assert peak < 4 * per_block + 6 * 24 * A.nnz, peak


def test_solved_blocks_are_the_separate_solves():
    """Blocks solved together give each block's own optimum (the assembly keeps every
    block's rows with its own variables)."""
    progs = []
    for k in range(3):
        P = Program(("x", "y"))
        P.le(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]), [1.0 + k, 2.0, 1, 1])
        P.cone(np.zeros(2), 1.5 + k, np.eye(2), np.zeros(2))
        P.c = np.array([1.0, 1.0])
        progs.append(P)
    together = solve_blocks(progs)
    for P, sol in zip(progs, together, strict=True):
        alone = solve_blocks([P])[0]
        assert sol.status == alone.status == "optimal"
        assert abs(sol.objective - alone.objective) < 1e-6
    assert program_module.conic_data is conic_data


# ------------------------------------------------------------------ keep-out gaps


def _cluttered_model(n_keep: int = 400):
    """The side-socket hub with a 64-vertex round footprint and n_keep small octagons
    spread over a 1 m x 0.8 m region."""
    data = toml_data(SIDE)
    w = data["workpieces"]["hub"]
    w["footprint"] = [
        [0.05 * math.cos(2 * math.pi * k / 64), 0.05 * math.sin(2 * math.pi * k / 64)]
        for k in range(64)
    ]
    rng = np.random.default_rng(11)
    centres = rng.uniform([0.0, -0.4], [1.0, 0.4], size=(n_keep, 2))
    w["placement"]["region"] = [[-0.05, -0.45], [1.05, -0.45], [1.05, 0.45], [-0.05, 0.45]]
    w["placement"]["keep_outs"] = [
        [
            [
                float(cx + 0.002 * math.cos(math.pi * k / 4)),
                float(cy + 0.002 * math.sin(k / 4 * math.pi)),
            ]
            for k in range(8)
        ]
        for cx, cy in centres
    ]
    w["x"], w["y"] = 0.3191, -0.0348
    return build_fixture_model(problem_from(data, SIDE))


def test_gaps_of_many_origins_are_the_all_pairs_ones_near_each_origin(monkeypatch):
    """_keep_out_gaps of 400 origins among 400 keep-outs: the same numbers as every
    origin against every piece near any of them (pieces beyond the reach of an origin at
    inf there), from a small share of those pairs."""
    model = _cluttered_model()
    keep = model.keep_outs
    assert len(keep) == 400
    gx, gy = np.meshgrid(np.linspace(0.0, 1.0, 20), np.linspace(-0.4, 0.4, 20))
    o = np.column_stack([gx.ravel(), gy.ravel()])
    th = np.linspace(-3.0, 3.0, len(o))
    clr = 0.003
    reach = model.footprint_radius + clr + KEEP_OUT_REACH_M
    idx = keep.near(o, reach)
    full = keep.polygon_gaps(_feet(model), o, th, idx)
    far = np.linalg.norm(o[:, None, :] - keep.centre[idx][None], axis=2) - keep.radius[idx]
    full[far > reach] = np.inf

    computed = []
    real = type(keep).polygon_gaps

    def counting(self, feet, oo, tt, ii):
        computed.append(len(np.atleast_2d(oo)) * len(ii))
        return real(self, feet, oo, tt, ii)

    monkeypatch.setattr(type(keep), "polygon_gaps", counting)
    got = _near_gaps(model, o, th, idx, reach)
    assert np.array_equal(got, full)
    assert sum(computed) < 0.1 * len(o) * len(idx), (sum(computed), len(o) * len(idx))
    assert int(np.isfinite(full).sum()) <= sum(computed)

    owners, gaps = _keep_out_gaps(model, o, th, clr)
    owners_ref, gaps_ref = keep.per_keep_out(full, idx)
    assert np.array_equal(owners, owners_ref) and np.array_equal(gaps, gaps_ref)
