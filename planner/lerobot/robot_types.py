"""LeRobot's robot types: which built-in robot recorded a dataset, and in which units.

``meta/info.json`` names the robot LeRobot recorded with (``robot_type``, the driver's
``name``) but not the unit mode of its arm joints. What each lerobot release wrote:

============================  ==========================  ==============================
robot_type                    lerobot releases            arm joints by default
============================  ==========================  ==============================
``so100_follower``,           0.3.x (v2.1), 0.4.0-0.4.2   -100..100 (``use_degrees=False``)
``so101_follower``            (v3.0)
``so_follower`` (SO-100 and   0.4.3 (v3.0)                -100..100
SO-101 alike)                 0.4.4 and later (v3.0)      degrees
``bi_so100_follower``         0.3.x, 0.4.0-0.4.2          -100..100, ``left_``/``right_``
``bi_so_follower``            0.4.3; 0.4.4 and later      -100..100; degrees
``koch_follower``             every release               -100..100
``lekiwi``, ``lekiwi_client`` 0.3.x-0.5.x; 0.6 and later  -100..100; degrees
``so100``, ``so101``,         before 0.3 (v2.0, v2.1)     unknown here (degrees of the
``koch``, ``koch_bimanual``                               old calibration)
``so100_leader`` ...          the leader arms' names      unknown here
============================  ==========================  ==============================

The leader (teleoperation) arms are the same arms: ``so100_leader``, ``so101_leader``,
``so_leader``, ``koch_leader``, ``bi_so100_leader``, ``bi_so_leader``. A ``robot_type``
of null or ``"unknown"`` (what lerobot writes for a dataset recorded or ported without a
robot) names no robot (:func:`names_no_robot`); any other name the table does not hold is
unknown, and :func:`unknown_type_hint` suggests the closest known one.

``use_degrees`` was a command-line option in every release, so a default is only a
default. :func:`recorded_units` says what can be known: the mode when the data proves it
(an arm value beyond +-100 cannot be -100..100; servo readings that all sit on the
degree mode's step of 360/4095 deg); else the default of the releases that wrote this
``robot_type`` into this ``codebase_version`` (for ``so_follower``, the default of every
release since 0.4.4, as 0.4.3's five weeks are the exception; the basis says so); and
otherwise that it cannot tell (the SO arms' v2.x datasets, LeKiwi before 0.6). The
gripper is 0..100 in every release.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass

import numpy as np

from planner.lerobot.units import DEFAULT_MAX_RES, NormMode

__all__ = [
    "BIMANUAL_ARMS",
    "LEROBOT_ROBOT_TYPES",
    "LeRobotType",
    "UnitsEvidence",
    "degrees_proof",
    "lerobot_type",
    "NO_ROBOT_TYPES",
    "names_no_robot",
    "recorded_units",
    "robot_type_for",
    "unknown_type_hint",
]

BIMANUAL_ARMS = ("left", "right")
"""The arm prefixes of LeRobot's bimanual robots (``left_shoulder_pan.pos`` ...)."""


@dataclass(frozen=True)
class LeRobotType:
    """One of LeRobot's robot types.

    Attributes:
        name: the ``robot_type`` LeRobot writes.
        robots: the built-in robots it can be.
        bimanual: True for two arms with ``left_``/``right_`` feature names.
        default_v2: the arm joints' default mode in codebase v2.x datasets, or None when
            no v2.x release wrote this type.
        default_v3: the default in v3.x datasets, or None when releases disagree.
        history: the defaults in words (for messages).
    """

    name: str
    robots: tuple[str, ...]
    bimanual: bool
    default_v2: NormMode | None
    default_v3: NormMode | None
    history: str


_M100 = NormMode.RANGE_M100_100
_DEG = NormMode.DEGREES
_SO_OLD = "lerobot 0.3.x to 0.4.2 record the SO arms in -100..100 unless use_degrees=true"
_SO_NEW = (
    "lerobot 0.4.4 and later record so_follower in degrees (0.4.3 in -100..100) unless "
    "use_degrees says otherwise"
)
_KIWI = "lerobot before 0.6 records LeKiwi in -100..100, 0.6 and later in degrees"
_OLD = (
    "lerobot before 0.3 recorded it in degrees of its own calibration, whose zero pose is "
    "not today's; the planner knows no default for it"
)
_LEADER = "a leader arm's recording; the planner knows no default for it"

LEROBOT_ROBOT_TYPES: dict[str, LeRobotType] = {
    t.name: t
    for t in (
        LeRobotType("so_follower", ("so101", "so100"), False, None, _DEG, _SO_NEW),
        LeRobotType("so101_follower", ("so101",), False, _M100, _M100, _SO_OLD),
        LeRobotType("so100_follower", ("so100",), False, _M100, _M100, _SO_OLD),
        LeRobotType("bi_so_follower", ("so101", "so100"), True, None, _DEG, _SO_NEW),
        LeRobotType("bi_so100_follower", ("so100",), True, _M100, _M100, _SO_OLD),
        LeRobotType(
            "koch_follower",
            ("koch",),
            False,
            _M100,
            _M100,
            "every lerobot release records Koch in -100..100 unless use_degrees=true",
        ),
        LeRobotType("lekiwi", ("lekiwi",), False, _M100, None, _KIWI),
        LeRobotType("lekiwi_client", ("lekiwi",), False, _M100, None, _KIWI),
        # lerobot before 0.3 named the robot by its config type, in degrees of an older
        # calibration whose zero pose is not today's: no default here
        LeRobotType("so100", ("so100",), False, None, None, _OLD),
        LeRobotType("so101", ("so101",), False, None, None, _OLD),
        LeRobotType("koch", ("koch",), False, None, None, _OLD),
        LeRobotType("koch_bimanual", ("koch",), True, None, None, _OLD),
        # the leader (teleoperation) arms: the same arms, their defaults not known here
        LeRobotType("so_leader", ("so101", "so100"), False, None, None, _LEADER),
        LeRobotType("so101_leader", ("so101",), False, None, None, _LEADER),
        LeRobotType("so100_leader", ("so100",), False, None, None, _LEADER),
        LeRobotType("koch_leader", ("koch",), False, None, None, _LEADER),
        LeRobotType("bi_so_leader", ("so101", "so100"), True, None, None, _LEADER),
        LeRobotType("bi_so100_leader", ("so100",), True, None, None, _LEADER),
    )
}

NO_ROBOT_TYPES = ("unknown",)
"""``robot_type`` values that name no robot: lerobot writes ``"unknown"`` for a dataset
made without one (``LeRobotDataset.create(robot_type=None)``, the v1 to v2 converter)."""

_WRITTEN = {"so101": "so_follower", "so100": "so_follower", "koch": "koch_follower"}


def lerobot_type(robot_type: str | None) -> LeRobotType | None:
    """The entry for a ``robot_type`` (None for types the planner does not know)."""
    return LEROBOT_ROBOT_TYPES.get(robot_type) if isinstance(robot_type, str) else None


def names_no_robot(robot_type: str | None) -> bool:
    """True for a ``robot_type`` that names no robot: null, empty or ``"unknown"``
    (:data:`NO_ROBOT_TYPES`)."""
    return not robot_type or robot_type.strip().lower() in NO_ROBOT_TYPES


def unknown_type_hint(robot_type: str) -> str:
    """``" (did you mean 'so101_follower'?)"`` for a ``robot_type`` close to a known one
    (a typo such as ``so10_follower``), else ""."""
    key = str(robot_type).strip().lower().replace("-", "_")
    if key in LEROBOT_ROBOT_TYPES and key != robot_type:
        return f" (did you mean {key!r}?)"
    close = difflib.get_close_matches(key, list(LEROBOT_ROBOT_TYPES), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def robot_type_for(robot_name: str, bimanual: bool = False) -> str:
    """The ``robot_type`` lerobot 0.4.4 writes for a built-in robot (``so_follower`` for
    both SO arms, ``lekiwi_client`` for LeKiwi, recorded through its client); a user's
    own robot keeps its name."""
    if robot_name == "lekiwi":
        return "lekiwi_client"
    name = _WRITTEN.get(robot_name, robot_name)
    return f"bi_{name}" if bimanual and name == "so_follower" else name


@dataclass(frozen=True)
class UnitsEvidence:
    """What a dataset says about its arm joints' unit mode.

    Attributes:
        mode: the mode, or None when it cannot be told.
        basis: why, in words (``"default of so_follower in lerobot 0.4.4 and later"``).
        proven: True when the data itself proves the mode.
    """

    mode: NormMode | None
    basis: str
    proven: bool = False


_STEP_TOL = 0.02  # of one servo step: float32 storage moves a reading by < 2e-4 steps
_MIN_DISTINCT = 20  # readings per joint before the step pattern counts
_MIN_JOINTS = 3


def degrees_proof(values_deg: np.ndarray, max_res: int = DEFAULT_MAX_RES) -> str | None:
    """Why ``values`` (N, 5), read as LeRobot degrees, must be degrees; None if unproven.

    - A value beyond +-100: LeRobot clamps -100..100 values into that range.
    - Servo readings in degree mode are ``(raw - mid) * 360 / max_res`` with a whole
      ``raw`` and ``mid`` whole or half-whole: when at least three joints each take 20 or
      more distinct values, all within 2 % of a step of that grid, the chance that
      -100..100 readings land there is below 1e-30 (except for calibrated ranges of
      exactly 2275 / k steps on every moving joint).
    """
    v = np.asarray(values_deg, dtype=float)
    if v.size == 0:
        return None
    peak = float(np.nanmax(np.abs(v)))
    if peak > 100.0 + 1e-3:
        return f"arm values reach {peak:.1f}, beyond the -100..100 of the normalised mode"
    steps = v * (max_res / 360.0)
    moving = 0
    for j in range(v.shape[1]):
        col = steps[:, j]
        col = col[np.isfinite(col)]
        distinct = np.unique(np.round(col, 3))
        if distinct.size < _MIN_DISTINCT:
            continue
        off = [np.abs(col - off - np.round(col - off)).max() for off in (0.0, 0.5)]
        if min(off) > _STEP_TOL:
            return None
        moving += 1
    if moving >= _MIN_JOINTS:
        return (
            f"every observation.state reading of {moving} moving joints sits on the "
            f"degree mode's servo step (360/{max_res} deg)"
        )
    return None


def recorded_units(
    codebase_version: str, robot_type: str | None, state_deg: np.ndarray | None = None
) -> UnitsEvidence:
    """The arm joints' unit mode of a dataset, as far as it can be known.

    Args:
        codebase_version: info.json's ``codebase_version`` (``"v2.1"``, ``"v3.0"``).
        robot_type: info.json's ``robot_type``.
        state_deg: (N, 5) the arm's observation.state values read as degrees, for the
            proofs of :func:`degrees_proof` (None: defaults only).
    """
    if state_deg is not None:
        proof = degrees_proof(state_deg)
        if proof is not None:
            return UnitsEvidence(NormMode.DEGREES, proof, proven=True)
    t = lerobot_type(robot_type)
    if t is None:
        what = f"robot_type {robot_type!r}" if robot_type else "no robot_type"
        return UnitsEvidence(None, f"{what}: the planner knows no default for it")
    version = str(codebase_version)
    if not re.fullmatch(r"v[123](\.\d+)*", version):
        # a format the planner does not know (a later release): its defaults are unknown
        return UnitsEvidence(
            None, f"codebase_version {version[:40]!r}: the planner knows no default for it"
        )
    v2 = version[:2] in ("v1", "v2")
    mode = t.default_v2 if v2 else t.default_v3
    if mode is None:
        return UnitsEvidence(None, f"{t.name} datasets of {codebase_version}: {t.history}")
    if t.name in ("so_follower", "bi_so_follower"):
        basis = f"default of {t.name} from lerobot 0.4.4 on (0.4.3 recorded -100..100)"
    else:
        basis = f"default of {t.name} in every lerobot release that wrote {codebase_version}"
    return UnitsEvidence(mode, basis)
