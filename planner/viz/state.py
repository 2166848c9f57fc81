"""What the page shows for a target: a pure function of the target pose and the mode.

:func:`view_state` takes a :class:`ViewRequest` (tool point and approach in the robot base
frame, exact-position or weighted mode, the weights, the verdict's tolerances) and returns
a :class:`ViewState`: the IK answer (the same call as ``planner ik``), the figures the page
displays, the verdict and the colour of the approach arrow, and the poses of every body and
of the arm plane in the world, ready to draw. Nothing here needs a browser or viser.

The server splits it in two steps so that the arm moves before the slower verdict is known:
:func:`solve_view` (exact IK, figures, poses) then :func:`judge_view` (the verdict);
``view_state(robot, request) == judge_view(robot, solve_view(robot, request))``.
"""

from __future__ import annotations

import math
import threading
import weakref
from dataclasses import dataclass, field, replace
from typing import cast

import mujoco
import numpy as np

from planner.analytic import planar_arm
from planner.approach import ApproachSet, ExactApproach, best_approach
from planner.errors import InputError
from planner.ik import DEFAULT_WEIGHTS, IKResult, check_weights, solve_ik
from planner.model import Robot
from planner.problem import MIN_TOLERANCE_DEG, MIN_TOLERANCE_MM
from planner.verdict import Verdict, judge_target

__all__ = [
    "DEFAULT_TOLERANCE_DEG",
    "DEFAULT_TOLERANCE_MM",
    "VERDICT_COLOURS",
    "ViewRequest",
    "ViewState",
    "approach_from_wxyz",
    "body_poses",
    "judge_view",
    "matrix_to_wxyz",
    "plane_pose",
    "request_from_gizmo",
    "solve_view",
    "verdict_figures",
    "verdict_text",
    "view_state",
    "wxyz_for_axis",
    "wxyz_to_matrix",
]

DEFAULT_TOLERANCE_DEG = 2.0
"""Approach tolerance [deg] of the verdict for a dragged target (a problem's own otherwise)."""
DEFAULT_TOLERANCE_MM = 2.0
"""Position tolerance [mm] of the verdict for a dragged target."""

VERDICT_COLOURS: dict[str, tuple[int, int, int]] = {
    "works": (46, 160, 67),
    "marginal": (255, 176, 0),
    "impossible": (214, 39, 40),
    "pending": (150, 150, 150),
}
"""Arrow colours (r, g, b): green works, amber marginal, red impossible, grey not judged."""


# ----------------------------------------------------------------------- rotations


def wxyz_to_matrix(wxyz) -> np.ndarray:
    """(3, 3) rotation of a quaternion (w, x, y, z); normalised first."""
    q = np.asarray(wxyz, dtype=float).reshape(4)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < 1e-12:
        raise InputError(f"orientation quaternion must be finite and non-zero, got {wxyz!r}")
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q / n)
    return R.reshape(3, 3)


def matrix_to_wxyz(R: np.ndarray) -> np.ndarray:
    """(4,) quaternion (w, x, y, z), w >= 0, of a rotation matrix (3, 3)."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q if q[0] >= 0 else -q


def approach_from_wxyz(wxyz) -> np.ndarray:
    """The approach axis of the target gizmo: its local z axis, (3,) unit."""
    return wxyz_to_matrix(wxyz)[:, 2].copy()


def wxyz_for_axis(axis, previous_wxyz=None) -> np.ndarray:
    """A gizmo orientation whose z axis is ``axis``.

    With ``previous_wxyz``, the smallest rotation that takes the previous z axis to
    ``axis``, applied to the previous orientation (the gizmo does not spin about the
    arrow); otherwise x is chosen horizontal where it can be.
    """
    a = np.asarray(axis, dtype=float).reshape(3)
    n = float(np.linalg.norm(a))
    if not math.isfinite(n) or n < 1e-12:
        raise InputError(f"approach axis must be three finite numbers, not zero: {axis!r}")
    a = a / n
    if previous_wxyz is not None:
        R0 = wxyz_to_matrix(previous_wxyz)
        z0 = R0[:, 2]
        k = np.cross(z0, a)
        s, c = float(np.linalg.norm(k)), float(z0 @ a)
        if s < 1e-12 and c > 0:
            return matrix_to_wxyz(R0)
        if s < 1e-12:  # turned right round: half a turn about the gizmo's x axis
            k, s = R0[:, 0], 0.0
        else:
            k = k / s
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        Rk = np.eye(3) + s * K + (1 - c) * (K @ K)
        return matrix_to_wxyz(Rk @ R0)
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, a)
    x /= np.linalg.norm(x)
    y = np.cross(a, x)
    return matrix_to_wxyz(np.column_stack([x, y, a]))


# ----------------------------------------------------------------------- the request


@dataclass(frozen=True, eq=False)
class ViewRequest:
    """What the user asks on the page.

    Attributes:
        target: (3,) tool point [m], robot base frame.
        approach: the required approach set (base frame); a plain axis becomes
            ``ApproachSet.single(axis)``, exactly as ``planner ik --approach`` does.
        exact_position: keep the tool point on the target (``planner ik --exact-position``)
            instead of the weighted trade-off.
        weights: (w_p [1/m^2], w_a) of the weighted mode (``planner ik --weights``).
        tolerance_deg, tolerance_mm: the verdict's tolerances.
        solver: the NLP solver, as ``planner ik --solver``.
        label: the problem target this came from ("" for a dragged target).
    """

    target: np.ndarray
    approach: ApproachSet
    exact_position: bool = False
    weights: tuple[float, float] = DEFAULT_WEIGHTS
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    tolerance_mm: float = DEFAULT_TOLERANCE_MM
    solver: str = "auto"
    label: str = ""

    def __post_init__(self) -> None:
        t = np.asarray(self.target, dtype=float).reshape(-1)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise InputError(f"target must be three finite numbers [m], got {self.target!r}")
        t = t.copy()
        t.setflags(write=False)
        object.__setattr__(self, "target", t)
        a = self.approach
        if not isinstance(a, ApproachSet):
            a = ApproachSet.single(np.asarray(a, dtype=float))
        object.__setattr__(self, "approach", a)
        object.__setattr__(self, "weights", check_weights(self.weights))
        for name, least in (
            ("tolerance_deg", MIN_TOLERANCE_DEG),
            ("tolerance_mm", MIN_TOLERANCE_MM),
        ):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= least):
                raise InputError(f"{name} must be finite and >= {least:g}, got {v!r}")
            object.__setattr__(self, name, v)
        if self.solver not in ("auto", "ipopt", "newton"):
            raise InputError(f"unknown solver {self.solver!r}; use auto, ipopt or newton")

    @property
    def mode(self) -> str:
        return "exact" if self.exact_position else "weighted"


def request_from_gizmo(robot: Robot, position_world, wxyz_world, **options) -> ViewRequest:
    """The request for a gizmo pose in the world: its origin is the tool point, its z axis
    the approach axis; both turned into the robot base frame.

    ``options`` are the other :class:`ViewRequest` fields.
    """
    T_base_world = np.linalg.inv(robot.T_world_base)
    p = np.asarray(position_world, dtype=float).reshape(3)
    a = approach_from_wxyz(wxyz_world)
    return ViewRequest(
        target=T_base_world[:3, :3] @ p + T_base_world[:3, 3],
        approach=T_base_world[:3, :3] @ a,
        **options,
    )


# ----------------------------------------------------------------------- poses


_DATA: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_DATA_LOCK = threading.Lock()


def body_poses(robot: Robot, q) -> np.ndarray:
    """(nbody, 4, 4) pose of every body of the robot's model in the world for joint angles
    q (5,) [rad] (the other joints of the model at their reference position), by MuJoCo's
    own forward kinematics."""
    q = np.asarray(q, dtype=float).reshape(5)
    model = robot.model
    with _DATA_LOCK:
        data = _DATA.get(robot)
        if data is None:
            data = mujoco.MjData(model)
            _DATA[robot] = data
        data.qpos[:] = model.qpos0
        data.qpos[np.asarray(robot.chain.qpos_adr)] = q
        mujoco.mj_kinematics(model, data)
        T = np.zeros((model.nbody, 4, 4))
        T[:, :3, :3] = data.xmat.reshape(-1, 3, 3)
        T[:, :3, 3] = data.xpos
        T[:, 3, 3] = 1.0
    return T


def plane_pose(robot: Robot, q) -> np.ndarray:
    """(4, 4) pose in the base frame of the arm plane at joint angles q (5,) [rad].

    The plane is perpendicular to the flex axes (normal the shoulder_lift axis) through the
    tool point, so it holds the tool axis: every approach the arm can take at that pan. The
    frame's origin is the foot of the pan axis in that plane at the height of the base
    frame's origin, z along the pan axis pointing up, x horizontal along the plane, away
    from the pan axis towards the tool, y the plane's normal.
    """
    F = robot.joint_frames(np.asarray(q, dtype=float).reshape(5))
    up = robot.chain.A[0, :3, 2]  # the pan axis, pointed up
    up = up / np.linalg.norm(up) * (1.0 if up[2] >= 0 else -1.0)
    n = F[1, :3, 2] - (F[1, :3, 2] @ up) * up
    n = n / np.linalg.norm(n)
    x = np.cross(n, up)
    pan = robot.chain.A[0, :3, 3]
    if (F[5, :3, 3] - pan) @ x < 0:
        x, n = -x, -n
    o = pan - ((pan - F[5, :3, 3]) @ n) * n
    o = o - (o @ up) * up  # down to the height of the base origin
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(up, x), up])
    T[:3, 3] = o
    return T


# ----------------------------------------------------------------------- the state


@dataclass(frozen=True, eq=False)
class ViewState:
    """What the page shows for one request.

    Attributes:
        request: the request it answers.
        ik: the IK result, the same call as ``planner ik`` for the same input.
        figures: the displayed numbers, in ``planner ik --json``'s units and names:
            ``q_deg`` (joint name -> deg), ``position_error_mm``, ``approach_error_deg``,
            ``lower_bound_deg`` (None when the target is out of reach), ``status``.
        T_world_bodies: (nbody, 4, 4) pose of every body of the model, world frame.
        T_world_plane: (4, 4) pose of the arm plane (see :func:`plane_pose`), world frame.
        T_world_tool: (4, 4) the tool frame at the configuration, world frame.
        verdict: the verdict for the request's tolerances, or None before
            :func:`judge_view`.
        exact: the exact-position analysis shared by the IK and the verdict.
    """

    request: ViewRequest
    ik: IKResult
    figures: dict
    T_world_bodies: np.ndarray = field(repr=False)
    T_world_plane: np.ndarray = field(repr=False)
    T_world_tool: np.ndarray = field(repr=False)
    verdict: Verdict | None = None
    exact: ExactApproach | None = field(default=None, repr=False)

    @property
    def q(self) -> np.ndarray:
        """(5,) joint angles [rad]."""
        return self.ik.q

    @property
    def verdict_name(self) -> str:
        """ "works", "marginal", "impossible", or "pending" before the verdict is known."""
        return self.verdict.verdict if self.verdict is not None else "pending"

    @property
    def arrow_colour(self) -> tuple[int, int, int]:
        return VERDICT_COLOURS[self.verdict_name]


def _figures(robot: Robot, r: IKResult) -> dict:
    return {
        "q_deg": {n: math.degrees(float(v)) for n, v in zip(robot.joint_names, r.q, strict=True)},
        "position_error_mm": r.position_error_mm,
        "approach_error_deg": r.approach_error_deg,
        "lower_bound_deg": r.lower_bound_deg if math.isfinite(r.lower_bound_rad) else None,
        "status": r.status,
    }


def solve_view(robot: Robot, request: ViewRequest) -> ViewState:
    """The exact IK for the request and everything drawn from it; no verdict yet."""
    ex = cast(ExactApproach, best_approach(planar_arm(robot), request.target, request.approach))
    ik = solve_ik(
        robot,
        request.target,
        request.approach,
        request.weights,
        exact_position=request.exact_position,
        solver=request.solver,
        exact=ex,
    )
    return ViewState(
        request=request,
        ik=ik,
        figures=_figures(robot, ik),
        T_world_bodies=body_poses(robot, ik.q),
        T_world_plane=robot.T_world_base @ plane_pose(robot, ik.q),
        T_world_tool=robot.T_world_base @ robot.fk(ik.q),
        exact=ex,
    )


def judge_view(robot: Robot, state: ViewState) -> ViewState:
    """The state with its verdict (:func:`planner.verdict.judge_target` at the request's
    tolerances)."""
    rq = state.request
    v = judge_target(
        robot, rq.target, rq.approach, rq.tolerance_deg, rq.tolerance_mm, exact=state.exact
    )
    return replace(state, verdict=v)


def view_state(robot: Robot, request: ViewRequest) -> ViewState:
    """Everything the page shows for a request: IK, figures, poses and verdict."""
    return judge_view(robot, solve_view(robot, request))


def verdict_figures(v: Verdict, request: ViewRequest) -> dict:
    """The verdict's own figures, in ``planner check --json``'s names: the best approach
    error with the tool point within the position tolerance and the position error there,
    the attained and the certified (lower bound) error with the tool point exactly on the
    target, and the tolerances they were judged against."""

    def deg(rad: float) -> float | None:
        return math.degrees(rad) if math.isfinite(rad) else None

    return {
        "verdict": v.verdict,
        "approach_error_deg": math.degrees(v.approach_error_rad),
        "position_error_mm": 1000.0 * v.position_error_m,
        "exact_error_deg": deg(v.exact_error_rad),
        "lower_bound_deg": deg(v.lower_bound_rad),
        "tolerance_deg": request.tolerance_deg,
        "tolerance_mm": request.tolerance_mm,
        "reason": v.reason_text,
    }


def verdict_text(f: dict) -> str:
    """The sentence beside the verdict, from :func:`verdict_figures` only: the figures the
    verdict rests on, each named (the exact-position bound may exceed the error allowed
    by the position tolerance, so it is said with the tool point exactly on target)."""
    text = (
        f"best approach error {f['approach_error_deg']:.3f} deg with the tool point "
        f"{f['position_error_mm']:.3f} mm off the target (tolerances {f['tolerance_deg']:g} "
        f"deg, {f['tolerance_mm']:g} mm)"
    )
    if f["lower_bound_deg"] is not None:
        text += f"; exactly on the target: at least {f['lower_bound_deg']:.3f} deg (certified)"
    else:
        text += "; the tool point cannot reach the target exactly"
    return f"{text}; {f['reason']}"
