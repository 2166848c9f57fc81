"""The weighted IK problem as a CasADi NLP, and IPOPT on it.

The problem, for a target tool point p* [m] and a required approach a* (unit):

    minimise    w_p |p(q) - p*|^2 + w_a |a(q) - a*|^2 + w_r |x(q) - x*|^2
    subject to  lower <= q <= upper                     (and p(q) = p* in exact mode)

with p(q) the tool point, a(q) the tool (approach) axis and x(q) the jaw direction (tool x).
:func:`build_ik_nlp` builds it; :func:`solve_ipopt` solves it from given seeds. The default
solver (:func:`planner.ik.solve_ik`) runs a compiled projected Newton method on the same
cost and hands any seed that fails the optimality check to IPOPT here.
"""

from __future__ import annotations

import weakref
from typing import Any

import casadi as ca
import numpy as np

from planner.kinematics import fk_casadi
from planner.model import Robot

__all__ = ["IPOPT_OPTIONS", "build_ik_nlp", "ipopt_solver", "solve_ipopt"]


def build_ik_nlp(robot: Robot, exact_position: bool = False) -> dict:
    """The weighted IK problem as a CasADi NLP with parameters.

    Parameters ``P`` (16,): p* (3), a* (3), x* (3), q_ref (5), then w_p, w_a... packed as
    ``[p*, a*, x*, q_ref, w_p, w_a, w_r, w_q]`` (17 values in all). In exact mode the
    constraint ``p(q) - p* = 0`` is added and w_p is unused.

    Returns:
        dict with ``nlp`` (x, p, f, g), ``lbg``/``ubg`` and the bounds ``lbx``/``ubx``.
    """
    f = fk_casadi(robot.chain)
    q = ca.SX.sym("q", 5)
    P = ca.SX.sym("P", 17)
    T = f(q)
    p, a, x = T[:3, 3], T[:3, 2], T[:3, 0]
    ps, as_, xs, qref = P[0:3], P[3:6], P[6:9], P[9:14]
    wp, wa, wr, wq = P[14], P[15], P[16], 0
    cost = wa * ca.sumsqr(a - as_) + wr * ca.sumsqr(x - xs)
    nlp = {"x": q, "p": P}
    if exact_position:
        nlp["g"] = p - ps
        lbg = ubg = np.zeros(3)
    else:
        cost = cost + wp * ca.sumsqr(p - ps)
        lbg = ubg = np.zeros(0)
    del wq, qref
    nlp["f"] = cost
    return {
        "nlp": nlp,
        "lbg": lbg,
        "ubg": ubg,
        "lbx": robot.lower.copy(),
        "ubx": robot.upper.copy(),
    }


_IPOPT: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "print_time": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-12,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.max_iter": 300,
    # IPOPT relaxes bounds by 1e-8 by default: its answers left the joint limits by up to
    # 3e-8 rad (and so beat the limits-respecting optimum by ~1e-8 in cost)
    "ipopt.bound_relax_factor": 0.0,
}
"""IPOPT's options for the IK NLP (read when a robot's solver is first built)."""


def ipopt_solver(robot: Robot, exact_position: bool):
    cache = _IPOPT.setdefault(robot, {})
    if exact_position not in cache:
        prob = build_ik_nlp(robot, exact_position)
        opts = dict(IPOPT_OPTIONS)
        cache[exact_position] = (ca.nlpsol("ik", "ipopt", prob["nlp"], opts), prob)
    return cache[exact_position]


def solve_ipopt(robot, Q, ps, as_, xs, wp, wa, wr, exact_position=False):
    solver, prob = ipopt_solver(robot, exact_position)
    P = np.concatenate([ps, as_, xs, np.zeros(5), [wp, wa, wr]])
    out_q, out_c, out_ok = [], [], []
    for q0 in Q:
        sol = solver(x0=q0, p=P, lbx=prob["lbx"], ubx=prob["ubx"], lbg=prob["lbg"], ubg=prob["ubg"])
        st = solver.stats()
        out_q.append(np.array(sol["x"]).reshape(-1))
        out_c.append(float(sol["f"]))
        out_ok.append(bool(st.get("success", False)))
    return np.array(out_q), np.array(out_c), np.array(out_ok)
