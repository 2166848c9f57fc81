"""Approach trajectories: scene assembly in MuJoCo, planning with mink, replay, export.

The flow::

    scene = Scene(table=Table(), obstacles=(Obstacle.box("fixture", ...),))
    sm = build_scene(robot, scene)                        # MjSpec: robot + table + obstacles
    grip = GripperPlan("grasp")                           # closes in 0.5 s at the grasp
    traj = plan_trajectory(sm, GraspTask(p, a, 0.02), q_goal=q_exact,
                           settings=PlannerSettings(dwell=grip.dwell_s))   # mink
    report = replay(sm, traj)                             # MuJoCo kinematics, mj_geomDistance
    table = tabulate(sm, traj, fps=30, gripper=grip)      # frames, tool poses, gripper.pos
    write_trajectory(table, "approach.csv")
    write_lerobot([(table, "pick the part")], "dataset")  # a LeRobot v3.0 episode
    plot_key_frames(sm, traj, "frames.png", gripper=table.gripper_schedule)

or, from a problem file, :func:`request_from_problem` (scene, task and exact-IK goal;
``fix=True`` applies the file's placement, turntable or base fix first).
"""

from planner.trajectory.assembly import SceneModel, build_scene
from planner.trajectory.errors import (
    NoFixError,
    NoProgressError,
    ObstacleError,
    OutputExistsError,
    UnreachablePoseError,
)
from planner.trajectory.export import (
    DEFAULT_FPS,
    TrajectoryTable,
    lerobot_names,
    tabulate,
    write_lerobot,
    write_trajectory,
)
from planner.trajectory.from_problem import (
    TrajectoryRequest,
    fix_poses,
    request_from_problem,
    scene_from_problem,
)
from planner.trajectory.gripper import GripperPlan, GripperSchedule, schedule_gripper
from planner.trajectory.limits import build_limits
from planner.trajectory.mobile import DriveReplay, join_drive, replay_drive
from planner.trajectory.picture import plot_key_frames
from planner.trajectory.plan import plan_trajectory
from planner.trajectory.replay import AcceptanceCriteria, ObjectClearance, ReplayReport, replay
from planner.trajectory.result import Phase, PlanStats, Trajectory
from planner.trajectory.scene import Obstacle, Scene, Table
from planner.trajectory.settings import PlannerSettings
from planner.trajectory.speed import (
    PLANNING_SPEED_FRACTION,
    STS3215_NO_LOAD_SPEED_RAD_S,
    XL430_NO_LOAD_SPEED_RAD_S,
    joint_speed_limits,
)
from planner.trajectory.task import GraspTask
from planner.trajectory.viewer import ViewerUnavailable, view

__all__ = [
    "AcceptanceCriteria",
    "DriveReplay",
    "DEFAULT_FPS",
    "GraspTask",
    "GripperPlan",
    "GripperSchedule",
    "NoFixError",
    "NoProgressError",
    "ObjectClearance",
    "Obstacle",
    "ObstacleError",
    "OutputExistsError",
    "PLANNING_SPEED_FRACTION",
    "Phase",
    "PlanStats",
    "PlannerSettings",
    "ReplayReport",
    "STS3215_NO_LOAD_SPEED_RAD_S",
    "Scene",
    "SceneModel",
    "Table",
    "Trajectory",
    "TrajectoryRequest",
    "TrajectoryTable",
    "UnreachablePoseError",
    "ViewerUnavailable",
    "XL430_NO_LOAD_SPEED_RAD_S",
    "build_limits",
    "build_scene",
    "fix_poses",
    "joint_speed_limits",
    "lerobot_names",
    "plan_trajectory",
    "plot_key_frames",
    "replay",
    "request_from_problem",
    "scene_from_problem",
    "schedule_gripper",
    "tabulate",
    "view",
    "write_lerobot",
    "write_trajectory",
    "join_drive",
    "replay_drive",
]
