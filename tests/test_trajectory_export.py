"""Export: CSV, JSON and NPZ at a chosen rate, LeRobot names and degrees, atomic writes."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from planner import InputError
from planner.ik import solve_ik
from planner.trajectory import (
    GraspTask,
    OutputExistsError,
    Scene,
    build_scene,
    plan_trajectory,
    tabulate,
    write_trajectory,
)
from planner.trajectory.export import TOOL_COLUMNS

RADIAL = ((0.30, 0.0, 0.15), (1.0, 0.0, 0.0))
LEROBOT_ACTIONS = (
    "shoulder_pan.pos",
    "shoulder_lift.pos",
    "elbow_flex.pos",
    "wrist_flex.pos",
    "wrist_roll.pos",
)


@pytest.fixture(scope="module")
def planned(so101):
    sm = build_scene(so101, Scene())
    q_goal = solve_ik(so101, np.array(RADIAL[0]), np.array(RADIAL[1]), exact_position=True).q
    traj = plan_trajectory(sm, GraspTask(*RADIAL, 0.05, retreat_distance=0.03), q_goal=q_goal)
    return sm, traj


def _replay_tool(sm, q_deg):
    """Tool poses (K, 3), (K, 4) in the base frame from LeRobot degrees, via MuJoCo."""
    data = mujoco.MjData(sm.model)
    pos, quat = [], []
    for row in q_deg:
        data.qpos[list(sm.qpos_adr)] = np.radians(row)
        mujoco.mj_kinematics(sm.model, data)
        T = sm.tool_pose(data)
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, T[:3, :3].reshape(-1))
        pos.append(T[:3, 3].copy())
        quat.append(q)
    return np.array(pos), np.array(quat)


def test_csv_loads_names_columns_and_replays(planned, tmp_path):
    sm, traj = planned
    table = tabulate(sm, traj)  # 30 Hz by default
    path = write_trajectory(table, tmp_path / "approach.csv")
    data = np.genfromtxt(path, delimiter=",", names=True)
    assert data.dtype.names[:7] == ("timestamp", "frame_index") + tuple(
        n.replace(".", "") for n in LEROBOT_ACTIONS
    )  # genfromtxt drops the dots; the header itself is checked below
    header = path.read_text().splitlines()[0].split(",")
    assert header == ["timestamp", "frame_index", *LEROBOT_ACTIONS, "gripper.pos", *TOOL_COLUMNS]
    raw = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(np.diff(raw[:, 0]), 1 / 30, atol=1e-11)
    assert raw[-1, 0] >= traj.duration - 1e-9
    q_deg = raw[:, 2:7]
    np.testing.assert_allclose(q_deg, table.q * 180 / math.pi, atol=1e-8)
    np.testing.assert_allclose(raw[:, 7], 50.0)  # the default gripper: held open at 50
    pos, quat = _replay_tool(sm, q_deg)
    np.testing.assert_allclose(pos, raw[:, 8:11], atol=1e-6)
    dots = np.abs(np.sum(quat * raw[:, 11:15], axis=1))  # q and -q are one rotation
    np.testing.assert_allclose(dots, 1.0, atol=1e-9)
    # The last frame is the last sample of the plan (the retreat's end).
    np.testing.assert_allclose(np.radians(q_deg[-1]), traj.q[-1], atol=1e-9)


def test_csv_loads_with_pandas(planned, tmp_path):
    pd = pytest.importorskip("pandas")
    sm, traj = planned
    path = write_trajectory(tabulate(sm, traj), tmp_path / "a.csv")
    df = pd.read_csv(path)
    assert list(df.columns[2:7]) == list(LEROBOT_ACTIONS)
    pos, _ = _replay_tool(sm, df[list(LEROBOT_ACTIONS)].to_numpy())
    np.testing.assert_allclose(pos, df[["tool.x", "tool.y", "tool.z"]].to_numpy(), atol=1e-6)


def test_json_and_npz(planned, tmp_path):
    sm, traj = planned
    table = tabulate(sm, traj, fps=50)
    doc = json.loads(
        write_trajectory(table, tmp_path / "a.json", metadata={"note": "x"}).read_text()
    )
    assert doc["fps"] == 50 and doc["note"] == "x" and doc["robot"] == "so101"
    assert [p["name"] for p in doc["phases"]] == ["transfer", "approach", "retreat"]
    q_deg = np.column_stack([doc["frames"][c] for c in LEROBOT_ACTIONS])
    pos, _ = _replay_tool(sm, q_deg)
    tool = np.column_stack([doc["frames"][c] for c in ("tool.x", "tool.y", "tool.z")])
    np.testing.assert_allclose(pos, tool, atol=1e-6)

    npz = np.load(write_trajectory(table, tmp_path / "a.npz"), allow_pickle=False)
    np.testing.assert_allclose(npz["q_rad"], table.q)
    np.testing.assert_allclose(npz["q_deg"], np.degrees(table.q))
    assert tuple(npz["joint_columns"]) == LEROBOT_ACTIONS
    assert npz["tool_quat_wxyz"].shape == (len(table.timestamp), 4)
    assert float(npz["fps"]) == 50 and str(npz["robot"]) == "so101"
    assert set(npz["phase"]) == {"transfer", "approach", "retreat"}


@pytest.mark.parametrize("fps", [10, 30, 100, 7.5])
def test_resampling_keeps_the_speed_limit(planned, fps):
    sm, traj = planned
    table = tabulate(sm, traj, fps=fps)
    speed = np.max(np.abs(np.diff(table.q, axis=0)), axis=0) * fps
    assert np.all(speed <= traj.speed_limit + 1e-9)
    np.testing.assert_allclose(table.q[0], traj.q[0])
    np.testing.assert_allclose(table.q[-1], traj.q[-1])
    assert len(table.timestamp) == math.ceil(traj.duration * fps - 1e-9) + 1


def test_lekiwi_columns(lekiwi):
    sm = build_scene(lekiwi, Scene(table=None))
    q_goal = solve_ik(lekiwi, np.array(RADIAL[0]), np.array(RADIAL[1]), exact_position=True).q
    traj = plan_trajectory(sm, GraspTask(*RADIAL, 0.03), q_goal=q_goal)
    assert tabulate(sm, traj).joint_columns == tuple("arm_" + c for c in LEROBOT_ACTIONS)


@pytest.mark.parametrize("fps", [0, -30, float("nan"), "fast"])
def test_bad_fps(planned, fps):
    sm, traj = planned
    with pytest.raises(InputError, match="fps"):
        tabulate(sm, traj, fps=fps)


def test_output_paths(planned, tmp_path):
    sm, traj = planned
    table = tabulate(sm, traj)
    with pytest.raises(InputError, match="does not exist"):
        write_trajectory(table, tmp_path / "missing" / "a.csv")
    with pytest.raises(InputError, match="unknown file type '.txt'"):
        write_trajectory(table, tmp_path / "a.txt")
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(InputError, match="is a folder"):
        write_trajectory(table, tmp_path / "d.csv")
    target = tmp_path / "a.csv"
    target.write_text("keep me\n")
    with pytest.raises(OutputExistsError, match="exists and is kept"):
        write_trajectory(table, target)
    assert target.read_text() == "keep me\n"
    write_trajectory(table, target, force=True)
    assert target.read_text().startswith("timestamp,")
    # Nothing but the outputs is left behind (no temporary files).
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "d.csv"]
