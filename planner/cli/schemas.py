"""The documents every ``planner COMMAND --json`` prints, as pydantic models.

One model per command (:data:`COMMANDS`); ``python -m planner.cli.schemas`` writes their
JSON Schemas to ``docs/json/COMMAND.schema.json`` (``--check``: exit 1 when a file there is
not what the models give). The models forbid keys they do not name, so a key added to a
command's output without its schema fails the tests that validate real outputs.

The conventions (docs/json/README.md): one object at the top level, its lists under named
keys; joint dicts keyed by LeRobot's motor names (``shoulder_pan``; ``shoulder_pan.pos``
only in exported actions); one name per quantity (``approach_error_deg``,
``position_error_mm``, ``lower_bound_deg``); times in milliseconds (``*_ms``); no hyphens
in keys; null, never NaN or Infinity; a fix as data (kind, pose, residuals) beside its
words (``text``).

This module is not imported by the commands themselves (pydantic costs start-up time).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, RootModel, StringConstraints

from planner import settings

__all__ = [
    "COMMANDS",
    "SCHEMA_DIR",
    "schema_files",
    "validate_output",
    "main",
]

SCHEMA_DIR = Path(__file__).resolve().parents[2] / "docs" / "json"
"""Where the schema files live in a source checkout."""

Number = float | None
"""A figure, null where it has no finite value."""

JointName = Annotated[
    str,
    StringConstraints(
        pattern=r"^([a-z0-9]+_)*(shoulder_pan|shoulder_lift|elbow_flex|wrist_flex|wrist_roll)$"
    ),
]
"""A LeRobot motor name (``shoulder_pan``; LeKiwi's ``arm_shoulder_pan``), never a
feature name such as ``shoulder_pan.pos``."""

JointsDeg = dict[JointName, float]
"""Joint angles in LeRobot degrees, keyed by motor name."""

Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class Strict(BaseModel):
    """Every key named, no other."""

    model_config = ConfigDict(extra="forbid")


# --------------------------------------------------------------------- shared parts


class Pose(Strict):
    """A planar pose in the world: x, y [m] and yaw [deg]."""

    x_m: Number
    y_m: Number
    yaw_deg: Number


class Residuals(Strict):
    """The worst errors over the targets at a pose, checked with exact IK (the jaw error
    null where no target requires a jaw line)."""

    approach_error_deg: Number
    jaw_error_deg: Number
    position_error_mm: Number
    all_within_tolerance: bool


FixStatus = Literal[(*settings.PlacementStatus.words(), "error")]


class Fix(Strict):
    """A fix as data beside its words (``text``): what moves, where to, what is left."""

    kind: Literal["fixture", "turntable", "base", "handover"] | None
    status: FixStatus
    feasible: bool
    text: str = Field(description="the fix in words, as the text output prints it")
    workpiece: str | None = Field(
        description="the workpiece moved (fixture), or held by the helper (handover)"
    )
    pose: Pose | None = Field(description="where the workpiece or the base goes")
    angle_deg: Number = Field(description="the turntable's new angle")
    rotation_deg: Number = Field(description="the turntable's turn from its current angle")
    residuals: Residuals | None


# --------------------------------------------------------------------- describe


class Conventions(Strict):
    tool_frame: str
    tool_frame_chosen: str
    tool_axis: str
    jaw_axis: str
    tool_axis_off_roll_deg: float
    joint_names_from: str
    file_joint_names: dict[JointName, str]
    zero: str
    zero_offsets_deg: JointsDeg
    off_centre_joints: list[str]


class Describe(Strict):
    """``planner describe --json``: the arm's geometry (SI units as named)."""

    robot: str
    joint_names: list[JointName]
    joint_axes_at_zero: dict[JointName, Vector3]
    topology_ok: bool
    topology_issues: list[str]
    axis_angles_deg: dict[str, float]
    pan_axis_point_m: list[float]
    pan_axis_direction: Vector3
    arm_plane_normal: Vector3
    lateral_offsets_m: dict[str, float]
    tool_offset_from_roll_axis_m: float
    tool_along_roll_axis_m: float
    tool_point_side: str
    tool_offset_toward_moving_jaw_m: Number
    link_lengths_m: dict[str, float]
    joint_limits_deg: dict[JointName, Annotated[list[float], Field(min_length=2, max_length=2)]]
    max_horizontal_reach_m: float
    tool_height_range_m: Annotated[list[float], Field(min_length=2, max_length=2)]
    max_out_of_plane_axis: float
    samples: int
    conventions: Conventions


# --------------------------------------------------------------------- ik, sweep

IKStatus = Literal[settings.IKStatus.words()]


class IK(Strict):
    """``planner ik --json``: the best configuration for a target point and approach."""

    q_deg: JointsDeg
    position_error_mm: float
    approach_error_deg: float
    lower_bound_deg: Number = Field(description="certified, with the tool point on target")
    exact_error_deg: Number
    azimuth_error_deg: Number
    reachable: bool
    distance_to_reach_mm: float
    active_limits: list[str]
    status: IKStatus
    solver: str
    tool_point_m: Vector3
    tool_axis: Vector3
    solve_time_ms: float
    explanation: str


class SweepRow(Strict):
    offset_deg: float
    position_error_mm: float
    approach_error_deg: float
    lower_bound_deg: Number
    exact_error_deg: Number
    q_deg: JointsDeg
    status: IKStatus


class Sweep(Strict):
    """``planner sweep --json``: the approach error against the azimuth offset."""

    robot: str
    target_m: Vector3
    weights: Annotated[list[float], Field(min_length=2, max_length=2)]
    rows: list[SweepRow]


# --------------------------------------------------------------------- map

Grid = list[list[Number]]


class PlaneMap(Strict):
    """``planner map --json`` in the arm plane: rows per height."""

    robot: str
    approach: str
    mode: Literal["exact", "weighted"]
    radius_m: list[float]
    height_m: list[float]
    approach_error_deg: Grid
    position_error_mm: Grid
    lower_bound_deg: Grid


class DeskMap(Strict):
    """``planner map --desk --json``: rows per y."""

    robot: str
    mode: Literal["exact", "weighted"]
    frame: Literal["base", "mobile base"]
    height_m: float
    axis: Vector3
    x_m: list[float]
    y_m: list[float]
    approach_error_deg: Grid
    position_error_mm: Grid
    lower_bound_deg: Grid
    reachable: list[list[bool]]


class Map(RootModel[PlaneMap | DeskMap]):
    """``planner map --json``: the arm-plane map or, with --desk, the desk map."""


# --------------------------------------------------------------------- check


class CheckResult(Strict):
    file: str
    target: str
    verdict: Literal["works", "marginal", "impossible"]
    approach_error_deg: float
    jaw_error_deg: float | None
    position_error_mm: float
    lower_bound_deg: Number
    reason: str
    tolerance_deg: float
    tolerance_mm: float
    fix: Fix | None
    fix_landing: Landing | None = None
    status: Literal["optimal", "inaccurate"]
    q_deg: JointsDeg


class Check(Strict):
    """``planner check --json``: one result per target of every file, in file order."""

    results: list[CheckResult]


# --------------------------------------------------------------------- place, base


class TargetAtPose(Strict):
    target: str
    approach_error_deg: Number
    jaw_error_deg: Number
    lower_bound_deg: Number
    position_error_mm: Number
    within_tolerance: bool
    option: str
    reach_margin_mm: Number
    joint_margin_deg: Number
    q_deg: JointsDeg | None


class SolverLog(Strict):
    solver: str
    statuses: dict[str, int]
    programs: int
    scp_iterations: int
    branch_nodes: int
    time_ms: float
    reach_precompute_ms: float


PlacementStatus = Literal[settings.PlacementStatus.words()]


class PlacementCommon(Strict):
    file: str
    status: PlacementStatus
    feasible: bool
    reason: str
    text: str = Field(description="the fix in words")
    margins: dict[str, float | bool | str | None]
    residual_after: Residuals | None
    residual_before: Residuals | None
    targets: list[TargetAtPose]
    targets_before: list[TargetAtPose]
    solver: SolverLog | None


class PlacementError(Strict):
    """How precisely the workpiece is put down (the file's error_mm, error_deg)."""

    position_mm: Number
    yaw_deg: Number


class FixturePlacement(PlacementCommon):
    kind: Literal["fixture"]
    workpiece: str
    current_pose: Pose | None
    pose: Pose | None
    move_mm: Number
    turn_deg: Number
    placement_error: PlacementError


class TurntableAngle(PlacementCommon):
    kind: Literal["turntable"]
    current_angle_deg: float
    angle_deg: Number
    rotation_deg: Number
    feasible_intervals_deg: list[Annotated[list[Number], Field(min_length=2, max_length=2)]]
    margin_deg: Number


class OdometryStd(Strict):
    x_mm: Number
    y_mm: Number
    yaw_deg: Number


class Predicted(Strict):
    position_rms_mm: Number
    position_std_mm: list[Number]
    approach_rms_deg: Number


class MonteCarlo(Strict):
    samples: int
    seed: int
    position_rms_mm: Number
    position_p95_mm: Number
    approach_rms_deg: Number
    approach_p95_deg: Number
    checked_with_model: int


class Odometry(Strict):
    odometry_std: OdometryStd
    predicted: Predicted
    monte_carlo: MonteCarlo


class DriveLimits(Strict):
    speed_m_s: float
    yaw_rate_deg_s: float
    accel_m_s2: float
    yaw_accel_deg_s2: float


class DriveReplay(Strict):
    status: Literal["ok", "failed"]
    final_position_error_mm: Number
    final_yaw_error_deg: Number
    min_clearance_mm: Number
    nearest_obstacle: str | None
    required_clearance_mm: Number
    max_speed_m_s: Number
    max_yaw_rate_deg_s: Number
    max_accel_m_s2: Number
    max_yaw_accel_deg_s2: Number
    failures: list[str]


class Drive(Strict):
    """The LeKiwi's drive to the pose: its path, profile limits and clearance."""

    status: str
    reason: str
    length_m: Number
    turn_deg: Number
    duration_ms: Number
    waypoints: list[Pose]
    footprint_radius_mm: Number
    margin_mm: Number
    min_clearance_mm: Number
    nearest_obstacle: str | None
    limits: DriveLimits
    replay: DriveReplay | None = None


class LandingStd(Strict):
    x_mm: Number
    y_mm: Number
    yaw_deg: Number


class LandingFailures(Strict):
    azimuth: float
    pitch: float
    reach: float
    footprint: float
    scene: float = 0.0  # only where a target given in the base frame was checked


class Landing(Strict):
    """The seeded Monte Carlo of the base's landings and the arm's IK from each."""

    success_rate: float
    open_loop_success_rate: float
    reliable: bool
    threshold: float
    samples: int
    seed: int
    landing_std: LandingStd
    drive_m: Number
    turn_deg: Number
    approach_p95_deg: Number
    open_loop_position_p95_mm: Number
    open_loop_approach_p95_deg: Number
    failures: LandingFailures
    limiting: str | None
    target_success_rates: dict[str, float]
    suggestions: list[str]


class ScreenedPose(Strict):
    pose: Pose
    travel_m: Number
    drive_m: Number
    success_rate: Number


class Base(PlacementCommon):
    """``planner base --json``: where to park the LeKiwi base."""

    kind: Literal["base"]
    current_pose: Pose | None
    pose: Pose | None
    travel_m: Number
    pan_deg: list[Number]
    footprint_radius_mm: Number
    odometry: Odometry | None
    drive: Drive | None = None
    landing: Landing | None = None
    screened_poses: list[ScreenedPose] | None = None


class Place(Strict):
    """``planner place --json``: one fix per movable workpiece, then the turntable."""

    file: str
    fixes: list[FixturePlacement | TurntableAngle]


# --------------------------------------------------------------------- trajectory


class Phase(Strict):
    name: str
    start_ms: float
    stop_ms: float


class Clearance(Strict):
    object: str
    arm_geom: str
    clearance_mm: float
    time_ms: float
    workpiece: bool = Field(
        description="a part of the workpiece being grasped: the figure is the closest "
        "approach of the gripper outside the approach, dwell and retreat (where it may touch "
        "the part) and of the rest of the arm throughout"
    )


class Validation(Strict):
    status: Literal["ok", "outside_tolerance", "failed"]
    points: int
    grasp_position_m: Vector3
    approach_axis: Vector3
    approach_max_lateral_deviation_mm: float
    approach_max_axis_deviation_deg: float
    approach_near_max_axis_deviation_deg: float
    approach_near_distance_m: float
    approach_overshoot_mm: float
    pre_grasp_error_mm: float
    retreat_max_lateral_deviation_mm: Number
    min_clearance_mm: float
    min_clearance: Clearance | None
    clearances: list[Clearance]
    min_self_clearance_mm: float
    min_self_clearance: Clearance | None
    clearance_cap_mm: float
    max_joint_speed_rad_s: list[float]
    joint_speed_limit_rad_s: list[float]
    max_speed_ratio: float
    within_joint_limits: bool
    final_position_error_mm: float
    final_axis_error_deg: float
    final_jaw_error_deg: float | None
    meets_tolerances: bool
    failures: list[str]


class Gripper(Strict):
    action: Literal["grasp", "contact"]
    open_pct: float
    closed_pct: Number
    close_start_ms: Number
    close_stop_ms: Number


class LeRobotEpisode(Strict):
    root: str
    repo_id: str
    episode: int
    task: str
    replay: str = Field(description="the lerobot-replay command line")


class Plan(Strict):
    """One target's plan and its replay in MuJoCo."""

    target: str
    robot: str
    duration_ms: float
    samples: int
    rate_hz: float
    phases: list[Phase]
    mink_steps: int
    plan_time_ms: float
    goal_q_deg: JointsDeg
    fix: Fix | None
    validation: Validation
    gripper: Gripper
    out: str | None = None
    plot: str | None = None
    rrd: str | None = None
    lerobot: LeRobotEpisode | None = None
    drive: Drive | None = None
    landing: Landing | None = None
    drive_plot: str | None = None


class EpisodeWritten(Strict):
    episode: int
    target: str
    task: str


class LeRobotDataset(Strict):
    root: str
    repo_id: str | None
    episodes: list[EpisodeWritten]
    replay: str


class AllTargets(Strict):
    """``planner trajectory --all-targets --lerobot DIR --json``."""

    targets: list[Plan]
    lerobot: LeRobotDataset


class Trajectory(RootModel[Plan | AllTargets]):
    """``planner trajectory --json``: one target's plan, or with --all-targets every
    target's and the dataset written."""


# --------------------------------------------------------------------- diagnose


class DiagnosedBase(Strict):
    """Where a LeKiwi base drove during an episode (its recorded velocities integrated from
    the task's base pose): the path's length, the turn, its pose at the grasp, how far
    that moved the tool point, and the arm's best exact-position error and bound there."""

    travel_m: float
    turn_deg: float
    at_grasp: Pose
    moved_mm: float
    exact_error_deg: Number
    lower_bound_deg: Number


class DiagnosedEpisode(Strict):
    episode: int
    n_frames: int
    grasp_frame: int
    grasp_time_ms: float
    detection: Literal["gripper", "nearest"]
    tool_point_m: Vector3
    approach_axis: Vector3
    position_error_mm: float
    approach_error_deg: float
    verdict: Literal[settings.DemoVerdict.words()]
    reason: str
    base: DiagnosedBase | None = None


class DiagnosisSummary(Strict):
    episodes: int
    fine: int
    compensating: int
    off_target: int
    approach_error_deg_median: Number
    approach_error_deg_max: Number
    text: str


class Diagnose(Strict):
    """``planner diagnose --json``: every episode against the task's target."""

    dataset: str
    robot: str
    robot_type: str | None
    arm: Literal["left", "right"] | None
    target: str
    units: Literal["degrees", "range_m100_100"]
    units_basis: str
    target_point_m: Vector3
    approach_kind: str
    approach_axis: Vector3
    tolerance_deg: float
    tolerance_mm: float
    reachable: bool
    exact_error_deg: Number = Field(description="best approach error, tool point on target")
    lower_bound_deg: Number = Field(description="certified lower bound on exact_error_deg")
    exact_q_deg: JointsDeg | None
    episodes: list[DiagnosedEpisode]
    summary: DiagnosisSummary
    read_time_ms: float
    diagnose_time_ms: float
    rrd: str | None = None


# --------------------------------------------------------------------- handover

HandoverStatus = Literal[settings.PlacementStatus.words()]


class HandoverErrors(Strict):
    approach_error_deg: Number
    jaw_error_deg: Number
    position_error_mm: Number
    lower_bound_deg: Number


class HandoverHelper(Strict):
    side: Literal["left", "right"]
    q_deg: JointsDeg | None
    q_start_deg: JointsDeg
    jaw_reversed: bool
    exact_error_deg: Number
    joint_margin_deg: Number


class PartPose(Strict):
    """The held part's pose in the working arm's base frame."""

    x_m: float
    y_m: float
    z_m: float
    rpy_deg: Vector3


class HandoverMargins(Strict):
    arm_clearance_mm: Number
    joint_margin_deg: Number
    helper_joint_margin_deg: Number
    reach_margin_mm: Number
    scene_clearance_mm: Number


class HandoverTarget(Strict):
    target: str
    moved_by_helper: bool
    q_deg: JointsDeg | None
    approach_error_deg: Number
    jaw_error_deg: Number
    position_error_mm: Number
    lower_bound_deg: Number
    exact_error_deg: Number
    within_tolerance: bool
    tolerance_deg: float
    tolerance_mm: float
    residual_before: HandoverErrors
    residual_after: HandoverErrors
    joint_margin_deg: Number
    reach_margin_mm: Number
    arm_clearance_mm: Number
    closest_geoms: Annotated[list[str], Field(min_length=2, max_length=2)]
    scene_clearance_mm: Number


class GraspError(Strict):
    """The stated grasp error: how far the part may sit off the grasp, and be turned."""

    position_mm: float
    rotation_deg: float


class Linearised(Strict):
    position_error_mm: dict[str, float]
    approach_error_deg: float


class GraspMonteCarlo(Strict):
    samples: int
    seed: int
    open_loop_position_p95_mm: dict[str, float]
    open_loop_approach_p95_deg: dict[str, float]
    open_loop_success_rate: float
    reaimed_approach_p95_deg: dict[str, float]
    reaimed_success_rate: float


class HandoverRobustness(Strict):
    grasp_error: GraspError
    linearised: Linearised
    monte_carlo: GraspMonteCarlo | None


class HandoverSolver(Strict):
    solver: Literal["IPOPT"]
    holds_scanned: int
    starts: int
    converged: int
    statuses: dict[str, int]
    iterations: list[int]
    build_ms: float
    scan_ms: float
    nlp_ms: float
    verify_ms: float
    robustness_ms: float
    before_ms: float
    solve_ms: float
    total_ms: float


class PhaseReplay(Strict):
    passed: bool
    approach_max_lateral_deviation_mm: float
    min_clearance_mm: float
    max_speed_ratio: float
    failures: list[str]


class HandoverMotion(Strict):
    target: str
    passed: bool
    failures: list[str]
    duration_ms: float
    frames: int
    fps: float
    arm_clearance_mm: float
    helper_phase: PhaseReplay
    working_phase: PhaseReplay
    plan_ms: float


class Handover(Strict):
    """``planner handover --json``: where the helper holds the part, and the working arm
    per target."""

    file: str | None
    status: HandoverStatus
    feasible: bool
    reason: str
    workpiece: str
    helper: HandoverHelper
    working_side: Literal["left", "right"]
    part_pose: PartPose | None
    objective: Number
    residual_before: HandoverErrors
    residual_after: HandoverErrors | None
    margins: HandoverMargins
    targets: list[HandoverTarget]
    robustness: HandoverRobustness | None
    solver: HandoverSolver
    trajectory: HandoverMotion | None


# --------------------------------------------------------------------- the registry

COMMANDS: dict[str, type[BaseModel]] = {
    "describe": Describe,
    "ik": IK,
    "sweep": Sweep,
    "map": Map,
    "check": Check,
    "place": Place,
    "base": Base,
    "trajectory": Trajectory,
    "diagnose": Diagnose,
    "handover": Handover,
}
"""Each command with --json and the model of what it prints."""


def _schema(command: str) -> dict:
    schema = COMMANDS[command].model_json_schema()
    schema["title"] = f"planner {command} --json"
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def schema_files() -> dict[str, str]:
    """File name -> text of every schema file (what docs/json/ must hold)."""
    return {
        f"{command}.schema.json": json.dumps(_schema(command), indent=2, sort_keys=True) + "\n"
        for command in COMMANDS
    }


def validate_output(command: str, doc: object) -> BaseModel:
    """Validate a command's parsed JSON output against its model (raises
    :class:`pydantic.ValidationError` naming the key that does not fit)."""
    return COMMANDS[command].model_validate(doc)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m planner.cli.schemas",
        description="write the JSON Schema of every planner --json output",
    )
    parser.add_argument("folder", nargs="?", default=str(SCHEMA_DIR), help="default docs/json")
    parser.add_argument(
        "--check", action="store_true", help="only check that the files are up to date"
    )
    args = parser.parse_args(argv)
    folder = Path(args.folder)
    stale = []
    for name, text in schema_files().items():
        path = folder / name
        if path.exists() and path.read_text() == text:
            continue
        stale.append(name)
        if not args.check:
            path.write_text(text)
    if args.check and stale:
        sys.stderr.write(f"out of date in {folder}: {', '.join(stale)}\n")
        return 1
    if not args.check:
        print(f"{len(stale)} of {len(COMMANDS)} schema files written to {folder}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
