"""planner diagnose follows a LeKiwi base that drives during an episode.

The base's recorded ``x.vel``, ``y.vel`` [m/s] and ``theta.vel`` [deg/s] (body frame) are
integrated over the timestamps from the task's base pose; every frame is judged with the
base where it is. The references here are independent of the implementation: the drive's
end pose by a fine Euler integration of LeRobot's odometry update, the arm's base frame
there from the model itself (``Robot.with_base_pose``), and the planner's own
drive-then-reach plan (``planner trajectory --fix --lerobot``).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyarrow")

from planner import best_approach, load_robot  # noqa: E402
from planner.approach import ApproachSet  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.lerobot import LeRobotEpisode, motor_names, write_lerobot_dataset  # noqa: E402
from planner.lerobot.diagnosis import integrate_base  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FPS = 30
START = (0.40, -0.20, 30.0)  # the task's base pose: x, y [m], yaw [deg]
TWIST = (0.20, 0.05, 20.0)  # the drive: x.vel, y.vel [m/s], theta.vel [deg/s]
N_DRIVE = 45  # frames that carry the twist (1.5 s)
N_REACH = 40
N_CLOSE = 12
N_HOLD = 8


def _euler(start, twist, seconds: float, steps: int):
    """LeRobot's odometry update (x += (vx cos th - vy sin th) dt, ...) in tiny steps."""
    x, y, th = start[0], start[1], math.radians(start[2])
    vx, vy, w = twist[0], twist[1], math.radians(twist[2])
    h = seconds / steps
    for _ in range(steps):
        x += (vx * math.cos(th) - vy * math.sin(th)) * h
        y += (vx * math.sin(th) + vy * math.cos(th)) * h
        th += w * h
    return x, y, th


# ----------------------------------------------------------------- the integration


def test_integrate_base_matches_the_odometry_update_and_the_arc():
    n, dt = 31, 0.05
    vel = np.tile([0.3, -0.1, math.radians(40.0)], (n, 1))
    t = np.arange(n) * dt
    poses = integrate_base(vel, t)
    assert poses.shape == (n, 3)
    assert np.all(poses[0] == 0.0)
    # the last frame's velocity moves nothing: n - 1 pieces of dt
    T = (n - 1) * dt
    x, y, th = _euler((0.0, 0.0, 0.0), (0.3, -0.1, 40.0), T, 200_000)
    assert poses[-1, 0] == pytest.approx(x, abs=2e-6)
    assert poses[-1, 1] == pytest.approx(y, abs=2e-6)
    assert th == pytest.approx(math.radians(40.0) * T, abs=1e-9)
    assert poses[-1, 2] == pytest.approx(math.radians(40.0) * T, abs=1e-12)
    # a constant twist is a circle of radius |v| / w: every pose on it
    r = math.hypot(0.3, -0.1) / math.radians(40.0)
    w = math.radians(40.0)
    centre = np.array([0.1, 0.3]) / w  # (-vy, vx) / w
    assert np.allclose(np.hypot(*(poses[:, :2] - centre).T), r, atol=1e-12)
    # straight, with uneven frame times (a dropped frame): distance = speed * time
    t2 = np.array([0.0, 0.033, 0.1, 0.133, 0.2])
    straight = integrate_base(np.tile([0.2, 0.0, 0.0], (5, 1)), t2)
    assert np.allclose(straight[:, 0], 0.2 * t2, atol=1e-15)
    assert np.all(straight[:, 1:] == 0.0)


# ----------------------------------------------------------------- a dataset that drives


def _task(path: Path, point, axis) -> Path:
    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    path.write_text(
        'robot = "lekiwi"\n\n[[targets]]\nname = "grasp"\nframe = "world"\n'
        f"point = {vec(point)}\n"
        f'approach = {{ kind = "axis_free_roll", axis = {vec(axis)} }}\n'
        "tolerance_deg = 5.0\ntolerance_mm = 3.0\n\n[scene.mobile_base]\n"
        f"x = {START[0]}\ny = {START[1]}\nyaw_deg = {START[2]}\n"
    )
    return path


def _rows(q_end_deg: np.ndarray, twist, with_base: bool = True) -> np.ndarray:
    """The drive (arm at home), then the reach to q_end, the gripper closing, a hold."""
    s = np.linspace(0.0, 1.0, N_REACH)
    s = s * s * (3 - 2 * s)
    q = np.vstack(
        [
            np.zeros((N_DRIVE, 5)),
            np.outer(s, q_end_deg),
            np.repeat(q_end_deg[None], N_CLOSE + N_HOLD, axis=0),
        ]
    )
    grip = np.concatenate(
        [np.full(N_DRIVE + N_REACH, 60.0), np.linspace(60.0, 5.0, N_CLOSE), np.full(N_HOLD, 5.0)]
    )
    rows = np.column_stack([q, grip])
    if with_base:
        base = np.zeros((len(q), 3))
        base[:N_DRIVE] = twist
        rows = np.column_stack([rows, base])
    return rows


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A LeKiwi that turns and drives (a circular arc) from the task's pose, stops, and
    grasps a point radially from where it stopped; the same arm data with the base's
    velocities all 0, and without base columns."""
    robot = load_robot("lekiwi")
    end = _euler(START, TWIST, N_DRIVE / FPS, 200_000)
    at_start = robot.with_base_pose(START[0], START[1], math.radians(START[2]))
    at_end = robot.with_base_pose(*end)
    # a radial point 0.22 m out from the pan axis and 0.12 m up, in the arm's base frame
    # where the base stopped, tilted 20 deg down: reachable exactly
    p_arm = np.array([0.25, 0.02, 0.12])
    radial = np.array([p_arm[0], p_arm[1], 0.0]) / math.hypot(p_arm[0], p_arm[1])
    tilt = math.radians(20.0)
    a_arm = np.array([radial[0] * math.cos(tilt), radial[1] * math.cos(tilt), -math.sin(tilt)])
    best = best_approach(at_end, p_arm, ApproachSet.free_roll(a_arm))
    assert best.reachable and math.degrees(best.error_rad) < 0.5
    T = at_end.T_world_base
    p_world = T[:3, :3] @ p_arm + T[:3, 3]
    a_world = T[:3, :3] @ a_arm
    folder = tmp_path_factory.mktemp("drive")
    task = _task(folder / "task.toml", p_world, a_world)
    q_end = np.degrees(best.q)
    names = [f"{m}.pos" for m in motor_names(robot)]
    out = {"robot": robot, "end": end, "task": task, "best_deg": math.degrees(best.error_rad)}
    for key, twist, with_base in (
        ("drives", TWIST, True),
        ("still", (0.0, 0.0, 0.0), True),
        ("no_columns", TWIST, False),
    ):
        cols = names + (["x.vel", "y.vel", "theta.vel"] if with_base else [])
        rows = _rows(q_end, twist, with_base)
        out[key] = write_lerobot_dataset(
            folder / key,
            [LeRobotEpisode("grasp", rows), LeRobotEpisode("grasp", rows)],
            names=cols,
            fps=FPS,
            robot_type="lekiwi_client",
        )
    # where the grasp is in the world if the base had stood still: the task's miss then
    Ts = at_start.T_world_base
    out["still_miss_mm"] = 1000.0 * float(
        np.linalg.norm(
            Ts[:3, :3] @ at_end.fk_position_axis(best.q[None])[0][0] + Ts[:3, 3] - p_world
        )
    )
    return out


def _json(argv, capsys) -> tuple[dict, str]:
    assert main(["diagnose", *argv, "--units", "degrees", "--json"]) == 0
    cap = capsys.readouterr()
    return json.loads(cap.out), cap.err


def test_a_driving_base_is_followed_to_the_grasp(drive, capsys):
    out, err = _json([str(drive["drives"]), "--task", str(drive["task"])], capsys)
    assert err == ""
    x, y, th = drive["end"]
    for e in out["episodes"]:
        assert e["verdict"] == "fine", e["reason"]
        assert e["detection"] == "gripper"
        assert e["position_error_mm"] < 0.05  # float32 storage of the degrees and velocities
        assert e["approach_error_deg"] == pytest.approx(drive["best_deg"], abs=0.02)
        b = e["base"]
        assert b["travel_m"] == pytest.approx(math.hypot(*TWIST[:2]) * N_DRIVE / FPS, abs=1e-5)
        assert b["turn_deg"] == pytest.approx(TWIST[2] * N_DRIVE / FPS, abs=1e-4)
        assert b["at_grasp"]["x_m"] == pytest.approx(x, abs=2e-6)
        assert b["at_grasp"]["y_m"] == pytest.approx(y, abs=2e-6)
        assert b["at_grasp"]["yaw_deg"] == pytest.approx(math.degrees(th), abs=1e-4)
        moved = 1000.0 * math.hypot(x - START[0], y - START[1])
        assert b["moved_mm"] == pytest.approx(moved, abs=0.01)
        # the best approach from where the base stood at the grasp: the radial one there
        assert b["exact_error_deg"] == pytest.approx(drive["best_deg"], abs=0.02)
        assert b["lower_bound_deg"] <= b["exact_error_deg"] + 1e-6
    # the task's own figures stay those with the base at the task's pose, out of reach
    assert out["reachable"] is False and out["exact_error_deg"] is None


def test_velocities_of_zero_and_no_columns_judge_the_base_at_the_task_pose(drive, capsys):
    still, _ = _json([str(drive["still"]), "--task", str(drive["task"])], capsys)
    bare, _ = _json([str(drive["no_columns"]), "--task", str(drive["task"])], capsys)
    for e, f in zip(still["episodes"], bare["episodes"], strict=True):
        assert e["verdict"] == f["verdict"] == "off-target"
        assert e["position_error_mm"] == pytest.approx(drive["still_miss_mm"], abs=0.05)
        assert f["position_error_mm"] == pytest.approx(e["position_error_mm"], abs=1e-9)
        assert e["base"] == {
            "travel_m": 0.0,
            "turn_deg": 0.0,
            "at_grasp": {"x_m": START[0], "y_m": START[1], "yaw_deg": START[2]},
            "moved_mm": 0.0,
            "exact_error_deg": still["exact_error_deg"],
            "lower_bound_deg": still["lower_bound_deg"],
        }
        assert "base" not in f
    assert drive["still_miss_mm"] > 100.0  # the drive matters


def test_the_table_shows_the_base_travel(drive, capsys):
    argv = ["diagnose", str(drive["drives"]), "--task", str(drive["task"]), "--units", "degrees"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "base m" in text and "with the base at the task pose" in text
    travel = math.hypot(*TWIST[:2]) * N_DRIVE / FPS
    rows = [ln for ln in text.splitlines() if "fine" in ln and "│" in ln]
    assert len(rows) == 2
    for row in rows:
        cells = [c.strip() for c in row.split("│") if c.strip()]
        assert float(cells[6]) == pytest.approx(travel, abs=0.0006)
    assert "integrated from the task's base pose (x 0.400 m, y -0.200 m, yaw 30.0 deg)" in " ".join(
        text.split()
    )


def test_timestamps_out_of_step_with_fps_are_refused_when_the_base_drives(drive, tmp_path, capsys):
    """Timestamps three times too far apart would drive the base three times as far
    (milliseconds are the reader's own error)."""
    import shutil

    import pyarrow as pa
    import pyarrow.parquet as pq

    ds = tmp_path / "slow"
    shutil.copytree(drive["drives"], ds)
    files = sorted((ds / "data").rglob("*.parquet"))
    assert files
    for f in files:
        t = pq.read_table(f)
        i = t.schema.get_field_index("timestamp")
        slow = pa.array((t.column("timestamp").to_numpy() * 3.0).astype(np.float32))
        pq.write_table(t.set_column(i, "timestamp", slow), f)
    argv = ["diagnose", str(ds), "--task", str(drive["task"]), "--units", "degrees"]
    assert main(argv) == 2
    e = capsys.readouterr().err
    assert e.count("\n") == 1 and "Traceback" not in e, e
    m = re.search(r"episode 0's timestamps step ([0-9.]+) s a frame \(median\) where", e)
    assert m, e
    assert float(m.group(1)) == pytest.approx(0.1, abs=1e-4)
    assert "info.json's fps 30 gives 0.03333 s" in e and "(3 times as far" in e
    # the same timestamps without a drive: judged (the reader's warning says it)
    still = tmp_path / "slow_still"
    shutil.copytree(drive["still"], still)
    for f in sorted((still / "data").rglob("*.parquet")):
        t = pq.read_table(f)
        i = t.schema.get_field_index("timestamp")
        slow = pa.array((t.column("timestamp").to_numpy() * 3.0).astype(np.float32))
        pq.write_table(t.set_column(i, "timestamp", slow), f)
    assert main(["diagnose", str(still), "--task", str(drive["task"]), "--units", "degrees"]) == 0
    capsys.readouterr()


def test_a_robot_without_a_mobile_base_warns_that_velocities_are_ignored(tmp_path, capsys):
    robot = load_robot("so101")
    names = [f"{m}.pos" for m in motor_names(robot)] + ["x.vel", "y.vel", "theta.vel"]
    rows = np.zeros((30, 9))
    rows[:, 1] = np.linspace(0.0, 40.0, 30)
    rows[:, 5] = 50.0
    rows[:10, 6] = 0.2
    ds = write_lerobot_dataset(
        tmp_path / "so", [LeRobotEpisode("t", rows)], names=names, fps=FPS, robot_type="so_follower"
    )
    task = ROOT / "problems" / "mug_handle_sideways.toml"
    assert main(["diagnose", str(ds), "--task", str(task), "--json"]) == 0
    cap = capsys.readouterr()
    assert "base" not in json.loads(cap.out)["episodes"][0]
    assert (
        "x.vel, y.vel, theta.vel drive a base in 1 episodes (the first 0), but robot 'so101' "
        "has no mobile base" in cap.err
    )


def test_rrd_draws_the_arm_where_the_base_drove(drive, tmp_path, capsys, monkeypatch):
    """The recording's position-error curve and arm are in the arm's frame at the start,
    the base's drive included: at the grasp the curve is the verdict's figure (it had
    drawn the arm with the base at the task's pose, the tool point a drive away)."""
    pytest.importorskip("rerun")
    import planner.recording as recording

    curves, arms = {}, {}
    real_scalars, real_arm = recording._scalars, recording._log_arm

    def scalars(rr, rec, entity, values, frames, times):
        curves[entity] = np.asarray(values, dtype=float)
        return real_scalars(rr, rec, entity, values, frames, times)

    def log_arm(rr, rec, prefix, robot, q, frames, times, transforms=None):
        arms[prefix] = transforms
        return real_arm(rr, rec, prefix, robot, q, frames, times, transforms)

    monkeypatch.setattr(recording, "_scalars", scalars)
    monkeypatch.setattr(recording, "_log_arm", log_arm)
    rrd = tmp_path / "d.rrd"
    argv = [str(drive["drives"]), "--task", str(drive["task"]), "--rrd", str(rrd)]
    out, err = _json(argv, capsys)
    assert rrd.stat().st_size > 0 and out["rrd"] == str(rrd)
    assert err == ""  # (it had warned that only the verdicts count the drive)
    for e in out["episodes"]:
        prefix = f"episodes/{e['episode']:06d}"
        curve = curves[f"{prefix}/plot/position_error_mm"]
        # (the JSON figure is rounded to 1e-4 mm)
        assert curve[e["grasp_frame"]] == pytest.approx(e["position_error_mm"], abs=1e-3)
        M = arms[f"{prefix}/base"]
        assert M is not None and np.allclose(M[0], np.eye(4), atol=1e-12)
        # the arm's frame at the grasp, a drive (about 0.3 m) from where it started
        assert np.linalg.norm(M[e["grasp_frame"], :2, 3]) > 0.25
        assert abs(M[e["grasp_frame"], 2, 3]) < 1e-12  # the floor is flat


# ----------------------------------------------------------------- the planner's own plan


def test_the_planners_drive_then_reach_comes_out_on_target(tmp_path, capsys):
    """planner trajectory --fix drives the base about 0.2 m, then plugs in (replay ok);
    diagnosed, it must be on target with the base where the plan put it (195 mm off
    before the drive was followed)."""
    problem = ROOT / "problems" / "fix_lekiwi_wall_socket.toml"
    ds = tmp_path / "plug"
    assert main(["trajectory", str(problem), "--fix", "--lerobot", str(ds), "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    pose = plan["fix"]["pose"]
    out, err = _json([str(ds), "--task", str(problem)], capsys)
    assert err == ""
    (e,) = out["episodes"]
    assert e["verdict"] == "fine", e["reason"]
    assert e["position_error_mm"] < 0.01  # measured 5e-6 mm (float32 storage)
    assert e["approach_error_deg"] == pytest.approx(
        plan["fix"]["residuals"]["approach_error_deg"], abs=0.01
    )
    b = e["base"]
    assert b["at_grasp"]["x_m"] == pytest.approx(pose["x_m"], abs=1e-4)
    assert b["at_grasp"]["y_m"] == pytest.approx(pose["y_m"], abs=1e-4)
    assert b["at_grasp"]["yaw_deg"] == pytest.approx(pose["yaw_deg"], abs=1e-3)
    assert b["travel_m"] == pytest.approx(0.1955, abs=0.002)
    assert b["moved_mm"] == pytest.approx(1000.0 * b["travel_m"], abs=0.5)  # a straight drive
