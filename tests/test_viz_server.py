"""The viser server: targets set through viser's Python API answer as `planner ik` does."""

from __future__ import annotations

import math
import re
import socket
from pathlib import Path

import numpy as np
import pytest
from test_viz_state import TOL, assert_figures_match, planner_ik_json

from planner.cli import build_parser, main
from planner.errors import ProblemFileError
from planner.problem import load_problem, resolve_targets, robot_for
from planner.viz import (
    VERDICT_COLOURS,
    ViewRequest,
    VizApp,  # imports viser only when a server starts
    solve_view,
)
from planner.viz.server import PortInUse
from planner.viz.state import wxyz_to_matrix

pytest.importorskip("viser", reason="the viz extra (viser) is not installed")

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


@pytest.fixture(scope="module")
def app(so101):
    with VizApp(so101, port=0) as a:  # port 0: a free local port
        a.wait_idle()
        yield a


def _pose(node) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = wxyz_to_matrix(node.wxyz)
    T[:3, 3] = node.position
    return T


@pytest.mark.parametrize("exact", [False, True], ids=["weighted", "exact"])
@pytest.mark.parametrize(
    "target,approach",
    [((0.3388, 0.0, 0.15), (1.0, 0.0, 0.0)), ((0.3388, 0.0, 0.15), (0.866, 0.5, 0.0))],
)
def test_gui_target_answers_like_planner_ik(app, so101, capsys, target, approach, exact):
    assert app.port > 0 and app.url.startswith("http://127.0.0.1:")
    app.gui_exact.value = exact  # the toggle, through viser's API
    app.gui_approach.value = approach
    app.gui_target.value = target
    state = app.wait_idle()
    ref = planner_ik_json(capsys, "so101", target, approach, exact)
    shown = app.displayed()
    assert_figures_match(shown, ref)
    assert shown["status"] == ref["status"]
    # the arm as drawn: the tool site on the body it hangs from
    site = so101.model.site(so101.tool_frame)
    T_body_site = np.eye(4)
    T_body_site[:3, :3] = wxyz_to_matrix(site.quat)
    T_body_site[:3, 3] = site.pos
    T_tool = _pose(app.body_nodes[int(site.bodyid[0])]) @ T_body_site
    np.testing.assert_allclose(T_tool[:3, 3], ref["tool_point_m"], atol=TOL)
    np.testing.assert_allclose(T_tool[:3, 2], ref["tool_axis"], atol=TOL)
    q_ref = np.radians([ref["q_deg"][n] for n in so101.joint_names])
    np.testing.assert_allclose(state.q, q_ref, atol=TOL)
    # the gizmo follows the fields: origin on the target, z along the approach
    np.testing.assert_allclose(app.gizmo.position, target, atol=1e-12)
    a = np.array(approach) / np.linalg.norm(approach)
    np.testing.assert_allclose(wxyz_to_matrix(app.gizmo.wxyz)[:, 2], a, atol=1e-12)
    # the verdict and the arrow's colour
    assert shown["verdict"] == state.verdict.verdict
    assert shown["arrow_colour"] == VERDICT_COLOURS[state.verdict.verdict]
    assert shown["verdict"] == ("works" if approach[1] == 0 else "impossible")


def test_set_target_helper_and_gizmo_pose(app, so101):
    app.gui_exact.value = False
    app.set_target((0.25, 0.05, 0.05), (0.0, 0.0, -1.0))
    state = app.wait_idle()
    ref = solve_view(so101, ViewRequest((0.25, 0.05, 0.05), (0.0, 0.0, -1.0)))
    np.testing.assert_allclose(state.q, ref.q, atol=TOL)
    for b, node in app.body_nodes.items():
        np.testing.assert_allclose(_pose(node), ref.T_world_bodies[b], atol=TOL)
    np.testing.assert_allclose(_pose(app.plane_node), ref.T_world_plane, atol=TOL)


def test_bad_gui_input_is_shown_not_raised(app):
    app.gui_approach.value = (0.0, 0.0, 0.0)
    app.wait_idle()
    assert "zero vector" in app.error
    app.gui_approach.value = (1.0, 0.0, 0.0)
    app.wait_idle()
    assert app.error is None


def test_map_points_are_drawn(app, so101):
    app.set_target((0.3388, 0.0, 0.15), (1.0, 0.0, 0.0))
    app.wait_idle()
    app.gui_map.value = True
    try:
        sec = app.wait_map()
        ok = sec.reachable
        assert 0 < ok.sum() < len(ok)
        np.testing.assert_allclose(app.map_cloud.points, sec.points[ok], atol=1e-6)  # float32
        np.testing.assert_array_equal(app.map_cloud.colors, sec.colours(2.0)[ok])
        # the radial approach works somewhere in the plane: some cells are green
        assert (np.degrees(sec.error_rad[ok]) <= 2.0).any()
    finally:
        app.gui_map.value = False
    assert app.wait_map() is None


def _listening_socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    return s


def test_port_in_use_names_a_free_port(so101, capsys):
    with _listening_socket() as s:
        busy = s.getsockname()[1]
        with pytest.raises(PortInUse) as info:
            VizApp(so101, port=busy)
        free = info.value.free
        assert free != busy
        assert str(info.value) == (
            f"port {busy} on 127.0.0.1 is already in use; port {free} is free"
        )
        with socket.socket() as t:  # it really is free
            t.bind(("127.0.0.1", free))
        assert main(["viz", "--port", str(busy)]) == 2
        err = capsys.readouterr().err
        pattern = rf"planner viz: error: port {busy} on 127\.0\.0\.1 is already in use; port (\d+) is free: pass --port \1\n"
        assert re.fullmatch(pattern, err)


def test_problem_file_errors_are_the_loaders(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('robot = "so101"\n[[targets]]\nname = "t"\npoint = [0.3, 0, 0]\n')
    with pytest.raises(ProblemFileError) as info:
        load_problem(bad)
    assert main(["viz", str(bad), "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert err == f"planner viz: error: {info.value}\n"
    if "check" in build_parser()._subparsers._group_actions[0].choices:  # planner check's line
        main(["check", str(bad)])
        assert capsys.readouterr().err.replace("planner check:", "planner viz:") == err


def test_problem_scene_and_targets(capsys):
    problem = load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml")
    robot = robot_for(problem)
    rt = resolve_targets(problem, robot)[0]
    with VizApp(robot, problem, port=0) as a:
        state = a.wait_idle()
        assert state.request.label == rt.name
        got = state.request.approach  # the target's own set (with its jaw) and tolerances
        assert got.kind == rt.approach.kind == "axis"
        np.testing.assert_allclose(got.axis, rt.approach.axis, atol=1e-12)
        np.testing.assert_allclose(got.jaw, rt.approach.jaw, atol=1e-12)
        assert state.request.tolerance_deg == rt.tolerance_deg
        np.testing.assert_allclose(state.request.target, rt.point, atol=1e-12)
        ref = solve_view(robot, ViewRequest(rt.point, rt.approach))
        np.testing.assert_allclose(state.q, ref.q, atol=TOL)
        assert set(a.frame_nodes) >= {"world", "base", "hub"}
        np.testing.assert_allclose(
            _pose(a.frame_nodes["hub"]), problem.T_world_workpiece("hub"), atol=1e-12
        )
        assert a.displayed()["verdict"] == "impossible"  # the socket faces sideways
        assert math.isfinite(a.displayed()["approach_error_deg"])
        # beside the verdict: the verdict's own figures, in its fields and its sentence
        shown, v = a.displayed(), state.verdict
        assert shown["verdict_approach_error_deg"] == pytest.approx(
            math.degrees(v.approach_error_rad), abs=1e-9
        )
        assert shown["verdict_position_error_mm"] == pytest.approx(
            1000 * v.position_error_m, abs=1e-9
        )
        assert shown["verdict_position_error_mm"] <= state.request.tolerance_mm + 1e-6
        assert shown["lower_bound_deg"] == pytest.approx(math.degrees(v.lower_bound_rad), abs=1e-9)
        for key in ("verdict_approach_error_deg", "verdict_position_error_mm", "lower_bound_deg"):
            assert f"{shown[key]:.3f}" in shown["verdict_text"], key
        assert "exactly on the target: at least" in shown["verdict_text"]


def test_fix_button_moves_the_workpiece_and_the_target_works():
    problem = load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml")
    with VizApp(robot_for(problem), problem, port=0) as a:
        a.fix_seconds = 0.0
        a.wait_idle()
        assert a.displayed()["verdict"] == "impossible" and not a.gui_fix.disabled
        a.gui_fix.value = True  # a click, through viser's API
        a.wait_idle()
        assert a.error is None
        shown = a.displayed()
        assert shown["verdict"] == "works"
        assert shown["approach_error_deg"] < 0.5 and shown["position_error_mm"] < 0.5
        ((name, (_, goal)),) = a.last_fix.workpieces.items()
        np.testing.assert_allclose(
            _pose(a.frame_nodes[name]), problem.T_world_workpiece(name, goal), atol=1e-12
        )
        x, y, yaw = goal  # the fix's pose, in numbers on the panel
        assert f"x {x:.3f} m, y {y:.3f} m, yaw {math.degrees(yaw):.1f} deg" in shown["fix"]
        assert a.last_fix.summary in shown["fix"]
        rt = resolve_targets(problem, a.robot, workpiece_poses={name: goal})[0]
        np.testing.assert_allclose(a.gizmo.position, rt.point, atol=1e-12)  # it moved along


def test_planner_viz_command_serves_the_page():
    """`planner viz --port 0` prints its address, serves the page there, and stops on Ctrl-C."""
    import signal
    import subprocess
    import sys
    import urllib.request

    proc = subprocess.Popen(
        [sys.executable, "-m", "planner", "viz", "--robot", "koch", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = None
        for line in proc.stdout:
            if line.startswith("planner viz: koch on "):
                url = line.split(" on ")[1].split()[0]
                break
        assert url is not None and url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=30) as r:
            assert r.status == 200
            assert b"<html" in r.read().lower()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
        assert "planner viz: interrupted" in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_drag_moves_the_fields_and_the_arm(app, so101):
    """What a drag on the page does: viser updates the gizmo's pose and calls back."""
    from types import SimpleNamespace

    from planner.viz import request_from_gizmo
    from planner.viz.state import wxyz_for_axis

    app.gui_exact.value = False
    wxyz = wxyz_for_axis((0.8, 0.6, 0.0))
    app.gizmo.position, app.gizmo.wxyz = (0.22, 0.17, 0.1), wxyz
    app._on_gizmo(SimpleNamespace(target=app.gizmo, phase="update"))
    state = app.wait_idle()
    want = request_from_gizmo(so101, (0.22, 0.17, 0.1), wxyz)
    np.testing.assert_allclose(app.gui_target.value, want.target, atol=1e-12)
    np.testing.assert_allclose(app.gui_approach.value, want.approach.axis, atol=1e-12)
    np.testing.assert_allclose(state.q, solve_view(so101, want).q, atol=TOL)
