"""The Python API given a wrong but natural type: a one-line InputError, never a traceback
from inside (AttributeError, ValueError) and never a silent conversion.

- ``fk``, ``fk_position_axis``, ``joint_frames`` (and the CasADi ones) take the loaded
  Robot as ``solve_ik`` does, as well as its chain: ``fk(robot, q)`` raised
  AttributeError 'A';
- joint angles that are not numbers (strings, None, booleans) are refused:
  ``fk(chain, ["0"] * 5)`` parsed the strings;
- a robot's name or None where a loaded Robot or Problem is read (``analyse_geometry``,
  ``resolve_targets``) says to load it first;
- ``ApproachSet.single("down")`` raised numpy's ValueError: it says the axis is three
  numbers, and where the names down / radial / pitch:DEG are read.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner import (
    ApproachSet,
    InputError,
    analyse_geometry,
    fk,
    fk_casadi,
    fk_position_axis,
    joint_frames,
    load_problem,
    resolve_targets,
)
from planner.kinematics import joint_frames_casadi

Q = np.array([0.1, -0.4, 0.7, 0.2, -0.3])
TOOL_AT_ZERO = (0.39136147, -9.21206e-06, 0.22646971)  # the SO-101's tool point at q = 0 [m]
CUBE = "problems/pick_cube_into_bin.toml"
ROOT = Path(__file__).resolve().parents[1]


def _one_line(call, *words: str) -> str:
    with pytest.raises(InputError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    for word in words:
        assert word in message, (word, message)
    return message


# ------------------------------------------------------------ forward kinematics


def test_forward_kinematics_takes_the_robot_as_well_as_its_chain(so101):
    T = fk(so101, np.zeros(5))
    assert T[:3, 3] == pytest.approx(TOOL_AT_ZERO, abs=1e-7)
    assert np.array_equal(fk(so101, Q), fk(so101.chain, Q))
    p, a = fk_position_axis(so101, Q[None])
    p_chain, a_chain = fk_position_axis(so101.chain, Q[None])
    assert np.array_equal(p, p_chain) and np.array_equal(a, a_chain)
    assert p.shape == (1, 3) and p[0] == pytest.approx(fk(so101.chain, Q)[:3, 3], abs=1e-15)
    F = joint_frames(so101, Q)
    assert np.array_equal(F, joint_frames(so101.chain, Q))
    assert F[5] == pytest.approx(fk(so101.chain, Q), abs=1e-15)
    T_casadi = np.array(fk_casadi(so101)(Q))
    assert T_casadi == pytest.approx(fk(so101.chain, Q), abs=1e-12)
    import casadi as ca

    q = ca.SX.sym("q", 5)
    frames = ca.Function("f", [q], [joint_frames_casadi(so101, q)[3]])
    assert np.array(frames(Q)) == pytest.approx(F[3], abs=1e-12)


@pytest.mark.parametrize("function", [fk, fk_position_axis, joint_frames, fk_casadi])
def test_forward_kinematics_without_a_robot_says_to_load_it(function):
    args = (np.zeros(5),) if function is not fk_casadi else ()
    _one_line(
        lambda: function("so101", *args),
        "must be a Robot or its KinematicChain, got the str 'so101'",
        "planner.load_robot('so101')",
    )
    _one_line(lambda: function(None, *args), "Robot or its KinematicChain", "got NoneType")


@pytest.mark.parametrize("function", [fk, fk_position_axis, joint_frames])
@pytest.mark.parametrize(
    "q,shown",
    [
        (["0"] * 5, "the str '0'"),
        (np.array(["0.1"] * 5), "the str '0.1'"),
        ("00000", "the str '00000'"),
        ([None] * 5, "None"),
        (None, "None"),
        ([0.0, 0.0, None, 0.0, 0.0], "None"),
        ([True, False, True, False, True], "the bool 'True'"),
        ([1j, 0.0, 0.0, 0.0, 0.0], "the complex '1j'"),
    ],
)
def test_joint_angles_that_are_not_numbers_are_refused(so101, function, q, shown):
    _one_line(
        lambda: function(so101.chain, q),
        f"joint angles must be numbers, (5,) or (N, 5) [rad], got {shown}",
    )


def test_joint_angles_of_every_numeric_kind_are_read(so101):
    want = fk(so101.chain, np.zeros(5))
    for q in (
        [0, 0, 0, 0, 0],
        np.zeros(5, dtype=np.int64),
        np.zeros(5, dtype=np.float32),
        [np.float32(0.0)] * 5,
        np.array([0.0, 0, np.int16(0), 0.0, np.float64(0.0)], dtype=object),
    ):
        assert np.array_equal(fk(so101, q), want)
    assert fk(so101, np.zeros((0, 5))).shape == (0, 4, 4)
    _one_line(lambda: fk(so101, [[0, 0], [0]]), "joint angles must be numbers")
    _one_line(lambda: fk(so101, np.zeros(4)), "shape (5,) or (N, 5), got (4,)")


# ------------------------------------------------------------ a loaded robot or problem


def test_the_geometry_of_a_robot_name_says_to_load_it(so101):
    _one_line(
        lambda: analyse_geometry("so101"),
        "robot must be a Robot, got the str 'so101': load it first, planner.load_robot('so101')",
    )
    _one_line(
        lambda: analyse_geometry(None), "robot must be a Robot (planner.load_robot), got NoneType"
    )
    g = analyse_geometry(so101, samples=200)
    assert g.robot == "so101" and g.topology_ok


def test_targets_need_a_loaded_problem_and_robot(so101):
    problem = load_problem(ROOT / CUBE)
    _one_line(
        lambda: resolve_targets(problem, "so101"),
        "robot must be a Robot, got the str 'so101': load it first, planner.load_robot('so101')",
    )
    _one_line(
        lambda: resolve_targets(None, so101),
        "problem must be a Problem (planner.load_problem), got NoneType",
    )
    _one_line(
        lambda: resolve_targets(CUBE, so101),
        f"problem must be a Problem, got the str '{CUBE}': load it first, "
        f"planner.load_problem('{CUBE}')",
    )
    _one_line(
        lambda: resolve_targets(problem, so101, workpiece_poses=[(0.1, 0.17, 0.5)]),
        "workpiece_poses must be a mapping {workpiece name: value}, got list",
    )
    _one_line(
        lambda: resolve_targets(problem, so101, workpiece_transforms=np.eye(4)),
        "workpiece_transforms must be a mapping {workpiece name: value}, got ndarray",
    )
    targets = resolve_targets(problem, so101)
    assert [t.name for t in targets] == [t.name for t in problem.targets]
    assert [t.name for t in resolve_targets(problem)] == [t.name for t in targets]
    assert targets[0].point == pytest.approx(resolve_targets(problem)[0].point, abs=1e-15)


# ------------------------------------------------------------ approach sets


def test_an_approach_by_name_says_it_needs_three_numbers():
    message = _one_line(
        lambda: ApproachSet.single("down"),
        "approach axis must be three finite numbers (x, y, z), got the str 'down'",
        "straight down is (0, 0, -1)",
        "ApproachSet.vertical()",
        "planner.maps.reach_map(approach=...)",
    )
    assert "pitch:DEG" in message
    for call in (
        lambda: ApproachSet.free_roll("radial"),
        lambda: ApproachSet.within_cone("down", 10.0),
        lambda: ApproachSet.symmetric_about("down", (0.0, 0.0, 1.0)),
    ):
        _one_line(call, "approach axis must be three finite numbers (x, y, z), got the str")


@pytest.mark.parametrize(
    "call,words",
    [
        (
            lambda: ApproachSet.single(None),
            "approach axis must be three finite numbers (x, y, z), got None",
        ),
        (
            lambda: ApproachSet.single(["0", "0", "-1"]),
            "approach axis must be three finite numbers",
        ),
        (
            lambda: ApproachSet.single((0, 0)),
            "approach axis must be three finite numbers (x, y, z), got shape (2,)",
        ),
        (
            lambda: ApproachSet.single((0, 0, -1), jaw="x"),
            "jaw direction must be three finite numbers (x, y, z), got the str 'x'",
        ),
        (
            lambda: ApproachSet.within_cone((0, 0, -1), "30"),
            "cone half angle must be a number of degrees in [0, 180), got '30'",
        ),
        (
            lambda: ApproachSet.within_cone((0, 0, -1), None),
            "cone half angle must be a number of degrees",
        ),
        (
            lambda: ApproachSet("cone", (0, 0, 1), (0, 0, 1), 0.0, "0.5"),
            "approach angles must be numbers [rad], got '0.5'",
        ),
        (
            lambda: ApproachSet.vertical().rotated("I"),
            "a rotation must be a finite (3, 3) array of numbers, got the str 'I'",
        ),
        (
            lambda: ApproachSet.vertical().rotated(np.eye(4)),
            "a rotation must be a finite (3, 3) array of numbers, got shape (4, 4)",
        ),
        (
            lambda: ApproachSet.vertical().distance("x"),
            "tool axes must be numbers, got the str 'x'",
        ),
    ],
)
def test_approach_sets_refuse_what_is_not_numbers(call, words):
    _one_line(call, words)


def test_approach_sets_still_read_numbers_of_every_kind():
    s = ApproachSet.single([0, 0, -2])
    assert s.axis.tolist() == [0.0, 0.0, -1.0] and s.centre is s.axis
    assert ApproachSet.single(np.array([0, 0, -1], dtype=np.int32)).axis.tolist() == [0, 0, -1]
    assert ApproachSet.within_cone((0, 0, -1), np.float64(30)).max_angle_rad == pytest.approx(
        math.radians(30), abs=1e-15
    )
    assert ApproachSet.within_cone((0, 0, -1), 30).max_angle_rad == pytest.approx(
        math.radians(30), abs=1e-15
    )
    band = ApproachSet("symmetric", (1, 0, 0), (0, 0, 1), np.array(0.5), np.float32(0.5))
    assert band.min_angle_rad == 0.5 and band.max_angle_rad == pytest.approx(0.5, abs=1e-7)
    turned = ApproachSet.single((0, 0, -1)).rotated(np.eye(3, dtype=int))
    assert turned.axis.tolist() == [0.0, 0.0, -1.0]
    down = ApproachSet.vertical()
    assert down.distance([[0, 0, 1], [0, 0, -1]]) == pytest.approx([math.pi, 0.0], abs=1e-12)
    with pytest.raises(InputError, match="finite and non-zero"):
        down.distance([0.0, 0.0, np.nan])


# ------------------------------------------- the analysis, the robot, its chain


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda r: __import__("planner").best_approach(r, [0.2, 0, 0.1], None), "NoneType"),
        # a name was read as a sequence of four sets: "1 points but 4 approach sets"
        (
            lambda r: __import__("planner").best_approaches(r, [[0.2, 0, 0.1]], "down"),
            "got the str 'down'",
        ),
        (lambda r: __import__("planner").load_robot(r), "already loaded"),
        (lambda r: __import__("planner").load_robot(3), "got the int 3"),
        (
            lambda r: __import__("planner").model.extract_chain("so101", "a", "b"),
            "compiled mujoco.MjModel",
        ),
    ],
)
def test_the_analysis_and_the_robot_refuse_what_is_not_theirs(call, words):
    from planner import load_robot

    _one_line(lambda: call(load_robot("so101")), words)


def test_with_limits_refuses_what_is_not_a_mapping():
    from planner import load_robot
    from planner.errors import JointLimitError

    with pytest.raises(JointLimitError, match=r"^joint limits must be a mapping .* the str 'x'$"):
        load_robot("so101").with_limits("x")  # 'str' object has no attribute 'items'
