"""The table picks of the weighted search (``planner.ik.kernels.scan_seeds``) against a
plain ranking: the pool of least cost by a stable sort, then the first distinct ones."""

from __future__ import annotations

import numpy as np
import pytest

from planner.ik import kernels as K
from planner.ik.seeds import SCAN_KEEP, SCAN_POOL, SCAN_SEP, scan_table


def _plain(Dq, Dp, Da, p, a, wp, wa, keep, sep, pool):
    cost = wp * np.sum((Dp - p) ** 2, axis=1) + wa * np.sum((Da - a) ** 2, axis=1)
    out = []
    for i in np.argsort(cost, kind="stable")[:pool]:
        if len(out) == keep:
            break
        if all(np.max(np.abs(Dq[i, :4] - q[:4])) >= sep for q in out):
            out.append(Dq[i])
    return np.array(out).reshape(-1, 5)


@pytest.mark.parametrize("name", ["so101", "koch"])
def test_picks_are_the_plain_ranking(request, name):
    Dq, Dp, Da = scan_table(request.getfixturevalue(name))
    rng = np.random.default_rng(3)
    for n in range(300):
        p = rng.uniform(-0.5, 0.5, 3)
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        wp, wa = 10.0 ** rng.uniform(-2, 6), 1.0
        keep, sep, pool = (SCAN_KEEP, SCAN_SEP, SCAN_POOL) if n % 3 else (7, 0.2, 40)
        got = K.scan_seeds(Dq, Dp, Da, p, a, wp, wa, keep, sep, pool)
        np.testing.assert_array_equal(got, _plain(Dq, Dp, Da, p, a, wp, wa, keep, sep, pool))
