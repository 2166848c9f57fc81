"""Compiled inner loops (numba) of the weighted IK: batched FK, the projected Newton solver
with the exact Hessian, the box-spread pass and the candidates' scoring.

The maths is the one of :mod:`planner.ik.solve`; the arm's chain travels as its (6, 4, 4)
joint-to-joint transforms ``A``.
"""

from __future__ import annotations

import math

import numpy as np

from planner.analytic.kernels import TWO_PI, band_distances, cross3, wrap_mid
from planner.jit import njit

_CACHE = True


@njit(cache=_CACHE)
def _frames(A, q, W):
    """The frames of the chain A (6, 4, 4) at q (5,), into rows 0..13 of W: the joint axes
    (rows 0..4), the joint origins (5..9), the tool rotation (10..12) and the tool point
    (13). (The running rotation and point are kept in locals: the same operations in the
    same order as R = R Rz(q_i) A_i+1. W is indexed directly: slicing it into views cost
    a fifth of the time of the whole.)"""
    r00, r01, r02 = A[0, 0, 0], A[0, 0, 1], A[0, 0, 2]
    r10, r11, r12 = A[0, 1, 0], A[0, 1, 1], A[0, 1, 2]
    r20, r21, r22 = A[0, 2, 0], A[0, 2, 1], A[0, 2, 2]
    px, py, pz = A[0, 0, 3], A[0, 1, 3], A[0, 2, 3]
    cq0, cq1, cq2, cq3, cq4 = (
        math.cos(q[0]),
        math.cos(q[1]),
        math.cos(q[2]),
        math.cos(q[3]),
        math.cos(q[4]),
    )
    sq0, sq1, sq2, sq3, sq4 = (
        math.sin(q[0]),
        math.sin(q[1]),
        math.sin(q[2]),
        math.sin(q[3]),
        math.sin(q[4]),
    )
    for i in range(5):
        if i == 0:
            c, s = cq0, sq0
        elif i == 1:
            c, s = cq1, sq1
        elif i == 2:
            c, s = cq2, sq2
        elif i == 3:
            c, s = cq3, sq3
        else:
            c, s = cq4, sq4
        r00, r01 = c * r00 + s * r01, c * r01 - s * r00
        r10, r11 = c * r10 + s * r11, c * r11 - s * r10
        r20, r21 = c * r20 + s * r21, c * r21 - s * r20
        W[i, 0], W[i, 1], W[i, 2] = r02, r12, r22
        W[5 + i, 0], W[5 + i, 1], W[5 + i, 2] = px, py, pz
        t0, t1, t2 = A[i + 1, 0, 3], A[i + 1, 1, 3], A[i + 1, 2, 3]
        px += r00 * t0 + r01 * t1 + r02 * t2
        py += r10 * t0 + r11 * t1 + r12 * t2
        pz += r20 * t0 + r21 * t1 + r22 * t2
        b00, b01, b02 = A[i + 1, 0, 0], A[i + 1, 0, 1], A[i + 1, 0, 2]
        b10, b11, b12 = A[i + 1, 1, 0], A[i + 1, 1, 1], A[i + 1, 1, 2]
        b20, b21, b22 = A[i + 1, 2, 0], A[i + 1, 2, 1], A[i + 1, 2, 2]
        r00, r01, r02 = (
            r00 * b00 + r01 * b10 + r02 * b20,
            r00 * b01 + r01 * b11 + r02 * b21,
            r00 * b02 + r01 * b12 + r02 * b22,
        )
        r10, r11, r12 = (
            r10 * b00 + r11 * b10 + r12 * b20,
            r10 * b01 + r11 * b11 + r12 * b21,
            r10 * b02 + r11 * b12 + r12 * b22,
        )
        r20, r21, r22 = (
            r20 * b00 + r21 * b10 + r22 * b20,
            r20 * b01 + r21 * b11 + r22 * b21,
            r20 * b02 + r21 * b12 + r22 * b22,
        )
    W[10, 0], W[10, 1], W[10, 2] = r00, r01, r02
    W[11, 0], W[11, 1], W[11, 2] = r10, r11, r12
    W[12, 0], W[12, 1], W[12, 2] = r20, r21, r22
    W[13, 0], W[13, 1], W[13, 2] = px, py, pz


@njit(cache=_CACHE)
def _terms(A, q, ps, as_, xs, wp, wa, wr, g, H, want_h, work):
    """Cost; gradient g (5,) and exact Hessian H (5, 5) when want_h. work: (40, 3)
    scratch."""
    _frames(A, q, work)
    return _terms_at_frames(ps, as_, xs, wp, wa, wr, g, H, want_h, work)


@njit(cache=_CACHE)
def nearest_member(ax, ay, az, band):
    """The member of a band of axes nearest the unit axis a, and whether a is inside the
    band (then the member is a itself). band (8,): the centre c (3), the angles lo, hi
    [rad] about it, and a unit vector across c (the side taken when a lies on c's line).
    (:meth:`planner.approach.ApproachSet.nearest`, compiled.)"""
    cx, cy, cz, lo, hi = band[0], band[1], band[2], band[3], band[4]
    dot = ax * cx + ay * cy + az * cz
    kx, ky, kz = cross3(ax, ay, az, cx, cy, cz)
    phi = math.atan2(math.sqrt(kx * kx + ky * ky + kz * kz), dot)
    if lo <= phi <= hi:
        return ax, ay, az, True
    t = min(max(phi, lo), hi)
    sx, sy, sz = ax - dot * cx, ay - dot * cy, az - dot * cz
    n = math.sqrt(sx * sx + sy * sy + sz * sz)
    if n < 1e-12:
        sx, sy, sz = band[5], band[6], band[7]
    else:
        sx, sy, sz = sx / n, sy / n, sz / n
    c, s = math.cos(t), math.sin(t)
    return c * cx + s * sx, c * cy + s * sy, c * cz + s * sz, False


@njit(cache=_CACHE)
def _terms_at_frames(ps, as_, xs, wp, wa, wr, g, H, want_h, work):
    """_terms with the frames of q already in work[0:14] (from _frames); rows 17..31 of
    work receive the Jacobian. as_: the target axis (3,), or a band of axes (8, see
    nearest_member): its member nearest the tool axis is then the target, and the
    derivatives are those at that member held fixed, which for the gradient are the true
    cost's (the member is the nearest: its own motion changes the distance only to second
    order)."""
    p0, p1, p2 = work[13, 0] - ps[0], work[13, 1] - ps[1], work[13, 2] - ps[2]
    band = False  # the band's own derivatives (below) replace the fixed member's
    k1 = k2 = 0.0
    if as_.shape[0] > 3:  # a band of axes: the member nearest the tool axis is the target
        m0, m1, m2, inside = nearest_member(work[10, 2], work[11, 2], work[12, 2], as_)
        if inside:  # the approach term is zero, and so are its derivatives
            wa = 0.0
        e0, e1, e2 = work[10, 2] - m0, work[11, 2] - m1, work[12, 2] - m2
        if not inside and want_h:
            # outside: the term is w_a (2 - 2 cos(phi - h)), phi the angle to the centre c
            # and h the band's nearest edge; with u = a . c = cos phi its gradient is
            # k1 du and its Hessian k2 du du^T + k1 d2u (the fixed member's Hessian
            # missed the band's curvature: Newton crawled along the band's edge)
            dot = work[10, 2] * as_[0] + work[11, 2] * as_[1] + work[12, 2] * as_[2]
            kx, ky, kz = cross3(work[10, 2], work[11, 2], work[12, 2], as_[0], as_[1], as_[2])
            sphi = math.sqrt(kx * kx + ky * ky + kz * kz)
            if sphi > 1e-9:  # on the centre's line the edge is every way alike: no Hessian
                phi = math.atan2(sphi, dot)
                h = min(max(phi, as_[3]), as_[4])
                sd, cd = math.sin(phi - h), math.cos(phi - h)
                k1 = -2.0 * wa * sd / sphi
                k2 = 2.0 * wa * (cd / (sphi * sphi) - sd * math.cos(phi) / (sphi * sphi * sphi))
                band = True
    else:
        e0, e1, e2 = work[10, 2] - as_[0], work[11, 2] - as_[1], work[12, 2] - as_[2]
    x0, x1, x2 = work[10, 0] - xs[0], work[11, 0] - xs[1], work[12, 0] - xs[2]
    cost = wp * (p0 * p0 + p1 * p1 + p2 * p2) + wa * (e0 * e0 + e1 * e1 + e2 * e2)
    if wr > 0:
        cost += wr * (x0 * x0 + x1 * x1 + x2 * x2)
    if not want_h:
        return cost
    # rows 17 + t * 5 + i of work: d(vector t)/dq_i (the Jacobian), the vectors being the
    # tool point, the axis and the jaw direction. The gradient and the upper triangle of
    # the Hessian are summed term by term in locals (the same sums in the same order as
    # adding into g and H).
    three = wr > 0
    tx, ty, tz = work[13, 0], work[13, 1], work[13, 2]
    ax, ay, az = work[10, 2], work[11, 2], work[12, 2]
    jx, jy, jz = work[10, 0], work[11, 0], work[12, 0]
    for i in range(5):
        z0, z1, z2 = work[i, 0], work[i, 1], work[i, 2]
        dx, dy, dz = tx - work[5 + i, 0], ty - work[5 + i, 1], tz - work[5 + i, 2]
        work[17 + i, 0], work[17 + i, 1], work[17 + i, 2] = cross3(z0, z1, z2, dx, dy, dz)
        work[22 + i, 0], work[22 + i, 1], work[22 + i, 2] = cross3(z0, z1, z2, ax, ay, az)
        if three:
            work[27 + i, 0], work[27 + i, 1], work[27 + i, 2] = cross3(z0, z1, z2, jx, jy, jz)
    w0, w1, w2 = 2.0 * wp, (0.0 if band else 2.0 * wa), 2.0 * wr
    for i in range(5):
        z0, z1, z2 = work[i, 0], work[i, 1], work[i, 2]
        a00, a01, a02 = work[17 + i, 0], work[17 + i, 1], work[17 + i, 2]
        a10, a11, a12 = work[22 + i, 0], work[22 + i, 1], work[22 + i, 2]
        # (r x z_i) . J_j for j >= i: the second-order part
        c00, c01, c02 = cross3(p0, p1, p2, z0, z1, z2)
        c10, c11, c12 = cross3(e0, e1, e2, z0, z1, z2)
        gi = 0.0
        gi += w0 * (a00 * p0 + a01 * p1 + a02 * p2)
        gi += w1 * (a10 * e0 + a11 * e1 + a12 * e2)
        a20 = a21 = a22 = c20 = c21 = c22 = 0.0
        if three:
            a20, a21, a22 = work[27 + i, 0], work[27 + i, 1], work[27 + i, 2]
            c20, c21, c22 = cross3(x0, x1, x2, z0, z1, z2)
            gi += w2 * (a20 * x0 + a21 * x1 + a22 * x2)
        g[i] = gi
        for j in range(i, 5):
            b0, b1, b2 = work[17 + j, 0], work[17 + j, 1], work[17 + j, 2]
            h = 0.0
            h += w0 * (a00 * b0 + a01 * b1 + a02 * b2)
            h += w0 * (c00 * b0 + c01 * b1 + c02 * b2)
            b0, b1, b2 = work[22 + j, 0], work[22 + j, 1], work[22 + j, 2]
            h += w1 * (a10 * b0 + a11 * b1 + a12 * b2)
            h += w1 * (c10 * b0 + c11 * b1 + c12 * b2)
            if three:
                b0, b1, b2 = work[27 + j, 0], work[27 + j, 1], work[27 + j, 2]
                h += w2 * (a20 * b0 + a21 * b1 + a22 * b2)
                h += w2 * (c20 * b0 + c21 * b1 + c22 * b2)
            H[i, j] = h
    if band:
        cx, cy, cz = as_[0], as_[1], as_[2]
        for i in range(5):  # du_i = (z_i x a) . c, into work[32 + i, 0]
            work[32 + i, 0] = work[22 + i, 0] * cx + work[22 + i, 1] * cy + work[22 + i, 2] * cz
        for i in range(5):
            g[i] += k1 * work[32 + i, 0]
            # d2u_ij = c . (z_i x (z_j x a)) = (c x z_i) . (z_j x a), j >= i
            r0, r1, r2 = cross3(cx, cy, cz, work[i, 0], work[i, 1], work[i, 2])
            for j in range(i, 5):
                d2 = r0 * work[22 + j, 0] + r1 * work[22 + j, 1] + r2 * work[22 + j, 2]
                H[i, j] += k2 * work[32 + i, 0] * work[32 + j, 0] + k1 * d2
    for i in range(5):
        for j in range(i):
            H[i, j] = H[j, i]
    return cost


@njit(cache=_CACHE)
def _pgrad_max(g, q, lo, hi):
    m = 0.0
    for i in range(5):
        if (q[i] <= lo[i] + 1e-9 and g[i] > 0) or (q[i] >= hi[i] - 1e-9 and g[i] < 0):
            continue
        m = max(m, abs(g[i]))
    return m


@njit(cache=_CACHE)
def _factor_spd(H, shift, L, w):
    """Cholesky factor of H + shift I (5, 5) into L. Returns -inf where it is positive
    definite; else a lower bound on the shift it needs (w: (5,) scratch).

    The bound: where the factorisation stops at pivot i (its Schur complement ``acc`` <=
    0), the vector v = (-B11^-1 b, 1) of the leading block [[B11, b], [b^T, c]] has
    v^T (H + shift I) v = acc, so H + s I is not positive definite for any s <= shift -
    acc / |v|^2."""
    n = 5
    for i in range(n):
        for j in range(i + 1):
            acc = H[i, j] + (shift if i == j else 0.0)
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                if acc <= 0.0:
                    # w = B11^-1 b = L11^-T y, y = L[i, :i] (row i of the factor so far)
                    vv = 1.0
                    for k in range(i - 1, -1, -1):
                        t = L[i, k]
                        for m in range(k + 1, i):
                            t -= L[m, k] * w[m]
                        w[k] = t / L[k, k]
                        vv += w[k] * w[k]
                    return shift - acc / vv
                L[i, i] = math.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    return -math.inf


@njit(cache=_CACHE)
def _solve_factored(L, rhs, x):
    """Solve L L^T x = rhs (L from _factor_spd)."""
    n = 5
    for i in range(n):  # forward
        acc = rhs[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):  # backward
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]


@njit(cache=_CACHE)
def _above(s0, need):
    """The least k >= 0 with s0 2**k > need (s0 > 0); 0 for a need that is not a number
    or too large for a power of two above it (the caller then counts up from 0)."""
    if not s0 <= need <= 1e300:  # also for need = -inf, inf or nan
        return 0
    k = max(1, int(math.floor(math.log2(need / s0))))
    while math.ldexp(s0, k - 1) > need:  # the logarithm's rounding, either way
        k -= 1
    while not math.ldexp(s0, k) > need:
        k += 1
    return k


@njit(cache=_CACHE)
def _least_shift(H, rhs, s0, L, x, need):
    """The least s0 * 2**k (k >= 0) for which H + s I is positive definite (by Cholesky),
    with (H + s I) x = rhs solved at it; returns s. ``need``: a shift H + s I is known to
    need (-inf: none known).

    Each failed factorisation bounds the shift from below (_factor_spd), and the next try
    is the least s0 2**k above that bound: every smaller k is known to fail, so this is
    the shift of trying k = 0, 1, 2, ... in turn, found in about two tries (a bisection
    below Gershgorin's bound took about six)."""
    k = _above(s0, need)
    for _ in range(64):
        s = math.ldexp(s0, k)
        need = _factor_spd(H, s, L, x)
        if need == -math.inf:
            _solve_factored(L, rhs, x)
            return s
        if not need < math.inf:  # an overflowed bound (a hostile Hessian): keep doubling
            break
        k = max(k + 1, _above(s0, need))
    # not reached on finite matrices (the bound at least doubles the shift every try):
    # keep doubling
    while _factor_spd(H, math.ldexp(s0, k), L, x) > -math.inf:
        k += 1
    _solve_factored(L, rhs, x)
    return math.ldexp(s0, k)


@njit(cache=_CACHE)
def newton_workspace():
    """Scratch space for newton_ws: work (40, 3), six vectors (5,) and four matrices (5,
    5), each an array of its own (a view taken on every call is an atomic reference
    count, a few per cent of the weighted solve's time)."""
    return (
        np.empty((40, 3)),
        np.empty(5),
        np.empty(5),
        np.empty(5),
        np.empty(5),
        np.empty(5),
        np.empty(5),
        np.empty((5, 5)),
        np.empty((5, 5)),
        np.empty((5, 5)),
        np.empty((5, 5)),
    )


@njit(cache=_CACHE)
def newton_ws(A, lo, hi, Q_in, i_in, ps, as_, xs, wp, wa, wr, iters, kkt_tol, Q_out, i_out, ws):
    """Projected Newton (exact Hessian, shifted Cholesky, backtracking) from row i_in of
    Q_in; writes the answer into row i_out of Q_out and returns (cost, scaled optimality
    residual). ws: a newton_workspace(). (Rows by index, not views: see
    newton_workspace.)"""
    work, q, g, gt, trial, rhs, d, H, Ht, Hf, L = ws
    for i in range(5):
        q[i] = min(hi[i], max(lo[i], Q_in[i_in, i]))
    scale = wp + wa + wr
    cost = _terms(A, q, ps, as_, xs, wp, wa, wr, g, H, True, work)
    ct = cost
    last_shift = 0.0
    for _ in range(iters):
        if _pgrad_max(g, q, lo, hi) / scale < kkt_tol:
            break
        free = 0  # bit i: joint i is free (not held at a limit by its gradient)
        for i in range(5):
            if not ((q[i] <= lo[i] + 1e-9 and g[i] > 0) or (q[i] >= hi[i] - 1e-9 and g[i] < 0)):
                free |= 1 << i
        for i in range(5):
            free_i = (free >> i) & 1 == 1
            rhs[i] = -g[i] if free_i else 0.0
            for j in range(5):
                both = free_i and (free >> j) & 1 == 1
                Hf[i, j] = H[i, j] if both else (1.0 if i == j else 0.0)
        # the smallest shift (doubling) that makes the free Hessian positive definite,
        # the search started from an eighth of the last one (the Hessian changes little
        # from one step to the next: it was ~13 Cholesky tries per step from far seeds)
        shift = 0.0
        need = _factor_spd(Hf, 0.0, L, d)
        if need == -math.inf:
            _solve_factored(L, rhs, d)
        else:
            shift = _least_shift(Hf, rhs, max(last_shift / 8.0, 1e-8 * scale), L, d, need)
        last_shift = shift
        t = 1.0
        accepted = False
        full = False
        moved = 0.0
        for _ls in range(40):
            dec = 0.0
            moved = 0.0
            for i in range(5):
                trial[i] = min(hi[i], max(lo[i], q[i] + t * d[i]))
                dec += g[i] * (trial[i] - q[i])
                moved = max(moved, abs(trial[i] - q[i]))
            # the full step is usually taken: its gradient and Hessian come with it, from
            # the frames the cost was measured on (nothing else writes work in between)
            full = _ls == 0
            ct = _terms(A, trial, ps, as_, xs, wp, wa, wr, gt, Ht, False, work)
            if ct <= cost + 1e-4 * dec + 1e-15 * scale:
                accepted = True
                if full:
                    ct = _terms_at_frames(ps, as_, xs, wp, wa, wr, gt, Ht, True, work)
                break
            t *= 0.5
        if not accepted or moved < 1e-15:
            break
        for i in range(5):
            q[i] = trial[i]
        if full:
            cost = ct
            for i in range(5):
                g[i] = gt[i]
                for j in range(5):
                    H[i, j] = Ht[i, j]
        else:  # work still holds the frames of the accepted trial, now q
            cost = _terms_at_frames(ps, as_, xs, wp, wa, wr, g, H, True, work)
    for i in range(5):
        Q_out[i_out, i] = q[i]
    return cost, _pgrad_max(g, q, lo, hi) / scale


@njit(cache=_CACHE)
def newton_many(A, lo, hi, Q, PS, AS, XS, wp, wa, wr, iters, kkt_tol):
    """newton for every row of Q (B, 5) with per-row targets (B, 3)."""
    B = Q.shape[0]
    out = np.empty((B, 5))
    cost = np.empty(B)
    kkt = np.empty(B)
    ws = newton_workspace()
    for b in range(B):
        c, k = newton_ws(
            A, lo, hi, Q, b, PS[b], AS[b], XS[b], wp, wa, wr, iters, kkt_tol, out, b, ws
        )
        cost[b], kkt[b] = c, k
    return out, cost, kkt


@njit(cache=_CACHE)
def weighted_seeds(
    A,
    lo,
    hi,
    S,
    Bx,
    nb,
    Dq,
    Dp,
    Da,
    scan_keep,
    scan_sep,
    scan_pool,
    ps,
    as_,
    xs,
    wp,
    wa,
    wr,
    box_steps,
    box_keep,
    iters,
    kkt_tol,
    zero_cost,
):
    """The weighted IK's Newton stage for one target and one axis: the seeds S (n, 5)
    solved to the end; box_steps Newton steps from every box seed (the nb rows of Bx, then
    the scan_keep picks of the table (Dq, Dp, Da) written after them, :func:`scan_seeds`),
    the box_keep of lowest cost then solved to the end; then three more from the best of
    all those with its roll at either limit and half a turn away. Returns the
    configurations (n + keep + 3, 5), their costs and scaled optimality residuals, the
    seeds S first.

    The cost is never below 0, so an answer from S of cost <= zero_cost is the global
    minimum to within zero_cost: the table's picks, the box seeds and the roll turns are
    then skipped and the n answers of S alone returned."""
    ws = newton_workspace()
    n = S.shape[0]
    size = n + min(box_keep, nb + scan_keep) + 3  # the most rows the answer can have
    out = np.empty((size, 5))
    cost = np.empty(size)
    kkt = np.empty(size)
    best = math.inf
    for b in range(n):
        cost[b], kkt[b] = newton_ws(
            A, lo, hi, S, b, ps, as_, xs, wp, wa, wr, iters, kkt_tol, out, b, ws
        )
        best = min(best, cost[b])
    if n > 0 and best <= zero_cost:
        return out[:n], cost[:n], kkt[:n]
    picks = scan_seeds(Dq, Dp, Da, ps, as_, wp, wa, scan_keep, scan_sep, scan_pool)
    for r in range(picks.shape[0]):
        for c in range(5):
            Bx[nb + r, c] = picks[r, c]
    m = nb + picks.shape[0]
    keep = min(box_keep, m)
    m2 = n + keep
    Qb = np.empty((m, 5))
    cb = np.empty(m)
    for b in range(m):
        cb[b], _ = newton_ws(
            A, lo, hi, Bx, b, ps, as_, xs, wp, wa, wr, box_steps, kkt_tol, Qb, b, ws
        )
    order = np.argsort(cb, kind="mergesort")  # stable: ties keep the seeds' order
    for b in range(n, m2):
        cost[b], kkt[b] = newton_ws(
            A, lo, hi, Qb, order[b - n], ps, as_, xs, wp, wa, wr, iters, kkt_tol, out, b, ws
        )
    # the roll of the best answer turned to each end of its range and by half a turn:
    # wrist_roll only swings the tool point's small offset about the roll axis, so the
    # cost in it has a second minimum no seed may be near (both ends of a 320 deg range
    # were minima, 0.002 apart, in one of 900 random problems)
    j = 0
    for b in range(1, m2):
        if cost[b] < cost[j]:
            j = b
    src = np.empty((1, 5))
    for t in range(3):
        for i in range(5):
            src[0, i] = out[j, i] if m2 > 0 else 0.5 * (lo[i] + hi[i])
        if t == 0:
            src[0, 4] = lo[4]
        elif t == 1:
            src[0, 4] = hi[4]
        else:
            src[0, 4] = wrap_mid(src[0, 4] + math.pi, lo[4], hi[4])
        cost[m2 + t], kkt[m2 + t] = newton_ws(
            A, lo, hi, src, 0, ps, as_, xs, wp, wa, wr, iters, kkt_tol, out, m2 + t, ws
        )
    return out[: m2 + 3], cost[: m2 + 3], kkt[: m2 + 3]


@njit(cache=_CACHE)
def tool_point_axis(A, Q):
    """Tool points (B, 3), tool (approach) axes (B, 3) and jaw directions (tool x, (B, 3))
    for configurations Q (B, 5)."""
    B = Q.shape[0]
    pos = np.empty((B, 3))
    axis = np.empty((B, 3))
    jaw = np.empty((B, 3))
    work = np.empty((14, 3))
    for b in range(B):
        _frames(A, Q[b], work)
        for k in range(3):
            pos[b, k] = work[13, k]
            axis[b, k] = work[10 + k, 2]
            jaw[b, k] = work[10 + k, 0]
    return pos, axis, jaw


@njit(cache=_CACHE)
def pick_weighted(A, Q, p, cx, cy, cz, blo, bhi, wp, wa, xs, wr):
    """Score candidate configurations Q (N, 5) of the weighted problem for the target p,
    the approach band (centre c, angles blo..bhi) and the jaw direction xs with weight wr:
    the true cost w_p |p(q) - p|^2 + w_a (2 - 2 cos d(q)) + w_r |x(q) - xs|^2, d the angle
    to the band, x the tool x axis. Returns (j, pos, axes, jaws, dist): the first
    candidate of least cost, the tool points, axes and jaw directions (N, 3) and the
    distances d (N,)."""
    pos, axes, jaws = tool_point_axis(A, Q)
    N = Q.shape[0]
    dist = band_distances(axes, cx, cy, cz, blo, bhi)
    best = math.inf
    j = 0
    for i in range(N):
        dx, dy, dz = pos[i, 0] - p[0], pos[i, 1] - p[1], pos[i, 2] - p[2]
        r2 = dx * dx + dy * dy + dz * dz
        c = wp * r2 + wa * (2.0 - 2.0 * math.cos(dist[i]))
        if wr > 0:
            ex, ey, ez = jaws[i, 0] - xs[0], jaws[i, 1] - xs[1], jaws[i, 2] - xs[2]
            c += wr * (ex * ex + ey * ey + ez * ez)
        if c < best:
            best, j = c, i
    return j, pos, axes, jaws, dist


@njit(cache=_CACHE)
def aimed_pan(pans, azimuth, target):
    """The first of pans whose azimuth is closest to the angle target (wrapped)."""
    best = math.inf
    k = 0
    for i in range(pans.shape[0]):
        x = azimuth[i] - target + math.pi
        d = abs(x - TWO_PI * math.floor(x / TWO_PI) - math.pi)
        if d < best:
            best, k = d, i
    return pans[k]


@njit(cache=_CACHE)
def scan_seeds(Dq, Dp, Da, ps, as_, wp, wa, keep, sep, pool):
    """Seeds from a table of configurations Dq (N, 5) with their tool points Dp and axes Da
    (N, 3): the ``pool`` of least weighted cost w_p |p - ps|^2 + w_a |a - as_|^2 in order,
    and of those the first ``keep`` that differ from every one kept before by at least
    ``sep`` [rad] in some flex or pan joint (roll is left out: it barely moves the tool).
    Returns (k, 5), k <= keep."""
    N = Dq.shape[0]
    cost = np.empty(N)
    px, py, pz, ax, ay, az = ps[0], ps[1], ps[2], as_[0], as_[1], as_[2]
    for i in range(N):
        dx, dy, dz = Dp[i, 0] - px, Dp[i, 1] - py, Dp[i, 2] - pz
        ex, ey, ez = Da[i, 0] - ax, Da[i, 1] - ay, Da[i, 2] - az
        cost[i] = wp * (dx * dx + dy * dy + dz * dz) + wa * (ex * ex + ey * ey + ez * ez)
    # An upper bound on the pool-th least cost: the largest of the least costs of pool
    # disjoint blocks of rows (each block holds a cost at most that). Rows above it are
    # never in the pool, so the ranking in row order below skips them: the same pool, in
    # the same order (ties by row), for a fraction of the insertions.
    bound = math.inf
    size = N // pool if pool > 0 else 0
    if size > 0:
        bound = -math.inf
        for b in range(pool):
            m = math.inf
            for i in range(b * size, (b + 1) * size):
                m = min(m, cost[i])
            bound = max(bound, m)
    best_c = np.full(pool, math.inf)
    best_i = np.zeros(pool, dtype=np.int64)
    for i in range(N):
        c = cost[i]
        if c <= bound and c < best_c[pool - 1]:
            j = pool - 1
            while j > 0 and best_c[j - 1] > c:
                best_c[j], best_i[j] = best_c[j - 1], best_i[j - 1]
                j -= 1
            best_c[j], best_i[j] = c, i
    out = np.empty((keep, 5))
    k = 0
    for m in range(pool):
        if k == keep or best_c[m] == math.inf:
            break
        i = best_i[m]
        distinct = True
        for t in range(k):
            d = 0.0
            for j in range(4):
                d = max(d, abs(Dq[i, j] - out[t, j]))
            if d < sep:
                distinct = False
                break
        if distinct:
            for j in range(5):
                out[k, j] = Dq[i, j]
            k += 1
    return out[:k]


@njit(cache=_CACHE)
def weighted_batch(
    A,
    lo,
    hi,
    P,
    AX,
    XS,
    WR,
    wp,
    wa,
    S,
    nS,
    offsets,
    box,
    aim_first,
    aim_count,
    pans,
    azimuth,
    pan_pt,
    flex,
    Dq,
    Dp,
    Da,
    box_steps,
    box_keep,
    iters,
    kkt_tol,
    zero_cost,
    scan_keep,
    scan_sep,
    scan_pool,
    Q_out,
    kkt_out,
    counts,
):
    """The weighted IK's Newton stage (:func:`weighted_seeds`) for many targets P (N, 3),
    each with its own axis AX (N, 3), jaw XS (N, 3) and jaw weight WR (N,).

    Target i starts from its exact-position seeds S[i, :nS[i]] (nS[i] = 0: out of reach,
    the flex spread ``flex`` aimed at it instead), the box spread ``box`` with rows
    aim_first .. aim_first + aim_count - 1 aimed at it, and the scan_keep picks of the
    table (Dq, Dp, Da) (:func:`scan_seeds`). The aimed pan is the one of ``pans`` whose
    azimuth (``azimuth``, about the pan point ``pan_pt``) is closest to the target's. Its
    answers go to rows offsets[i] .. of Q_out (M, 5) and kkt_out (M,) (the scaled
    optimality residuals), as many as weighted_seeds returns (at most offsets[i + 1] -
    offsets[i]; their number goes to counts[i])."""
    N = P.shape[0]
    nb = box.shape[0]
    nf = flex.shape[0]
    bx = np.empty((nb + scan_keep, 5))
    spread = np.empty((nf, 5))
    mid4 = 0.5 * (lo[4] + hi[4])
    for i in range(N):
        p = P[i]
        ap = aimed_pan(pans, azimuth, math.atan2(p[1] - pan_pt[1], p[0] - pan_pt[0]))
        for r in range(nb):
            for c in range(5):
                bx[r, c] = box[r, c]
        for r in range(aim_first, aim_first + aim_count):
            bx[r, 0] = ap
        if nS[i] > 0:
            seeds = S[i, : nS[i]]
        else:
            for r in range(nf):
                spread[r, 0] = ap
                spread[r, 1], spread[r, 2], spread[r, 3] = flex[r, 0], flex[r, 1], flex[r, 2]
                spread[r, 4] = mid4
            seeds = spread
        out, _, kkt = weighted_seeds(
            A,
            lo,
            hi,
            seeds,
            bx,
            nb,
            Dq,
            Dp,
            Da,
            scan_keep,
            scan_sep,
            scan_pool,
            p,
            AX[i],
            XS[i],
            wp,
            wa,
            WR[i],
            box_steps,
            box_keep,
            iters,
            kkt_tol,
            zero_cost,
        )
        o = offsets[i]
        counts[i] = out.shape[0]
        for r in range(out.shape[0]):
            kkt_out[o + r] = kkt[r]
            for c in range(5):
                Q_out[o + r, c] = out[r, c]


@njit(cache=_CACHE)
def pick_batch(A, Q, offsets, P, C, blo, bhi, wp, wa, XS, WR):
    """:func:`pick_weighted` for many targets: the candidates of target i are the rows
    offsets[i] .. offsets[i + 1] - 1 of Q (M, 5), its band has centre C[i] and angles
    blo[i] .. bhi[i], its jaw direction XS[i] has weight WR[i]. Returns (J, pos, axes,
    jaws, dist): the row (index into Q) of least cost per target, and the tool points,
    axes, jaw directions (M, 3) and band distances (M,) of every row."""
    N = P.shape[0]
    M = Q.shape[0]
    pos = np.empty((M, 3))
    axes = np.empty((M, 3))
    jaws = np.empty((M, 3))
    dist = np.empty(M)
    J = np.empty(N, dtype=np.int64)
    for i in range(N):
        o0, o1 = offsets[i], offsets[i + 1]
        j, ps, ax, jw, d = pick_weighted(
            A, Q[o0:o1], P[i], C[i, 0], C[i, 1], C[i, 2], blo[i], bhi[i], wp, wa, XS[i], WR[i]
        )
        for r in range(o1 - o0):
            dist[o0 + r] = d[r]
            for c in range(3):
                pos[o0 + r, c] = ps[r, c]
                axes[o0 + r, c] = ax[r, c]
                jaws[o0 + r, c] = jw[r, c]
        J[i] = o0 + j
    return J, pos, axes, jaws, dist


# -------------------------------------------------------------- batched analytic IK
