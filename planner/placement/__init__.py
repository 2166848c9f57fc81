"""The outer optimiser: fixture placement, turntable angle and LeKiwi base pose.

Each solver makes the required approach radial or vertical, verifies the winner with
exact IK, and says why when nothing works:

- :func:`place_fixture`: where to put and how to turn a workpiece on the table (SOCPs solved
  by Clarabel, SCP in the yaw, branch and bound over keep-out sides);
- :func:`choose_turntable_angle`: the turntable angle (closed form, then bisection on the
  exact IK);
- :func:`place_base`: where to park the LeKiwi base (the same machinery), with the
  odometry spread (:func:`odometry_spread`);
- :func:`fix_for`: whichever of these the problem file allows (for ``planner check``);
- :func:`plan_drive`: the LeKiwi base's drive to its pose, and :func:`landing_success`,
  how often the base's landings let the arm meet every tolerance.

Fixture and base placement run one outer loop (:mod:`planner.placement.outer`: scan,
bound, branch and bound, SCP trust region, polish) on their own programs.
"""

from planner.placement.base import build_base_model, footprint_radius, place_base
from planner.placement.drive import (
    TRAVEL_POSE_DEG,
    DriveLimits,
    DrivePiece,
    DrivePlan,
    FloorObstacles,
    floor_obstacles,
    plan_drive,
    travel_envelope,
)
from planner.placement.fix import Fix, fix_for, fix_kinds, fix_record, fixes_for
from planner.placement.fixture import build_fixture_model, place_fixture
from planner.placement.landing import SUCCESS_THRESHOLD, LandingStats, landing_success
from planner.placement.odometry import odometry_spread
from planner.placement.reach import RadialReach, radial_reach
from planner.placement.results import (
    STATUSES,
    BasePlacement,
    FixturePlacement,
    OdometrySpread,
    SolverLog,
    TargetCheck,
    TurntableSolution,
)
from planner.placement.turntable import choose_turntable_angle

__all__ = [
    "BasePlacement",
    "Fix",
    "FixturePlacement",
    "OdometrySpread",
    "RadialReach",
    "STATUSES",
    "SolverLog",
    "TargetCheck",
    "TurntableSolution",
    "build_base_model",
    "build_fixture_model",
    "choose_turntable_angle",
    "fix_for",
    "fix_kinds",
    "fix_record",
    "fixes_for",
    "footprint_radius",
    "odometry_spread",
    "place_base",
    "place_fixture",
    "radial_reach",
    "DriveLimits",
    "DrivePiece",
    "DrivePlan",
    "FloorObstacles",
    "LandingStats",
    "SUCCESS_THRESHOLD",
    "TRAVEL_POSE_DEG",
    "floor_obstacles",
    "landing_success",
    "plan_drive",
    "travel_envelope",
]
