"""Compiled inner loops (numba) of the analytic structure and the exact-approach analysis.

The maths is the one described in :mod:`planner.analytic.planar` and :mod:`planner.approach`; these kernels evaluate it one scalar at a time so that the per-query
work (a few hundred evaluations of the closed-form planar solve) costs microseconds
instead of the overhead of hundreds of small numpy calls. The arm's constants travel as
one flat float64 array built by :func:`pack_arm`.
"""

from __future__ import annotations

import math

import numpy as np

from planner.jit import njit

_CACHE = True
TWO_PI = 2.0 * math.pi
# Least lateral reach [m] wrist_roll is taken to give. An arm whose tool point lies on the
# roll axis has none: the pan angles that reach a point laterally are then single angles,
# whose zero-width intervals were dropped, so every target came out unreachable.
_AMP_MIN = 1e-12

_TWO_OVER_PI2 = 2.0 / math.pi**2
_COINCIDENT = 1e-6  # [rad] roots of a circle this close may hold a feasible beta alone

# layout of the packed constants
_R0, _T0, _A1IR, _A1IT, _A1R = 0, 9, 12, 21, 24
_U, _V, _W, _M, _T5, _B5 = 33, 36, 39, 42, 51, 54
_S2, _S3, _LO, _HI = 57, 58, 59, 64
_K0, _KC, _KS, _UVZ = 69, 70, 71, 72
_L2, _INV2, _DELTA = 73, 74, 75
_H0, _HC, _HS = 76, 77, 78
_AMP, _KPH = 79, 80  # the roll sinusoid's amplitude (at least _AMP_MIN) and phase
_LIM = 81  # 21 constants of the limit roots on a circle (see _limit_constants)
_SIZE = 102


def pack_arm(arm) -> np.ndarray:
    """The constants of a :class:`planner.analytic.PlanarArm` as one float64 array."""
    C = np.zeros(_SIZE)
    C[_R0 : _R0 + 9] = arm.A0[:3, :3].reshape(-1)
    C[_T0 : _T0 + 3] = arm.A0[:3, 3]
    C[_A1IR : _A1IR + 9] = arm.A1inv[:3, :3].reshape(-1)
    C[_A1IT : _A1IT + 3] = arm.A1inv[:3, 3]
    C[_A1R : _A1R + 9] = arm.A1[:3, :3].reshape(-1)
    C[_U : _U + 3] = arm.u
    C[_V : _V + 3] = arm.v
    C[_W : _W + 3] = arm.w
    C[_M : _M + 9] = arm.M.reshape(-1)
    C[_T5 : _T5 + 3] = arm.t5
    C[_B5 : _B5 + 3] = arm.b5
    C[_S2], C[_S3] = arm.s2, arm.s3
    C[_LO : _LO + 5] = arm.lower
    C[_HI : _HI + 5] = arm.upper
    K0, Kc, Ks = arm.lateral_coeffs
    C[_K0], C[_KC], C[_KS] = K0, Kc, Ks
    C[_UVZ] = arm.u[2] + arm.v[2]
    k = arm._planar_constants
    C[_L2], C[_INV2], C[_DELTA] = k[0], k[1], k[2]
    C[_H0], C[_HC], C[_HS] = arm.axis_lateral_coeffs
    C[_AMP] = max(math.hypot(Kc, Ks), _AMP_MIN)
    C[_KPH] = math.atan2(Ks, Kc)
    _limit_constants(C)
    return C


# ------------------------------------------------------------------ planar building blocks


@njit(cache=_CACHE)
def pan_frame_point(C, px, py, pz):
    """A base-frame point in the pan joint's frame before its rotation: R0^T (p - t0)."""
    dx, dy, dz = px - C[_T0], py - C[_T0 + 1], pz - C[_T0 + 2]
    return (
        C[0] * dx + C[3] * dy + C[6] * dz,
        C[1] * dx + C[4] * dy + C[7] * dz,
        C[2] * dx + C[5] * dy + C[8] * dz,
    )


@njit(cache=_CACHE)
def j1_point(C, q0, px, py, pz):
    x, y, z = pan_frame_point(C, px, py, pz)
    c, s = math.cos(q0), math.sin(q0)
    xr, yr = c * x + s * y, -s * x + c * y
    b = _A1IR
    ox = C[b] * xr + C[b + 1] * yr + C[b + 2] * z + C[_A1IT]
    oy = C[b + 3] * xr + C[b + 4] * yr + C[b + 5] * z + C[_A1IT + 1]
    oz = C[b + 6] * xr + C[b + 7] * yr + C[b + 8] * z + C[_A1IT + 2]
    return ox, oy, oz


@njit(cache=_CACHE)
def j1_vector(C, q0, ax, ay, az):
    x = C[0] * ax + C[3] * ay + C[6] * az
    y = C[1] * ax + C[4] * ay + C[7] * az
    z = C[2] * ax + C[5] * ay + C[8] * az
    c, s = math.cos(q0), math.sin(q0)
    xr, yr = c * x + s * y, -s * x + c * y
    b = _A1IR
    return (
        C[b] * xr + C[b + 1] * yr + C[b + 2] * z,
        C[b + 3] * xr + C[b + 4] * yr + C[b + 5] * z,
        C[b + 6] * xr + C[b + 7] * yr + C[b + 8] * z,
    )


@njit(cache=_CACHE)
def plane_normal(C, q0):
    """Base-frame z axis of J1 (the arm plane's normal) at pan q0: R0 Rz(q0) A1r e_z."""
    return base_from_j1(C, q0, 0.0, 0.0, 1.0)


@njit(cache=_CACHE)
def m_rz(C, q4, base):
    """M Rz(q4) v for the constant vector v at C[base:base+3]."""
    c, s = math.cos(q4), math.sin(q4)
    x = c * C[base] - s * C[base + 1]
    y = s * C[base] + c * C[base + 1]
    z = C[base + 2]
    m = _M
    return (
        C[m] * x + C[m + 1] * y + C[m + 2] * z,
        C[m + 3] * x + C[m + 4] * y + C[m + 5] * z,
        C[m + 6] * x + C[m + 7] * y + C[m + 8] * z,
    )


@njit(cache=_CACHE)
def wrap_mid(x, lo, hi):
    """The representative of angle x nearest the middle of [lo, hi]."""
    mid = 0.5 * (lo + hi)
    y = x - mid + math.pi
    y = y - TWO_PI * math.floor(y / TWO_PI)
    return mid + y - math.pi


@njit(cache=_CACHE)
def _wrist(C, p1x, p1y, gx, gy, beta):
    """The two-link part of margins: (reach margin 1 - |cos|, the elbow angle acos, the
    wrist point's angle) for the wrist point W = p1 - Rz(beta) g."""
    cb, sb = math.cos(beta), math.sin(beta)
    Wx = p1x - (cb * gx - sb * gy)
    Wy = p1y - (sb * gx + cb * gy)
    c = (Wx * Wx + Wy * Wy - C[_L2]) * C[_INV2]
    return 1.0 - abs(c), math.acos(min(1.0, max(-1.0, c))), math.atan2(Wy, Wx)


@njit(cache=_CACHE)
def _joint_margin(C, i, q, out_q, e):
    """The limit margin of q1..q3's joint i at angle q (wrapped next to its range, into
    out_q[e, i])."""
    lo, hi = C[_LO + 1 + i], C[_HI + 1 + i]
    y = wrap_mid(q, lo, hi)
    out_q[e, i] = y
    return min(y - lo, hi - y)


@njit(cache=_CACHE)
def _branch_margin(C, real, acc, angW, beta, e, out_q, stop):
    """The limit margin of elbow branch e (at most ``real``); writes its q1..q3 into
    out_q[e]. Returns as soon as the margin is below ``stop`` (q2 first: it needs no
    trigonometry), then with some of out_q[e] unwritten; stop = -inf: the whole margin."""
    ux, uy, vx, vy = C[_U], C[_U + 1], C[_V], C[_V + 1]
    phi = (acc if e == 0 else -acc) - C[_DELTA]
    m = min(real, _joint_margin(C, 1, C[_S2] * phi, out_q, e))
    if m < stop:
        return m
    cp, sp = math.cos(phi), math.sin(phi)
    q1 = angW - math.atan2(uy + sp * vx + cp * vy, ux + cp * vx - sp * vy)
    m = min(m, _joint_margin(C, 0, q1, out_q, e))
    if m < stop:
        return m
    return min(m, _joint_margin(C, 2, C[_S3] * (beta - q1 - phi), out_q, e))


@njit(cache=_CACHE)
def margins(C, p1x, p1y, gx, gy, beta, out_q):
    """Limit margins of both elbow branches (>= 0 when real and inside limits); writes
    their q1..q3 into out_q (2, 3)."""
    real, acc, angW = _wrist(C, p1x, p1y, gx, gy, beta)
    best0 = _branch_margin(C, real, acc, angW, beta, 0, out_q, -math.inf)
    best1 = _branch_margin(C, real, acc, angW, beta, 1, out_q, -math.inf)
    return best0, best1


@njit(cache=_CACHE)
def band_dist(t, lo, hi):
    phi = math.acos(min(1.0, max(-1.0, t)))
    return max(0.0, max(lo - phi, phi - hi))


@njit(cache=_CACHE)
def _feasible(C, p1x, p1y, gx, gy, beta, scratch, tol):
    """max(margins(...)) >= tol, without the second branch when the first passes (both
    margins are at most the reach margin)."""
    real, acc, angW = _wrist(C, p1x, p1y, gx, gy, beta)
    if real < tol:
        return False
    if _branch_margin(C, real, acc, angW, beta, 0, scratch, tol) >= tol:
        return True
    return _branch_margin(C, real, acc, angW, beta, 1, scratch, tol) >= tol


@njit(cache=_CACHE)
def _insertion_sort(x, ia, ib, n):
    """Sort x[ia:ia + n] in place, ascending, x[ib:ib + n] along with it (for the few
    roots of a circle: a fifth of the time of ndarray.sort there; offsets, not views)."""
    for i in range(1, n):
        v, w = x[ia + i], x[ib + i]
        j = i
        while j > 0 and x[ia + j - 1] > v:
            x[ia + j] = x[ia + j - 1]
            x[ib + j] = x[ib + j - 1]
            j -= 1
        x[ia + j] = v
        x[ib + j] = w


@njit(cache=_CACHE)
def circle_workspace():
    """Scratch space for best_on_circle_ws: (2, 3) and (138,)."""
    return np.empty((2, 3)), np.empty(138)


@njit(cache=_CACHE)
def best_on_circle(C, px, py, pz, q0, q4, cx, cy, cz, lo, hi, slack):
    """Smallest distance to the band (lo, hi) about c over the feasible beta of one
    (pan, roll) circle; (inf, nan) when no beta is feasible. slack[0] collects the arcs'
    rounding (1e-12: their ends are nudged inside)."""
    scratch, work = circle_workspace()
    return best_on_circle_ws(C, px, py, pz, q0, q4, cx, cy, cz, lo, hi, slack, scratch, work)


@njit(cache=_CACHE)
def best_on_circle_ws(C, px, py, pz, q0, q4, cx, cy, cz, lo, hi, slack, scratch, work):
    """best_on_circle with its scratch space (circle_workspace()) given."""
    p1x, p1y, _ = j1_point(C, q0, px, py, pz)
    c1x, c1y, c1z = j1_vector(C, q0, cx, cy, cz)
    return _best_on_circle_j1(C, p1x, p1y, q4, c1x, c1y, c1z, lo, hi, slack, scratch, work)


@njit(cache=_CACHE)
def _best_on_circle_j1(C, p1x, p1y, q4, c1x, c1y, c1z, lo, hi, slack, scratch, work):
    """best_on_circle_ws with the point and the band's centre already in J1 (p1, c1)."""
    # work holds the candidates (0..5), the roots (6..45), their angles relative to b0
    # (46..85), their labels (86..125), the candidates relative to b0 (126..131) and
    # their cosines to the centre on the arc being walked (132..137), indexed in place
    # (a slice is a view, and each view an atomic reference count: `perf` put the
    # reference counts at about 8 % of the exact map)
    g0, g1, g2 = m_rz(C, q4, _T5)
    gx, gy = g0 + C[_W], g1 + C[_W + 1]
    # the two-link reach on the whole circle: |W| runs between ||p1| - |g|| and |p1| + |g|;
    # where every beta is out of it (with a margin above _feasible's tolerances) no beta is
    # feasible, and the roots need not be sought (out-of-reach targets: half the time of
    # the analysis went to such circles)
    rp, rg = math.hypot(p1x, p1y), math.hypot(gx, gy)
    if ((rp - rg) ** 2 - C[_L2]) * C[_INV2] > 1.0 + 1e-9 or ((rp + rg) ** 2 - C[_L2]) * C[
        _INV2
    ] < -1.0 - 1e-9:
        return math.inf, math.nan
    hx, hy, hz = m_rz(C, q4, _B5)
    Cc = c1z * hz
    P = c1x * hx + c1y * hy
    Q = c1y * hx - c1x * hy
    A = math.hypot(P, Q)
    b0 = math.atan2(Q, P)
    n = 2
    work[0], work[1] = b0, b0 + math.pi
    if A > 0.0:
        for edge in (lo, hi):
            if edge == lo and n > 2:
                break  # a single angle (lo == hi): its candidates are in already
            r = (math.cos(edge) - Cc) / A
            if abs(r) <= 1.0:
                a = math.acos(r)
                work[n] = b0 + a
                work[n + 1] = b0 - a
                n += 2
    # Where the band holds its centre (lo <= 0) the distance band_dist(t) falls as the
    # cosine t to the centre grows, so a point can beat the best so far only where its t
    # is above the best's: the comparisons are made on t first and the arccosine is taken
    # only for the points that pass (the same answers, the exact map about 7 % faster).
    # Elsewhere (a band about its centre) every distance is taken.
    mono = lo <= 0.0
    best = math.inf
    best_t = -math.inf
    best_b = math.nan
    t_free = -math.inf
    d_free = math.inf
    for i in range(n):
        # (the cosines of the first two, at 0 and about pi from b0, are 1 and -1 exactly)
        t = Cc + A if i == 0 else (Cc - A if i == 1 else Cc + A * math.cos(work[i] - b0))
        if mono:
            t_free = max(t_free, t)
            if t <= best_t:
                continue
        d = band_dist(t, lo, hi)
        d_free = min(d_free, d)
        if d < best and _feasible(C, p1x, p1y, gx, gy, work[i], scratch, 0.0):
            best, best_t, best_b = d, t, work[i]
    if mono:
        d_free = band_dist(t_free, lo, hi)
    if best <= d_free + 1e-15:
        return best, best_b  # the unconstrained best is feasible
    # The feasible arcs, exactly: every joint limit and the two-link reach turn into an
    # equation |X - Rz(beta) Y| = r in beta (closed form, up to two roots each), so the
    # feasibility of the circle changes only at those roots, and at each root only in the
    # bits of the equation's own joint and elbow branch (_flip). One full test (_status)
    # on the first arc that needs it gives every bit; walking round the circle, each root
    # flips its bits, and the walk starts again from a full test after a root whose flip
    # is not known (the reach). On a feasible arc the distance is smallest at an
    # unconstrained candidate inside it or at one of its ends. (Only what could beat the
    # best so far is tested for feasibility: the same answer.)
    nr = _limit_roots(C, p1x, p1y, gx, gy, work, 6)
    if nr == 0:
        return best, best_b  # feasibility is the same all round: the candidates decided
    for i in range(nr):
        x = work[6 + i] - b0
        work[46 + i] = x - TWO_PI * math.floor(x / TWO_PI)
    _insertion_sort(work, 46, 86, nr)
    # the unconstrained candidates relative to b0, in [0, 2 pi)
    for k in range(n):
        x = work[k] - b0
        work[126 + k] = x - TWO_PI * math.floor(x / TWO_PI)
    track = C[_LIM + 20] > 0.5
    known = False
    mask = 0
    for i in range(nr):
        s0 = work[46 + i]
        s1 = work[47 + i] if i + 1 < nr else work[46] + TWO_PI
        if known:
            f = _flip(C, p1x, p1y, gx, gy, b0 + s0, int(work[86 + i])) if track else -1
            if f < 0:
                known = False
            else:
                mask ^= f
        # a root can be feasible on its own: where the joints meet their limits together
        # (shoulder_lift, elbow_flex and wrist_flex all at a limit) the feasible set of the
        # circle is that one beta, between roots that coincide, so no arc holds it. Away
        # from every other root it cannot be: a constraint violated on both sides of it
        # is violated at it, unless that constraint has a root there too.
        prev = work[45 + i] if i > 0 else work[45 + nr] - TWO_PI
        if min(s0 - prev, s1 - s0) <= _COINCIDENT:
            t = Cc + A * math.cos(s0)
            if not mono or t > best_t:
                d = band_dist(t, lo, hi)
                if d < best and _feasible(C, p1x, p1y, gx, gy, b0 + s0, scratch, -1e-12):
                    best, best_t, best_b = d, t, b0 + s0
        if s1 - s0 < 1e-14:
            continue
        # the arc [s0, s1] (relative to b0): its ends, nudged inside, and the
        # unconstrained candidates inside it; tested only when one beats the best
        eps = min(1e-12, 0.25 * (s1 - s0))
        if best == math.inf:
            # nothing feasible yet: every arc beats it, so its feasibility is what
            # decides, and it is told first (the distances below are then taken only on
            # feasible arcs)
            if not known:
                mask = _status(C, p1x, p1y, gx, gy, b0 + 0.5 * (s0 + s1), scratch)
                known = True
            if not _mask_ok(mask):
                continue
        if mono and best_t > -math.inf:
            # an arc that cannot beat the best, told without a cosine: on it t is at most
            # Cc + A cos(x) at x its nearest angle to 0 (mod 2 pi), and cos x is at most
            # both 1 - x^2/2 + x^4/24 and 1 - 2 x^2 / pi^2 (0 <= x <= pi); the margin
            # covers the rounding of the cosines below
            xn = 0.0 if s0 <= 0.0 or s1 >= TWO_PI else min(s0, TWO_PI - s1)
            x2 = xn * xn
            c_up = min(1.0 - 0.5 * x2 + x2 * x2 / 24.0, 1.0 - x2 * _TWO_OVER_PI2)
            if Cc + A * c_up + 1e-12 <= best_t:
                continue
        t0 = Cc + A * math.cos(s0 + eps)
        t1 = Cc + A * math.cos(s1 - eps)
        t_arc = max(t0, t1)
        d_arc = math.inf
        if not mono:
            d_arc = min(band_dist(t0, lo, hi), band_dist(t1, lo, hi))
        for k in range(n):
            x = work[126 + k]
            if x < s0:
                x += TWO_PI
            work[132 + k] = -math.inf  # its t where it is inside the arc (kept for below)
            if s0 <= x <= s1:
                t = Cc + A * math.cos(x)
                work[132 + k] = t
                if mono:
                    t_arc = max(t_arc, t)
                else:
                    d_arc = min(d_arc, band_dist(t, lo, hi))
        if mono:
            if not t_arc > best_t:
                continue
            if best < math.inf:  # (every distance beats none)
                d_arc = band_dist(t_arc, lo, hi)
                if not d_arc < best:
                    continue
        elif not d_arc < best:
            continue
        if not known:
            mask = _status(C, p1x, p1y, gx, gy, b0 + 0.5 * (s0 + s1), scratch)
            known = True
        if not _mask_ok(mask):
            continue
        for j in range(2):
            e = s0 + eps if j == 0 else s1 - eps
            t = t0 if j == 0 else t1
            if mono and not t > best_t:
                continue
            d = band_dist(t, lo, hi)
            if d < best:
                best, best_t, best_b = d, t, b0 + e
        for k in range(n):  # unconstrained candidates inside the arc
            x = work[126 + k]
            if x < s0:
                x += TWO_PI
            if s0 <= x <= s1:
                t = work[132 + k]
                if mono and not t > best_t:
                    continue
                d = band_dist(t, lo, hi)
                if d < best:
                    best, best_t, best_b = d, t, b0 + x
    slack[0] = max(slack[0], 1e-12)
    return best, best_b


@njit(cache=_CACHE)
def _circle_base(Xx, Xy, Yx, Yy):
    """What the roots of |X - Rz(beta) Y|^2 = r2 share for every r2: (A, X . Y, X x Y,
    |X|^2 + |Y|^2), |X - Rz(beta) Y|^2 = |X|^2 + |Y|^2 - 2 A cos(beta - gamma) with A =
    hypot(X . Y, X x Y) and gamma = atan2(X x Y, X . Y) (taken only where there are
    roots)."""
    dot = Xx * Yx + Xy * Yy
    crs = Xy * Yx - Xx * Yy
    return math.hypot(dot, crs), dot, crs, Xx * Xx + Xy * Xy + Yx * Yx + Yy * Yy


@njit(cache=_CACHE)
def _circle_roots(A, dot, crs, sq, r2, out, o, n):
    """Roots beta of |X - Rz(beta) Y|^2 = r2 (A, dot, crs, sq from _circle_base), written
    to out[o + n], out[o + n + 1]; returns the new n."""
    if A < 1e-300:
        return n
    kappa = 0.5 * (sq - r2)
    ratio = kappa / A
    if abs(ratio) > 1.0:
        return n
    gam = math.atan2(crs, dot)
    d = math.acos(ratio)
    out[o + n] = gam + d
    out[o + n + 1] = gam - d
    return n + 2


@njit(cache=_CACHE)
def _limit_constants(C):
    """The arm's constants of _limit_roots into C[_LIM:_LIM + 21]: the squared radii of
    the two-link reach (2) and of q2 at its limits (2, negative: none), the elbow Rz(q1)
    u at q1's limits (2 x 2), the four products (c vx, s vy, s vx, c vy) of the forearm
    Rz(-s3 q3) v at q3's limits (2 x 4), lv^2 and lu^2; then the mask bits of the elbow
    branch at each q2 limit (2) and whether the arcs' feasibility can be tracked (1)."""
    ux, uy, vx, vy = C[_U], C[_U + 1], C[_V], C[_V + 1]
    lu, lv = math.hypot(ux, uy), math.hypot(vx, vy)
    C[_LIM] = (lu + lv) ** 2
    C[_LIM + 1] = (lu - lv) ** 2
    for j in range(2):
        lim = C[_LO + 2] if j == 0 else C[_HI + 2]
        C[_LIM + 2 + j] = C[_L2] + 2.0 * lu * lv * math.cos(C[_S2] * lim + C[_DELTA])
        lim = C[_LO + 1] if j == 0 else C[_HI + 1]
        c, s = math.cos(lim), math.sin(lim)
        C[_LIM + 4 + 2 * j], C[_LIM + 5 + 2 * j] = c * ux - s * uy, s * ux + c * uy
        lim = C[_LO + 3] if j == 0 else C[_HI + 3]
        c, s = math.cos(-C[_S3] * lim), math.sin(-C[_S3] * lim)
        b = _LIM + 8 + 4 * j
        C[b], C[b + 1], C[b + 2], C[b + 3] = c * vx, s * vy, s * vx, c * vy
    C[_LIM + 16] = lv * lv
    C[_LIM + 17] = lu * lu
    # the elbow branch whose q2 meets each q2 limit on its circle |W|^2 = r2: branch 0
    # where the elbow angle acos(c) = s2 lim + delta, branch 1 where it is the opposite
    # (both where the two meet, at a straight elbow); as bits of _status' mask
    for j in range(2):
        lim = C[_LO + 2] if j == 0 else C[_HI + 2]
        x = C[_S2] * lim + C[_DELTA]
        x = x - TWO_PI * math.floor((x + math.pi) / TWO_PI)
        if abs(x) < 1e-9 or math.pi - abs(x) < 1e-9:
            C[_LIM + 18 + j] = float(_Q2_BIT | (_Q2_BIT << 3))
        elif x > 0.0:
            C[_LIM + 18 + j] = float(_Q2_BIT)
        else:
            C[_LIM + 18 + j] = float(_Q2_BIT << 3)
    # whether the arcs' feasibility can follow the roots' flips (see _flip): q1..q3 each
    # with a range shorter than a turn (their wrap-around then lies outside the range)
    # and a two-link part that cannot fold onto the shoulder (else the wrist point's
    # angle jumps where it passes through it)
    ok = abs(lu - lv) > 1e-9 and abs(C[_S2]) == 1.0 and abs(C[_S3]) == 1.0
    for i in range(1, 4):
        ok = ok and C[_HI + i] - C[_LO + i] < TWO_PI - 1e-6
    C[_LIM + 20] = 1.0 if ok else 0.0


@njit(cache=_CACHE)
def _label(out, o, n0, n, code):
    """out[o + 80 + i] = code for the roots n0 .. n - 1 just found (_limit_roots)."""
    for i in range(n0, n):
        out[o + 80 + i] = code
    return n


@njit(cache=_CACHE)
def _limit_roots(C, p1x, p1y, gx, gy, out, o):
    """The beta at which the two-link reach or a limit of q1, q2 or q3 is met on one
    circle (wrist point W = p1 - Rz(beta) g), into out[o:]; out[o + 80:] receives each
    root's equation (see _flip): 0 the reach, 1 + j q2's limit j, 3 + j q1's, 5 + j
    q3's. Returns their number (at most 40)."""
    L = _LIM
    A, dot, crs, sq = _circle_base(p1x, p1y, gx, gy)
    n = 0
    # two-link reach: |W| = lu + lv, |lu - lv|
    n = _label(out, o, n, _circle_roots(A, dot, crs, sq, C[L], out, o, n), 0.0)
    n = _label(out, o, n, _circle_roots(A, dot, crs, sq, C[L + 1], out, o, n), 0.0)
    for j in range(2):
        # q2 at a limit: |W|^2 = lu^2 + lv^2 + 2 lu lv cos(s2 q2 + delta)
        r2 = C[L + 2 + j]
        if r2 >= 0.0:
            n = _label(out, o, n, _circle_roots(A, dot, crs, sq, r2, out, o, n), 1.0 + j)
        # q1 at a limit: the elbow at Rz(q1) u, so |W - Rz(q1) u| = lv
        A1, dot1, crs1, sq1 = _circle_base(p1x - C[L + 4 + 2 * j], p1y - C[L + 5 + 2 * j], gx, gy)
        n = _label(out, o, n, _circle_roots(A1, dot1, crs1, sq1, C[L + 16], out, o, n), 3.0 + j)
        # q3 at a limit: the forearm at beta - s3 q3, so |p1 - Rz(beta)(g + Rz(-s3 q3) v)| = lu
        b = L + 8 + 4 * j
        A3, dot3, crs3, sq3 = _circle_base(p1x, p1y, gx + C[b] - C[b + 1], gy + C[b + 2] + C[b + 3])
        n = _label(out, o, n, _circle_roots(A3, dot3, crs3, sq3, C[L + 17], out, o, n), 5.0 + j)
    return n


# _status' mask: what is violated at one beta of a circle
_REACH_BIT = 1  # the two-link reach (then the joints' bits are not computed)
_Q1_BIT, _Q2_BIT, _Q3_BIT = 2, 4, 8  # elbow branch 0; branch 1: the same shifted by 3
_BRANCH0, _BRANCH1 = 14, 112


@njit(cache=_CACHE)
def _status(C, p1x, p1y, gx, gy, beta, scratch):
    """What is violated at beta (wrist point W = p1 - Rz(beta) g), as a bit mask: the
    reach alone, or each joint limit of q1..q3 of both elbow branches. Feasible (the
    margins of _feasible with tolerance 0) where _mask_ok holds."""
    real, acc, angW = _wrist(C, p1x, p1y, gx, gy, beta)
    if real < 0.0:
        return _REACH_BIT
    ux, uy, vx, vy = C[_U], C[_U + 1], C[_V], C[_V + 1]
    mask = 0
    for e in range(2):
        shift = 3 * e
        phi = (acc if e == 0 else -acc) - C[_DELTA]
        if _joint_margin(C, 1, C[_S2] * phi, scratch, e) < 0.0:
            mask |= _Q2_BIT << shift
        cp, sp = math.cos(phi), math.sin(phi)
        q1 = angW - math.atan2(uy + sp * vx + cp * vy, ux + cp * vx - sp * vy)
        if _joint_margin(C, 0, q1, scratch, e) < 0.0:
            mask |= _Q1_BIT << shift
        if _joint_margin(C, 2, C[_S3] * (beta - q1 - phi), scratch, e) < 0.0:
            mask |= _Q3_BIT << shift
    return mask


@njit(cache=_CACHE)
def _mask_ok(mask):
    return (mask & _REACH_BIT) == 0 and ((mask & _BRANCH0) == 0 or (mask & _BRANCH1) == 0)


@njit(cache=_CACHE)
def _flip(C, p1x, p1y, gx, gy, beta, code):
    """The bits of _status' mask that change where the circle crosses the root beta of
    equation ``code`` (_limit_roots' labels); -1 where that is not known (the reach: the
    joints' bits on its other side are new; an elbow too near straight to tell its
    branch).

    A q2 limit belongs to one elbow branch by the arm's constants alone. At a q1 or q3
    limit the elbow is at a known point E (Rz(q1) u, or where the forearm at its limit
    puts it), and the branch is the side of the line to the wrist point it lies on: branch
    0 has cross(E, W) = lu lv sin(acos c) > 0, branch 1 the opposite."""
    if code == 0:
        return -1
    if code <= 2:
        return int(C[_LIM + code + 17])
    cb, sb = math.cos(beta), math.sin(beta)
    Wx = p1x - (cb * gx - sb * gy)
    Wy = p1y - (sb * gx + cb * gy)
    if code <= 4:
        j = code - 3
        Ex, Ey = C[_LIM + 4 + 2 * j], C[_LIM + 5 + 2 * j]
        bit = _Q1_BIT
    else:
        b = _LIM + 8 + 4 * (code - 5)
        fx, fy = gx + C[b] - C[b + 1], gy + C[b + 2] + C[b + 3]
        Ex = p1x - (cb * fx - sb * fy)
        Ey = p1y - (sb * fx + cb * fy)
        bit = _Q3_BIT
    cr = Ex * Wy - Ey * Wx
    # |cr| = |E| |W| sin(angle) = lu |W| |sin|, |W| >= |lu - lv|: an elbow within about
    # 1e-6 rad of straight (or folded) is left to a full test
    if abs(cr) < 1e-6 * C[_LIM + 17]:
        return -1
    return bit if cr > 0.0 else bit << 3


# ------------------------------------------------------------- the lateral equations
#
# The J1 z components of the tool point and the tool axis (planner.analytic.planar):
#
#     axis:      e0 + ec cos q0 + es sin q0 = H0 + Hc cos q4 + Hs sin q4
#     position:  d0 + dc cos q0 + ds sin q0 =      Kc cos q4 + Ks sin q4
#
# (e: the asked axis, d: the target point less u_z + v_z + K0, both turned into J1 at pan
# q0; H, K: the tool axis and the tool point in the roll frame). These are the one
# implementation of them: the analytic IK, the exact-approach analysis and the placement's
# exact-pose solve all call these kernels.

LATERAL_ZERO = 1e-9
"""[m] A roll sinusoid with a smaller amplitude counts as none: the tool point lies on the
roll axis (or the tool axis along it), so the roll does not move it out of the arm plane,
the pan alone puts it there, and the roll is free or set by the other equation."""

VERTICAL_AXIS = 1e-5
"""An asked axis whose component across the arm plane varies with pan by at most this
(the axis is within about 1e-5 rad of the pan axis) lies in every arm plane: its solutions
form a one-parameter family over pan, left to the caller."""


@njit(cache=_CACHE)
def roll_for_lateral(C, D, root):
    """The roll angle at which the tool point's lateral offset ``Kc cos q4 + Ks sin q4``
    equals D [m] (root 0 or 1), and whether that is real. Beyond the roll's reach, or on
    an arm without the offset (amplitude clamped to _AMP_MIN), the nearest root."""
    d, real = _roll_offset(C, D)
    return C[_KPH] + (d if root == 0 else -d), real


@njit(cache=_CACHE)
def _roll_offset(C, D):
    """The two roots of roll_for_lateral are C[_KPH] +- d: (d, whether they are real)."""
    ratio = D / C[_AMP]
    real = abs(ratio) <= 1.0 + 1e-12
    return math.acos(min(1.0, max(-1.0, ratio))), real


@njit(cache=_CACHE)
def _roll_root(C, q0, px, py, pz, root):
    """Roll angle putting the tool point at p's lateral position, and whether it is real
    and inside the roll limits (beyond reach laterally: the clipped, nearest root)."""
    _, _, p1z = j1_point(C, q0, px, py, pz)
    x, real = roll_for_lateral(C, p1z - C[_UVZ] - C[_K0], root)
    return _roll_into_limits(C, x, real)


@njit(cache=_CACHE)
def _roll_into_limits(C, x, real):
    """The roll angle x turned into its range's first turn, and whether it is real and
    inside the roll limits."""
    lo, hi = C[_LO + 4], C[_HI + 4]
    k = math.ceil((lo - x) / TWO_PI - 1e-12)
    y = x + k * TWO_PI
    return y, real and y <= hi + 1e-12


@njit(cache=_CACHE)
def roll_roots_many(C, px, py, pz, q0s):
    """Both roll roots (n, 2) for pan angles q0s (n,), wrapped into the roll limits, and
    whether each is real and inside them (n, 2)."""
    n = q0s.shape[0]
    roots = np.empty((n, 2))
    ok = np.zeros((n, 2), dtype=np.bool_)
    for i in range(n):
        for r in range(2):
            roots[i, r], ok[i, r] = _roll_root(C, q0s[i], px, py, pz, r)
    return roots, ok


@njit(cache=_CACHE)
def lateral_terms(C, px, py, pz, ax, ay, az):
    """The coefficients (e0, ec, es, d0, dc, ds) of the lateral equations above for the
    point p [m] and the unit axis a (base frame), in closed form: with x = R0^T a (or
    R0^T (p - t0)) and r the last row of A1^-1, a J1 z component is r.(Rz(-q0) x) (+ t)."""
    b = _A1IR + 6
    r20, r21, r22 = C[b], C[b + 1], C[b + 2]
    x = C[0] * ax + C[3] * ay + C[6] * az
    y = C[1] * ax + C[4] * ay + C[7] * az
    z = C[2] * ax + C[5] * ay + C[8] * az
    e0, ec, es = r22 * z, r20 * x + r21 * y, r20 * y - r21 * x
    dx, dy, dz = px - C[_T0], py - C[_T0 + 1], pz - C[_T0 + 2]
    x = C[0] * dx + C[3] * dy + C[6] * dz
    y = C[1] * dx + C[4] * dy + C[7] * dz
    z = C[2] * dx + C[5] * dy + C[8] * dz
    d0 = r22 * z + C[_A1IT + 2] - (C[_UVZ] + C[_K0])
    dc, ds = r20 * x + r21 * y, r20 * y - r21 * x
    return e0, ec, es, d0, dc, ds


@njit(cache=_CACHE)
def _sinusoid_root(c0, cc, cs, rhs, sign):
    """x with c0 + cc cos x + cs sin x = rhs, the root phase + sign acos(.) (clipped), and
    whether it is real (1e-12); a constant sinusoid: x = 0, real when it equals rhs."""
    amp = math.hypot(cc, cs)
    if amp < 1e-300:
        return 0.0, abs(rhs - c0) <= 1e-12
    r = (rhs - c0) / amp
    d = math.acos(min(1.0, max(-1.0, r)))
    return math.atan2(cs, cc) + sign * d, abs(r) <= 1.0 + 1e-12


@njit(cache=_CACHE)
def lateral_solve(C, e0, ec, es, d0, dc, ds, branch, iters):
    """One (pan, roll) solution of the lateral equations (coefficients from lateral_terms):
    branch 0..3 = 2 x pan root + roll root. Returns (q0, q4, ok); ok: both equations hold
    to 1e-12.

    With a roll offset (``hypot(Kc, Ks) >= LATERAL_ZERO``, the SO-101's 7.9 mm) the pan
    comes from the axis equation and the roll from the position one, refined once, then
    Newton on both (their coupling is the axis' tiny out-of-plane tilt). Without one the
    position equation holds pan alone, so pan comes from it, the roll from the axis
    equation (or, when the roll moves neither, it is free: 0 clamped into its limits,
    one branch per pan root), then Newton where the roll matters.
    """
    sp = 1.0 if branch < 2 else -1.0
    root = branch % 2
    H0, Hc, Hs = C[_H0], C[_HC], C[_HS]
    Kc, Ks = C[_KC], C[_KS]
    kamp = math.hypot(Kc, Ks)
    hamp = math.hypot(Hc, Hs)
    q0 = 0.0
    q4 = 0.0
    newton = True
    if kamp >= LATERAL_ZERO:
        hz = 0.0
        for _ in range(2):  # the ideal in-plane start, once refined; Newton does the rest
            q0, real = _sinusoid_root(e0, ec, es, hz, sp)
            if not real:
                return 0.0, 0.0, False
            q0 = q0 - TWO_PI * math.floor((q0 + math.pi) / TWO_PI)
            q4, _ = roll_for_lateral(C, d0 + dc * math.cos(q0) + ds * math.sin(q0), root)
            hz_new = H0 + Hc * math.cos(q4) + Hs * math.sin(q4)
            done = abs(hz_new - hz) < 1e-17
            hz = hz_new
            if done:
                break
    else:
        if math.hypot(dc, ds) > 1e-12:
            q0, real = _sinusoid_root(d0, dc, ds, 0.0, sp)
        else:  # p on the pan axis: its lateral position does not depend on pan
            q0, real = _sinusoid_root(e0, ec, es, H0, sp)
        if not real:
            return 0.0, 0.0, False
        q0 = q0 - TWO_PI * math.floor((q0 + math.pi) / TWO_PI)
        if hamp >= LATERAL_ZERO:
            sr = 1.0 if root == 0 else -1.0
            q4, real = _sinusoid_root(H0, Hc, Hs, e0 + ec * math.cos(q0) + es * math.sin(q0), sr)
            if not real:
                return 0.0, 0.0, False
        else:
            if root == 1:
                return 0.0, 0.0, False  # the roll is free: one representative
            q4 = min(max(0.0, C[_LO + 4]), C[_HI + 4])
            newton = False
    c0, s0, c4, s4 = math.cos(q0), math.sin(q0), math.cos(q4), math.sin(q4)
    r1 = e0 + ec * c0 + es * s0 - (H0 + Hc * c4 + Hs * s4)
    r2 = d0 + dc * c0 + ds * s0 - Kc * c4 - Ks * s4
    for _ in range(iters if newton else 0):
        if abs(r1) < 1e-16 and abs(r2) < 1e-16:
            break
        j11 = -ec * s0 + es * c0
        j12 = Hc * s4 - Hs * c4
        j21 = -dc * s0 + ds * c0
        j22 = Kc * s4 - Ks * c4
        det = j11 * j22 - j12 * j21
        if abs(det) < 1e-300:
            break
        step0 = (r1 * j22 - r2 * j12) / det
        step4 = (j11 * r2 - j21 * r1) / det
        q0 -= step0
        q4 -= step4
        c0, s0, c4, s4 = math.cos(q0), math.sin(q0), math.cos(q4), math.sin(q4)
        r1 = e0 + ec * c0 + es * s0 - (H0 + Hc * c4 + Hs * s4)
        r2 = d0 + dc * c0 + ds * s0 - Kc * c4 - Ks * s4
        if abs(step0) + abs(step4) < 1e-15:  # converged to rounding
            break
    # without a roll offset the tool point stays within kamp (< LATERAL_ZERO) of where
    # the pan alone puts it, whatever the roll
    tol2 = 1e-12 if kamp >= LATERAL_ZERO else 1e-12 + 2.0 * kamp
    return q0, q4, abs(r1) < 1e-12 and abs(r2) < tol2


@njit(cache=_CACHE)
def lateral_family(C, d0, dc, ds, fraction, branch):
    """For an axis along the pan axis (every arm plane holds it): the (pan, roll) that put
    the tool point ``fraction`` (in [-1, 1]) of the roll's lateral reach out of the arm
    plane, branch as in lateral_solve. Returns (q0, q4, ok)."""
    sp = 1.0 if branch < 2 else -1.0
    kamp = math.hypot(C[_KC], C[_KS])
    q0, real = _sinusoid_root(d0, dc, ds, fraction * kamp, sp)
    d = math.acos(min(1.0, max(-1.0, fraction)))
    q4 = C[_KPH] + (d if branch % 2 == 0 else -d)
    return q0, q4, real


@njit(cache=_CACHE)
def lateral_many(C, P, A, fraction, iters):
    """Every branch of the lateral equations for rows of points P (N, 3) and unit axes A
    (N, 3): q0 (N, 4), q4 (N, 4), ok (N, 4), and whether the row's axis lies along the
    pan axis (N,) (then lateral_family with the row's ``fraction`` (N,) is used)."""
    N = P.shape[0]
    q0 = np.zeros((N, 4))
    q4 = np.zeros((N, 4))
    ok = np.zeros((N, 4), dtype=np.bool_)
    vertical = np.zeros(N, dtype=np.bool_)
    for i in range(N):
        e0, ec, es, d0, dc, ds = lateral_terms(
            C, P[i, 0], P[i, 1], P[i, 2], A[i, 0], A[i, 1], A[i, 2]
        )
        vertical[i] = math.hypot(ec, es) <= VERTICAL_AXIS
        for b in range(4):
            if vertical[i]:
                q0[i, b], q4[i, b], ok[i, b] = lateral_family(C, d0, dc, ds, fraction[i], b)
            else:
                q0[i, b], q4[i, b], ok[i, b] = lateral_solve(C, e0, ec, es, d0, dc, ds, b, iters)
    return q0, q4, ok, vertical


@njit(cache=_CACHE)
def pan_pieces(C, px, py, pz, out):
    """Pan intervals inside the limits that reach p laterally; writes up to 6 (lo, hi)
    rows into out and returns their number."""
    amp = C[_AMP]
    off = C[_UVZ] + C[_K0]
    f0 = j1_point(C, 0.0, px, py, pz)[2] - off
    f1 = j1_point(C, 0.5 * math.pi, px, py, pz)[2] - off
    f2 = j1_point(C, math.pi, px, py, pz)[2] - off
    c0 = 0.5 * (f0 + f2)
    cc, cs = f0 - c0, f1 - c0
    H = math.hypot(cc, cs)
    L, U = C[_LO], C[_HI]
    if H < 1e-15:
        if abs(c0) <= amp:
            out[0, 0], out[0, 1] = L, U
            return 1
        return 0
    lo_c = max((-amp - c0) / H, -1.0)
    hi_c = min((amp - c0) / H, 1.0)
    if lo_c > hi_c:
        return 0
    a_hi, a_lo = math.acos(hi_c), math.acos(lo_c)
    phase = math.atan2(cs, cc)
    n = 0
    for i in range(2):
        a0 = (-a_lo if i == 0 else a_hi) + phase
        a1 = (-a_hi if i == 0 else a_lo) + phase
        for k in (-1, 0, 1):
            a, b = max(a0 + k * TWO_PI, L), min(a1 + k * TWO_PI, U)
            if b > a:
                out[n, 0], out[n, 1] = a, b
                n += 1
    return n


_ROLL_TOL = 1e-4  # [rad] the zoom's final bracket in roll (about pi times its width in t)
_PROBES = 3  # more pan samples inside each step of the samples that has an infeasible end
_CGOLD = 0.3819660112501051  # the golden section's step, (3 - sqrt 5) / 2


@njit(cache=_CACHE)
def pan_intervals_many(C, P):
    """The reachable pan intervals of every point P (Q, 3) (pan_pieces), sorted and merged
    where they touch (1e-12): (Q, 6, 2) and their counts (Q,)."""
    Q = P.shape[0]
    out = np.zeros((Q, 6, 2))
    count = np.zeros(Q, dtype=np.int64)
    buf = np.empty((6, 2))
    lohi = np.empty(12)  # the pieces' starts (0..5) and ends (6..11)
    lo = lohi[0:6]
    hi = lohi[6:12]
    for i in range(Q):
        n = pan_pieces(C, P[i, 0], P[i, 1], P[i, 2], buf)
        for k in range(n):
            lo[k], hi[k] = buf[k, 0], buf[k, 1]
        _insertion_sort(lohi, 0, 6, n)
        m = 0
        for k in range(n):
            if m > 0 and lo[k] <= out[i, m - 1, 1] + 1e-12:
                out[i, m - 1, 1] = max(out[i, m - 1, 1], hi[k])
            else:
                out[i, m, 0], out[i, m, 1] = lo[k], hi[k]
                m += 1
        count[i] = m
    return out, count


@njit(cache=_CACHE)
def _exact_pose_first(C, px, py, pz, cx, cy, cz, lo, hi, seeds_out):
    """The closed-form pose solve (analytic_query) for the band's centre, where the band
    holds it (lo <= 0): the configurations inside the limits that put the tool point on p
    with the centre's axis exactly, written as [distance, q0, q4, beta] rows of seeds_out.
    Returns (their number, the least distance and its row); 0 rows when none does (or the
    centre lies along the pan axis, a family the scan handles)."""
    if lo > 0.0:
        return 0, math.inf, -1
    sols = np.empty((8, 5))
    cfg = np.empty((2, 5))
    n = analytic_query(C, px, py, pz, cx, cy, cz, 8, sols, cfg)
    best, arg = math.inf, -1
    for k in range(max(0, n)):
        q0, q4 = sols[k, 0], sols[k, 4]
        beta = sols[k, 1] + C[_S2] * sols[k, 2] + C[_S3] * sols[k, 3]
        tx, ty, tz = tool_axis_planar(C, q0, q4, beta)
        d = band_dist(tx * cx + ty * cy + tz * cz, lo, hi)
        seeds_out[k, 0], seeds_out[k, 1], seeds_out[k, 2], seeds_out[k, 3] = d, q0, q4, beta
        if d < best:
            best, arg = d, k
    return max(0, n), best, arg


@njit(cache=_CACHE)
def _pan_at(a, b, t):
    """The pan at t in [0, 1] of the piece [a, b], clustered at its ends (see exact_query)."""
    return a + (b - a) * 0.5 * (1.0 - math.cos(math.pi * t))


@njit(cache=_CACHE)
def _bracket_widths(a, b, t0, t1):
    """How far apart t0 and t1 of the piece [a, b] are in pan and (about) in roll [rad]:
    the roll turns about pi per unit of t (see exact_query)."""
    return abs(_pan_at(a, b, t1) - _pan_at(a, b, t0)), math.pi * abs(t1 - t0)


@njit(cache=_CACHE)
def _keep(rows, s, d, q0, q4, beta):
    """rows[s] = [d, q0, q4, beta] where d is below rows[s, 0] (a row index, not a view:
    each view is an atomic reference count)."""
    if d < rows[s, 0]:
        rows[s, 0], rows[s, 1], rows[s, 2], rows[s, 3] = d, q0, q4, beta


@njit(cache=_CACHE)
def _circle_at(C, px, py, pz, q0, root, cx, cy, cz, lo, hi, slack, scratch, work):
    """The circle of pan q0 and roll root ``root``: (its best distance, the roll, the
    beta); inf where the root is not real or outside the roll limits."""
    p1x, p1y, p1z = j1_point(C, q0, px, py, pz)
    c1x, c1y, c1z = j1_vector(C, q0, cx, cy, cz)
    d, real = _roll_offset(C, p1z - C[_UVZ] - C[_K0])
    return _circle_j1(C, p1x, p1y, c1x, c1y, c1z, d, real, root, lo, hi, slack, scratch, work)


@njit(cache=_CACHE)
def _circle_j1(C, p1x, p1y, c1x, c1y, c1z, d, real, root, lo, hi, slack, scratch, work):
    """_circle_at with what a pan's two roll roots share already computed: the point and
    the band's centre in J1 (p1, c1) and the roll's offset d from _roll_offset."""
    q4, ok = _roll_into_limits(C, C[_KPH] + (d if root == 0 else -d), real)
    if not ok:
        return math.inf, q4, math.nan
    dist, beta = _best_on_circle_j1(C, p1x, p1y, q4, c1x, c1y, c1z, lo, hi, slack, scratch, work)
    return dist, q4, beta


@njit(cache=_CACHE)
def exact_query(
    C,
    px,
    py,
    pz,
    cx,
    cy,
    cz,
    lo,
    hi,
    n_pan,
    zoom_evals,
    pan_tol,
    seeds_out,
    pose_first,
):
    """The exact-position best approach for one (point, band) query.

    Returns (value, q0, q4, beta, slack, azimuth, n_pieces): value is the smallest distance
    found (inf when unreachable), slack bounds how much it can exceed the true minimum
    (the widest final bracket, in pan and roll, of the refinements and the feasibility
    edges, plus the arcs' rounding). seeds_out (12, 4) receives, per (piece, root),
    [distance, q0, q4, beta] of its best pan sample (inf where none).

    pose_first: first solve for the band's centre in closed form (_exact_pose_first);
    where a configuration inside the limits attains it, the distance is zero up to
    rounding (the minimum, its bound 0), the scan is skipped, and seeds_out holds those
    configurations instead of every branch's best.
    """
    pieces = np.empty((6, 2))
    npc = pan_pieces(C, px, py, pz, pieces)
    slack = np.zeros(1)
    scratch, work = circle_workspace()
    for i in range(12):
        seeds_out[i, 0] = math.inf
    az = math.inf
    for k in range(npc):
        a, b = pieces[k, 0], pieces[k, 1]
        # the distance below grows with |n . c|: the least of the 65 samples' is the
        # distance of the least |n . c| (one arcsine, not 65)
        least = math.inf
        for i in range(65):
            q0 = a + (b - a) * i / 64.0
            nx, ny, nz = plane_normal(C, q0)
            least = min(least, abs(nx * cx + ny * cy + nz * cz))
        ang = math.asin(min(1.0, least))
        d = max(0.0, max(ang - hi, lo - (math.pi - ang)))
        az = min(az, d - (b - a) / 64.0)
    az = max(0.0, az) if npc > 0 else math.inf
    if pose_first and npc > 0:
        n0, d0, k0 = _exact_pose_first(C, px, py, pz, cx, cy, cz, lo, hi, seeds_out)
        if n0 > 0:
            # the distance of an exact pose is rounding (acos near 1: about 1e-8 rad), so
            # it is also what the bound gives up: the bound is 0
            return d0, seeds_out[k0, 1], seeds_out[k0, 2], seeds_out[k0, 3], d0, min(az, d0), npc
    # Pan samples cluster at the piece ends, t -> a + (b - a)(1 - cos(pi t)) / 2: there the
    # two roll roots meet and the roll angle (so the axis) moves like the square root of
    # the distance to the end, so the samples are spread evenly in roll. Every local
    # minimum of every branch's samples is then refined on its bracket (in t).
    # top: [distance, q0, q4, beta] of the best circle so far
    top = np.empty((1, 4))
    top[0, 0], top[0, 1], top[0, 2], top[0, 3] = math.inf, 0.0, 0.0, 0.0
    vals = np.full((12, n_pan), math.inf)
    for k in range(npc):
        a, b = pieces[k, 0], pieces[k, 1]
        for i in range(n_pan):
            q0 = _pan_at(a, b, i / (n_pan - 1))
            # the two roll roots of a sample share the point and the centre in J1 and
            # the roll's arccosine
            p1x, p1y, p1z = j1_point(C, q0, px, py, pz)
            c1x, c1y, c1z = j1_vector(C, q0, cx, cy, cz)
            off, real = _roll_offset(C, p1z - C[_UVZ] - C[_K0])
            for root in range(2):
                s = k * 2 + root
                d, q4, beta = _circle_j1(
                    C, p1x, p1y, c1x, c1y, c1z, off, real, root, lo, hi, slack, scratch, work
                )
                vals[s, i] = d
                _keep(seeds_out, s, d, q0, q4, beta)
                _keep(top, 0, d, q0, q4, beta)
    # Where a sample's circle has no feasible beta, the feasible pans can be a window
    # narrower than the samples' step (5 % of a Koch pan interval, between two samples),
    # and where feasibility ends the least error often lies at the edge (a limit turns
    # active; the SO-101 went from 86.1 deg at a sample to 76.5 just before the edge, and
    # from 55.0 to 41.8 in the last 0.5 % of the interval before it): every step with an
    # infeasible end gets _PROBES more samples inside it, and every edge between a
    # feasible and an infeasible sample is then bisected to the zoom's tolerances, each
    # circle on the way a candidate (the last feasible one as near the edge as pan_tol
    # and _ROLL_TOL).
    m = n_pan + _PROBES * (n_pan - 1)
    ts = np.empty((12, m))
    vs = np.empty((12, m))
    cnt = np.zeros(12, dtype=np.int64)
    edge_width = 0.0
    for k in range(npc):
        a, b = pieces[k, 0], pieces[k, 1]
        for root in range(2):
            s = k * 2 + root
            c = 0
            for i in range(n_pan):
                ts[s, c], vs[s, c] = i / (n_pan - 1), vals[s, i]
                c += 1
                if i + 1 == n_pan or (vals[s, i] < math.inf and vals[s, i + 1] < math.inf):
                    continue
                for j in range(1, _PROBES + 1):
                    t = (i + j / (_PROBES + 1.0)) / (n_pan - 1)
                    q0 = _pan_at(a, b, t)
                    d, q4, beta = _circle_at(
                        C, px, py, pz, q0, root, cx, cy, cz, lo, hi, slack, scratch, work
                    )
                    ts[s, c], vs[s, c] = t, d
                    c += 1
                    _keep(seeds_out, s, d, q0, q4, beta)
                    _keep(top, 0, d, q0, q4, beta)
            cnt[s] = c
            for j in range(c - 1):
                if (vs[s, j] < math.inf) == (vs[s, j + 1] < math.inf):
                    continue
                tf, tn = (
                    (ts[s, j], ts[s, j + 1]) if vs[s, j] < math.inf else (ts[s, j + 1], ts[s, j])
                )
                for _ in range(60):
                    pw, rw = _bracket_widths(a, b, tf, tn)
                    if pw <= pan_tol and rw <= _ROLL_TOL:
                        break
                    t = 0.5 * (tf + tn)
                    q0 = _pan_at(a, b, t)
                    d, q4, beta = _circle_at(
                        C, px, py, pz, q0, root, cx, cy, cz, lo, hi, slack, scratch, work
                    )
                    if d == math.inf:
                        tn = t
                        continue
                    tf = t
                    _keep(seeds_out, s, d, q0, q4, beta)
                    _keep(top, 0, d, q0, q4, beta)
                pw, rw = _bracket_widths(a, b, tf, tn)
                edge_width = max(edge_width, pw, rw)
    if top[0, 0] == math.inf:
        return math.inf, 0.0, 0.0, 0.0, 0.0, az, npc
    # every local minimum of a branch's samples: Brent's minimisation (golden sections and
    # parabolic steps) in t on its bracket (the neighbouring samples), until the bracket
    # spans at most pan_tol of pan and _ROLL_TOL of roll; a pan whose roll root is outside
    # the roll limits counts as infinite (a minimum at a roll limit is then approached
    # from inside)
    final_width = edge_width
    for s in range(2 * npc):
        k, root = s // 2, s % 2
        a, b = pieces[k, 0], pieces[k, 1]
        n_s = cnt[s]
        for i in range(n_s):
            v = vs[s, i]
            if v == math.inf:
                continue
            left = vs[s, i - 1] if i > 0 else math.inf
            right = vs[s, i + 1] if i + 1 < n_s else math.inf
            if v > left or v > right:
                continue  # not a local minimum of this branch's samples
            ti = ts[s, i]
            ta = ts[s, i - 1] if i > 0 else ti
            tb = ts[s, i + 1] if i + 1 < n_s else ti
            # a minimum that cannot beat the best so far is not refined: on its bracket
            # the error is at least v less the bracket's widths in pan and roll (the
            # axis moves at most one radian per radian of either), and the best so far
            # only falls
            pw, rw = _bracket_widths(a, b, ta, tb)
            if v - (pw + rw) > top[0, 0]:
                continue
            x = wx = vx = ti
            fx = fw = fv = v
            dstep = 0.0
            e = 0.0
            beaten = False
            for _ in range(zoom_evals):
                pw, rw = _bracket_widths(a, b, ta, tb)
                if pw <= pan_tol and rw <= _ROLL_TOL:
                    break
                # the same test as above on the bracket as it shrinks: once it cannot
                # beat the best so far it is left (nothing in it can, so it bounds
                # nothing either)
                if fx - (pw + rw) > top[0, 0]:
                    beaten = True
                    break
                xm = 0.5 * (ta + tb)
                # the least step in t: a quarter of the roll tolerance (the roll turns
                # about pi per unit of t, the pan much less)
                tol1 = max(1e-12, min(0.25 * _ROLL_TOL / math.pi, 0.1 * (tb - ta)))
                golden = True
                if abs(e) > tol1 and fx < math.inf and fw < math.inf and fv < math.inf:
                    r = (x - wx) * (fx - fv)
                    q = (x - vx) * (fx - fw)
                    pp = (x - vx) * q - (x - wx) * r
                    q = 2.0 * (q - r)
                    if q > 0.0:
                        pp = -pp
                    q = abs(q)
                    etemp = e
                    e = dstep
                    # the parabola's step: smaller than half the step before last, and
                    # inside the bracket
                    if abs(pp) < abs(0.5 * q * etemp) and q * (ta - x) < pp < q * (tb - x):
                        dstep = pp / q
                        u = x + dstep
                        if u - ta < 2.0 * tol1 or tb - u < 2.0 * tol1:
                            dstep = tol1 if xm >= x else -tol1
                        golden = False
                if golden:
                    e = (ta - x) if x >= xm else (tb - x)
                    dstep = _CGOLD * e
                u = x + dstep if abs(dstep) >= tol1 else x + (tol1 if dstep >= 0.0 else -tol1)
                u = min(max(u, ta), tb)
                q0 = _pan_at(a, b, u)
                # no floor: a circle that cannot beat the best so far would answer inf,
                # and Brent would shrink its bracket blind to where it falls (it missed a
                # minimum at a roll limit so)
                fu, q4, beta = _circle_at(
                    C, px, py, pz, q0, root, cx, cy, cz, lo, hi, slack, scratch, work
                )
                if fu <= top[0, 0]:
                    top[0, 0], top[0, 1], top[0, 2], top[0, 3] = fu, q0, q4, beta
                if fu <= fx:
                    if u >= x:
                        ta = x
                    else:
                        tb = x
                    vx, wx, x = wx, x, u
                    fv, fw, fx = fw, fx, fu
                else:
                    if u < x:
                        ta = u
                    else:
                        tb = u
                    if fu <= fw or wx == x:
                        vx, wx = wx, u
                        fv, fw = fw, fu
                    elif fu <= fv or vx == x or vx == wx:
                        vx, fv = u, fu
            if not beaten:
                pw, rw = _bracket_widths(a, b, ta, tb)
                final_width = max(final_width, pw, rw)
    return top[0, 0], top[0, 1], top[0, 2], top[0, 3], final_width + slack[0], az, npc


@njit(cache=_CACHE)
def exact_many(C, P, centres, lo, hi, n_pan, zoom_evals, pan_tol, pose_first):
    """exact_query for every row; returns (Q, 7) results and (Q, 12, 4) seeds."""
    Q = P.shape[0]
    out = np.empty((Q, 7))
    seeds = np.empty((Q, 12, 4))
    for i in range(Q):
        r = exact_query(
            C,
            P[i, 0],
            P[i, 1],
            P[i, 2],
            centres[i, 0],
            centres[i, 1],
            centres[i, 2],
            lo[i],
            hi[i],
            n_pan,
            zoom_evals,
            pan_tol,
            seeds[i],
            pose_first,
        )
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = r[0], r[1], r[2], r[3]
        out[i, 4], out[i, 5], out[i, 6] = r[4], r[5], float(r[6])
    return out, seeds


@njit(cache=_CACHE)
def tool_axis_planar(C, q0, q4, beta):
    """Base-frame tool axis R_base_J1(q0) Rz(beta) h(q4), h(q4) = M Rz(q4) b5."""
    hx, hy, hz = m_rz(C, q4, _B5)
    c, s = math.cos(beta), math.sin(beta)
    return base_from_j1(C, q0, c * hx - s * hy, s * hx + c * hy, hz)


@njit(cache=_CACHE)
def exact_finish(C, P, out, branch, with_seeds):
    """The configurations behind exact_many's answers: per query, the best answer's
    configuration (the elbow branch with the larger margin) q (Q, 5), its tool axis (Q, 3)
    and whether it is inside the limits (Q,); with_seeds, every branch's best
    configurations seeds (Q, 25, 5) (the best answer first) and their count (Q,)."""
    Q = P.shape[0]
    qbest = np.zeros((Q, 5))
    axis = np.zeros((Q, 3))
    ok = np.zeros(Q, dtype=np.bool_)
    seeds = np.zeros((Q, 25, 5))
    count = np.zeros(Q, dtype=np.int64)
    cfg = np.empty((2, 5))
    for i in range(Q):
        val, q0, q4, beta = out[i, 0], out[i, 1], out[i, 2], out[i, 3]
        if not math.isfinite(val):
            continue
        m0, m1 = configurations(C, P[i, 0], P[i, 1], P[i, 2], q0, q4, beta, cfg)
        e = 0 if m0 >= m1 else 1
        if max(m0, m1) < -1e-12:
            continue
        ok[i] = True
        for j in range(5):
            # inside the limits exactly: a branch passes with a margin down to -1e-12 rad
            # (joints at their limits), so its angles are clipped by at most that much
            v = min(max(cfg[e, j], C[_LO + j]), C[_HI + j])
            qbest[i, j] = v
            seeds[i, 0, j] = v
        axis[i, 0], axis[i, 1], axis[i, 2] = tool_axis_planar(C, q0, q4, beta)
        n = 1
        if with_seeds:
            for s_ in range(12):
                if not math.isfinite(branch[i, s_, 0]):
                    continue
                m0, m1 = configurations(
                    C,
                    P[i, 0],
                    P[i, 1],
                    P[i, 2],
                    branch[i, s_, 1],
                    branch[i, s_, 2],
                    branch[i, s_, 3],
                    cfg,
                )
                for e2, m in ((0, m0), (1, m1)):
                    if m >= -1e-12:
                        for j in range(5):
                            seeds[i, n, j] = min(max(cfg[e2, j], C[_LO + j]), C[_HI + j])
                        n += 1
        count[i] = n
    return qbest, axis, ok, seeds, count


@njit(cache=_CACHE)
def cross3(a0, a1, a2, b0, b1, b2):
    """a x b, component by component."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=_CACHE)
def band_distances(A, cx, cy, cz, lo, hi):
    """Angle [rad] from each unit axis A (N, 3) to the band lo <= angle(a, c) <= hi."""
    N = A.shape[0]
    out = np.empty(N)
    for i in range(N):
        ax, ay, az = A[i, 0], A[i, 1], A[i, 2]
        x0, x1, x2 = cross3(ax, ay, az, cx, cy, cz)
        phi = math.atan2(math.sqrt(x0 * x0 + x1 * x1 + x2 * x2), ax * cx + ay * cy + az * cz)
        out[i] = max(0.0, max(lo - phi, phi - hi))
    return out


@njit(cache=_CACHE)
def band_distances_rows(Ax, C, blo, bhi):
    """Angle [rad] from each unit axis Ax[i] (N, 3) to its own band (centre C[i], angles
    blo[i] .. bhi[i]): band_distances row by row."""
    N = Ax.shape[0]
    out = np.empty(N)
    for i in range(N):
        out[i] = band_distances(Ax[i : i + 1], C[i, 0], C[i, 1], C[i, 2], blo[i], bhi[i])[0]
    return out


@njit(cache=_CACHE)
def configurations(C, px, py, pz, q0, q4, beta, out):
    """Both elbow branches' configurations for (pan, roll, beta): out (2, 5); returns their
    margins (negative: outside the limits)."""
    p1x, p1y, _ = j1_point(C, q0, px, py, pz)
    g0, g1, _ = m_rz(C, q4, _T5)
    qq = np.empty((2, 3))
    m0, m1 = margins(C, p1x, p1y, g0 + C[_W], g1 + C[_W + 1], beta, qq)
    for e in range(2):
        out[e, 0] = wrap_mid(q0, C[_LO], C[_HI])
        out[e, 1], out[e, 2], out[e, 3] = qq[e, 0], qq[e, 1], qq[e, 2]
        out[e, 4] = wrap_mid(q4, C[_LO + 4], C[_HI + 4])
    return m0, m1


# ------------------------------------------------------------------------ Newton IK


@njit(cache=_CACHE)
def base_from_j1(C, q0, vx, vy, vz):
    """A J1 direction in the base frame: R0 Rz(q0) A1r v."""
    b = _A1R
    x = C[b] * vx + C[b + 1] * vy + C[b + 2] * vz
    y = C[b + 3] * vx + C[b + 4] * vy + C[b + 5] * vz
    z = C[b + 6] * vx + C[b + 7] * vy + C[b + 8] * vz
    c, s = math.cos(q0), math.sin(q0)
    rx, ry = c * x - s * y, s * x + c * y
    return (
        C[0] * rx + C[1] * ry + C[2] * z,
        C[3] * rx + C[4] * ry + C[5] * z,
        C[6] * rx + C[7] * ry + C[8] * z,
    )


@njit(cache=_CACHE)
def analytic_query(C, px, py, pz, ax, ay, az, iters, out, cfg):
    """Every branch putting the tool point on p with tool axis a (unit): rows of out
    (8, 5); returns their number, or -1 when a lies along the pan axis (the family case,
    left to the caller). cfg: (2, 5) scratch."""
    e0, ec, es, d0, dc, ds = lateral_terms(C, px, py, pz, ax, ay, az)
    if math.hypot(ec, es) <= VERTICAL_AXIS:
        return -1
    n = 0
    for branch in range(4):
        q0, q4, ok = lateral_solve(C, e0, ec, es, d0, dc, ds, branch, iters)
        if not ok:
            continue
        a1x, a1y, _ = j1_vector(C, q0, ax, ay, az)
        hx, hy, hz2 = m_rz(C, q4, _B5)
        beta = math.atan2(a1y, a1x) - math.atan2(hy, hx)
        m0, m1 = configurations(C, px, py, pz, q0, q4, beta, cfg)
        cb, sb = math.cos(beta), math.sin(beta)
        tx, ty, tz = base_from_j1(C, q0, cb * hx - sb * hy, sb * hx + cb * hy, hz2)
        if (tx - ax) ** 2 + (ty - ay) ** 2 + (tz - az) ** 2 >= 1e-18:
            continue
        for e in range(2):
            m = m0 if e == 0 else m1
            if m < -1e-12:
                continue
            lo4, hi4 = C[_LO + 4], C[_HI + 4]
            if cfg[e, 4] < lo4 - 1e-12 or cfg[e, 4] > hi4 + 1e-12:
                continue
            if cfg[e, 0] < C[_LO] - 1e-12 or cfg[e, 0] > C[_HI] + 1e-12:
                continue
            dup = False
            for k in range(n):
                dmax = 0.0
                for j in range(5):
                    dmax = max(dmax, abs(out[k, j] - cfg[e, j]))
                if dmax <= 1e-9:
                    dup = True
            if not dup:
                for j in range(5):
                    out[n, j] = cfg[e, j]
                n += 1
    return n


@njit(cache=_CACHE)
def analytic_many(C, P, Aax, iters):
    """analytic_query for every row: (Q, 8, 5) configurations (NaN beyond each row's count)
    and the counts (Q,) (-1 for axes along the pan axis)."""
    Q = P.shape[0]
    out = np.full((Q, 8, 5), np.nan)
    count = np.empty(Q, dtype=np.int64)
    cfg = np.empty((2, 5))
    for i in range(Q):
        count[i] = analytic_query(
            C, P[i, 0], P[i, 1], P[i, 2], Aax[i, 0], Aax[i, 1], Aax[i, 2], iters, out[i], cfg
        )
    return out, count


@njit(cache=_CACHE)
def configurations_many(C, P, q0, q4, beta):
    """For rows of (point, pan, roll, beta): the configuration of the elbow branch with the
    larger margin (N, 5) and whether it is inside the limits (N,)."""
    N = P.shape[0]
    out = np.empty((N, 5))
    ok = np.zeros(N, dtype=np.bool_)
    cfg = np.empty((2, 5))
    for i in range(N):
        if not math.isfinite(beta[i]):
            continue
        m0, m1 = configurations(C, P[i, 0], P[i, 1], P[i, 2], q0[i], q4[i], beta[i], cfg)
        e = 0 if m0 >= m1 else 1
        if max(m0, m1) >= -1e-12:
            ok[i] = True
            for j in range(5):
                out[i, j] = cfg[e, j]
    return out, ok


@njit(cache=_CACHE)
def margins_many(C, P1, G, beta):
    """margins for every row: P1 (n, 2+) targets and G (n, 2+) wrist-to-tool vectors at
    beta = 0 in J1, beta (n,). Returns the margins of both elbow branches (n, 2) and their
    q1..q3 (n, 2, 3)."""
    n = P1.shape[0]
    m = np.empty((n, 2))
    q = np.empty((n, 2, 3))
    for i in range(n):
        m0, m1 = margins(C, P1[i, 0], P1[i, 1], G[i, 0], G[i, 1], beta[i], q[i])
        m[i, 0], m[i, 1] = m0, m1
    return m, q


@njit(cache=_CACHE)
def _corner_point(F, k, q4, out):
    """The tool point (out[0:3], in the pan frame after the pan's rotation) and axis
    (out[3:6], J1 coordinates) of corner k of F (flex_corners) at roll q4."""
    c, s = math.cos(q4), math.sin(q4)
    for j in range(3):
        out[j] = F[k, 0, j] + F[k, 1, j] * c + F[k, 2, j] * s
        out[3 + j] = F[k, 3, j] + F[k, 4, j] * c + F[k, 5, j] * s


@njit(cache=_CACHE)
def _corner_rolls(F, k, yz, ry, lo4, hi4, rolls):
    """Candidate rolls of corner k for a target at height yz and radius ry (pan frame):
    the roots of the height equation (a sinusoid in q4); where the height does not move
    with the roll (the roll axis along the pan axis), the roots of the radius equation
    (sampled, then bisected); where neither moves (the tool point on the roll axis), the
    ends of the roll range and its middle. Returns their number."""
    az_c, az_s = F[k, 1, 2], F[k, 2, 2]
    amp = math.hypot(az_c, az_s)
    if amp > 1e-12:
        x = (yz - F[k, 0, 2]) / amp
        if abs(x) > 1.0 + 1e-9:
            return 0
        phi = math.atan2(az_s, az_c)
        d = math.acos(min(1.0, max(-1.0, x)))
        rolls[0], rolls[1] = phi + d, phi - d
        return 2
    out = np.empty(6)
    n = 0
    f_prev = 0.0
    t_prev = lo4
    for i in range(73):
        t = lo4 + (hi4 - lo4) * i / 72.0
        _corner_point(F, k, t, out)
        f = math.hypot(out[0], out[1]) - ry
        if i > 0 and (f == 0.0 or (f > 0.0) != (f_prev > 0.0)) and n < 8:
            a, b, fa = t_prev, t, f_prev
            for _ in range(60):
                m = 0.5 * (a + b)
                _corner_point(F, k, m, out)
                fm = math.hypot(out[0], out[1]) - ry
                if (fm > 0.0) == (fa > 0.0):
                    a, fa = m, fm
                else:
                    b = m
            rolls[n] = 0.5 * (a + b)
            n += 1
        f_prev, t_prev = f, t
    if n == 0:
        rolls[0], rolls[1], rolls[2] = lo4, hi4, 0.5 * (lo4 + hi4)
        n = 3
    return n


@njit(cache=_CACHE)
def flex_corners_many(C, F, P, centres, blo, bhi, tol):
    """The configurations with shoulder_lift, elbow_flex and wrist_flex each at a limit
    (the corners F of :attr:`planner.analytic.PlanarArm.flex_corners`) that put the tool
    point within tol [m] of each target P (Q, 3), inside the pan and roll limits: per
    target, the one whose tool axis is nearest its band (centre centres[i], angles
    blo[i] .. bhi[i]).

    The height and the distance from the pan axis of a corner's tool point depend on the
    roll alone: the roll comes from the height (or the distance), the pan from the
    azimuth. Returns (q (Q, 5), axes (Q, 3), found (Q,)); rows without one hold NaN."""
    Q = P.shape[0]
    q = np.full((Q, 5), math.nan)
    axes = np.full((Q, 3), math.nan)
    found = np.zeros(Q, dtype=np.bool_)
    rolls = np.empty(8)
    out = np.empty(6)
    lo0, hi0, lo4, hi4 = C[_LO], C[_HI], C[_LO + 4], C[_HI + 4]
    for i in range(Q):
        yx, yy, yz = pan_frame_point(C, P[i, 0], P[i, 1], P[i, 2])
        ry = math.hypot(yx, yy)
        best = math.inf
        for k in range(8):
            n = _corner_rolls(F, k, yz, ry, lo4, hi4, rolls)
            for r in range(n):
                q4 = wrap_mid(rolls[r], lo4, hi4)
                if q4 < lo4 or q4 > hi4:
                    continue
                _corner_point(F, k, q4, out)
                rY = math.hypot(out[0], out[1])
                if math.hypot(out[2] - yz, rY - ry) > tol:
                    continue
                # the pan that turns the tool point to the target's azimuth (any pan on
                # the pan axis itself)
                q0 = 0.0
                if rY > 1e-12 and ry > 1e-12:
                    q0 = math.atan2(yy, yx) - math.atan2(out[1], out[0])
                q0 = wrap_mid(q0, lo0, hi0)
                if q0 < lo0 or q0 > hi0:
                    continue
                bx, by, bz = base_from_j1(C, q0, out[3], out[4], out[5])
                d = band_dist(
                    bx * centres[i, 0] + by * centres[i, 1] + bz * centres[i, 2], blo[i], bhi[i]
                )
                if d < best:
                    best = d
                    found[i] = True
                    q[i, 0], q[i, 4] = q0, q4
                    q[i, 1], q[i, 2], q[i, 3] = F[k, 6, 0], F[k, 6, 1], F[k, 6, 2]
                    axes[i, 0], axes[i, 1], axes[i, 2] = bx, by, bz
    return q, axes, found
