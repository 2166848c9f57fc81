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

from planner._lazy import lazy_exports

__all__ = [
    "BasePlacement",
    "DriveLimits",
    "DrivePiece",
    "DrivePlan",
    "Fix",
    "FixturePlacement",
    "FloorObstacles",
    "LandingStats",
    "OdometrySpread",
    "RadialReach",
    "STATUSES",
    "SUCCESS_THRESHOLD",
    "SolverLog",
    "TRAVEL_POSE_DEG",
    "TargetCheck",
    "TurntableSolution",
    "build_base_model",
    "build_fixture_model",
    "choose_turntable_angle",
    "fix_for",
    "fix_kinds",
    "fix_record",
    "fixes_for",
    "floor_obstacles",
    "footprint_radius",
    "landing_success",
    "odometry_spread",
    "place_base",
    "place_fixture",
    "plan_drive",
    "radial_reach",
    "travel_envelope",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.placement.base": ("build_base_model", "footprint_radius", "place_base"),
        "planner.placement.drive": (
            "DriveLimits",
            "DrivePiece",
            "DrivePlan",
            "FloorObstacles",
            "TRAVEL_POSE_DEG",
            "floor_obstacles",
            "plan_drive",
            "travel_envelope",
        ),
        "planner.placement.fix": ("Fix", "fix_for", "fix_record", "fixes_for"),
        "planner.problem.schema": ("fix_kinds",),
        "planner.placement.fixture": ("build_fixture_model", "place_fixture"),
        "planner.placement.landing": ("LandingStats", "SUCCESS_THRESHOLD", "landing_success"),
        "planner.placement.odometry": ("odometry_spread",),
        "planner.placement.reach": ("RadialReach", "radial_reach"),
        "planner.placement.results": (
            "BasePlacement",
            "FixturePlacement",
            "OdometrySpread",
            "STATUSES",
            "SolverLog",
            "TargetCheck",
            "TurntableSolution",
        ),
        "planner.placement.turntable": ("choose_turntable_angle",),
    },
)
