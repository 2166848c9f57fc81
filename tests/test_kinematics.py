"""Forward kinematics against an independent reading of the reference URDFs, and the numpy,
CasADi and MuJoCo backends against each other."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from utils import UrdfModel, read_urdf

from planner import fk, fk_casadi, fk_position_axis, joint_frames

N_REFERENCE = 10_000  # random configurations per comparison with a reference file
N_BACKENDS = 2_000  # random configurations per backend comparison
POS_TOL_M = 1e-9  # tool-point (and frame origin) position [m]
AXIS_TOL = 1e-9  # tool axis and rotation-matrix entries [-]
BACKEND_TOL = 1e-10  # numpy vs CasADi vs MuJoCo, positions [m] and rotation entries [-]

# Built-in robot -> (reference file, tool link, planner joint -> reference joint).
REFERENCES = {
    "so101": (
        "so101/so101_new_calib.urdf",
        "gripper_frame_link",
        {n: n for n in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")},
    ),
    "koch": (
        "koch_v1_1/follower_arm_v1.1_kinematics.urdf",
        "gripper_tcp",
        {
            "shoulder_pan": "joint_1",
            "shoulder_lift": "joint_2",
            "elbow_flex": "joint_3",
            "wrist_flex": "joint_4",
            "wrist_roll": "joint_5",
        },
    ),
}

# The built-in tool frame in the reference tool frame: Koch's gripper_tcp points its z axis
# from the fingertips back into the wrist, so the built-in site is turned half a turn about
# its y axis (z out of the fingers, x away from the moving jaw, as on the SO-101).
TOOL_TURN = {"so101": np.eye(4), "koch": np.diag([-1.0, 1.0, -1.0, 1.0])}

# The documented zero of each built-in relative to its reference file:
# q_reference = q_planner + ZERO_SHIFT (so101 uses the reference's own zero).
ZERO_SHIFT = {"so101": "none", "koch": "middle", "so100": "middle"}


def _reference_q(
    urdf: UrdfModel, names: dict[str, str], q: np.ndarray, shift: str
) -> dict[str, np.ndarray]:
    """Planner joint angles (N, 5) -> reference joint values, by the documented mapping."""
    out = {}
    for i, planner_name in enumerate(names):
        joint = urdf.joints[names[planner_name]]
        out[joint.name] = q[:, i] + (joint.middle if shift == "middle" else 0.0)
    return out


def _mj_frames(robot, q: np.ndarray, extra: dict[str, np.ndarray] | None = None):
    """MuJoCo's own FK: yields (data) after mj_kinematics for each configuration."""
    model = robot.model
    data = mujoco.MjData(model)
    extra_adr = {n: model.jnt_qposadr[model.joint(n).id] for n in (extra or {})}
    for k in range(q.shape[0]):
        data.qpos[:] = model.qpos0
        data.qpos[list(robot.chain.qpos_adr)] = q[k]
        for n, adr in extra_adr.items():
            data.qpos[adr] = extra[n][k]
        mujoco.mj_kinematics(model, data)
        yield data


# ---------------------------------------------------------------- against the reference files


@pytest.mark.parametrize("name", ["so101", "koch"])
def test_tool_pose_matches_reference_urdf(name, request, reference_dir):
    robot = request.getfixturevalue(name)
    file, tool_link, names = REFERENCES[name]
    urdf = read_urdf(reference_dir / file)
    q = robot.random_configurations(N_REFERENCE, seed=1)
    T_ref = urdf.link_frames(_reference_q(urdf, names, q, ZERO_SHIFT[name]), len(q))[tool_link]
    T_ref = T_ref @ TOOL_TURN[name]
    T = fk(robot.chain, q)
    assert np.abs(T[:, :3, 3] - T_ref[:, :3, 3]).max() <= POS_TOL_M
    assert np.abs(T[:, :3, 2] - T_ref[:, :3, 2]).max() <= AXIS_TOL  # the approach axis
    assert np.abs(T[:, :3, :3] - T_ref[:, :3, :3]).max() <= AXIS_TOL  # and the whole frame


@pytest.mark.parametrize("name", ["so101", "so100", "koch"])
def test_limits_match_reference_after_zero_shift(name, request, reference_dir):
    """Built-in limits are the reference's, moved by the documented zero (1e-12 rad)."""
    robot = request.getfixturevalue(name)
    if name == "so100":
        urdf = read_urdf(reference_dir / "so100/so100.urdf")
        names = {n: n for n in robot.joint_names}
    else:
        file, _, names = REFERENCES[name]
        urdf = read_urdf(reference_dir / file)
    for i, planner_name in enumerate(robot.joint_names):
        j = urdf.joints[names[planner_name]]
        shift = j.middle if ZERO_SHIFT[name] == "middle" else 0.0
        assert robot.lower[i] == pytest.approx(j.lower - shift, abs=1e-12)
        assert robot.upper[i] == pytest.approx(j.upper - shift, abs=1e-12)


@pytest.mark.parametrize("name", ["so101", "so100", "koch"])
def test_every_reference_link_frame_matches_the_builtin_body(name, request, reference_dir):
    """Each reference link that the built-in model has as a body (same name) sits at the
    same pose, gripper joint included, over random configurations (1e-9 m, 1e-9)."""
    robot = request.getfixturevalue(name)
    file = {"so101": REFERENCES["so101"][0], "koch": REFERENCES["koch"][0]}.get(
        name, "so100/so100.urdf"
    )
    urdf = read_urdf(reference_dir / file)
    names = REFERENCES[name][2] if name in REFERENCES else {n: n for n in robot.joint_names}
    ref_gripper = {"koch": "joint_6"}.get(name, "gripper")
    model = robot.model
    g_lo, g_hi = model.jnt_range[model.joint("gripper").id]
    rng = np.random.default_rng(2)
    q = robot.random_configurations(N_REFERENCE, seed=2)
    g = rng.uniform(g_lo, g_hi, size=len(q))
    q_ref = _reference_q(urdf, names, q, ZERO_SHIFT[name])
    q_ref[ref_gripper] = g + (
        urdf.joints[ref_gripper].middle if ZERO_SHIFT[name] == "middle" else 0
    )
    ref = urdf.link_frames(q_ref, len(q))
    bodies = [
        link for link in urdf.links if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link) >= 0
    ]
    expected = {"so101": 7, "so100": 7, "koch": 8}[name]  # every link but tool frames
    assert len(bodies) == expected, bodies
    ids = [model.body(robot.base_frame).id] + [model.body(b).id for b in bodies]
    xpos = np.empty((len(q), len(ids), 3))
    xmat = np.empty((len(q), len(ids), 3, 3))
    for k, data in enumerate(_mj_frames(robot, q, {"gripper": g})):
        xpos[k] = data.xpos[ids]
        xmat[k] = data.xmat[ids].reshape(-1, 3, 3)
    # the reference frames are in the root link's frame, which is the built-in base body
    R0t = xmat[:, 0].transpose(0, 2, 1)
    p = np.einsum("nij,nbj->nbi", R0t, xpos[:, 1:] - xpos[:, :1])
    R = np.einsum("nij,nbjk->nbik", R0t, xmat[:, 1:])
    p_ref = np.stack([ref[b][:, :3, 3] for b in bodies], axis=1)
    R_ref = np.stack([ref[b][:, :3, :3] for b in bodies], axis=1)
    pos_err = np.abs(p - p_ref).max()
    rot_err = np.abs(R - R_ref).max()
    assert pos_err <= POS_TOL_M
    assert rot_err <= AXIS_TOL


def test_so100_chain_frames_match_reference(so100, reference_dir):
    """SO-100 against so100.urdf for every frame the chain has: each joint frame's z is the
    reference joint axis and its origin lies on that axis; the tool frame is the documented
    one on the reference's gripper link (1e-9 m, 1e-9)."""
    urdf = read_urdf(reference_dir / "so100/so100.urdf")
    names = {n: n for n in so100.joint_names}
    q = so100.random_configurations(N_REFERENCE, seed=3)
    ref = urdf.link_frames(_reference_q(urdf, names, q, "middle"), len(q))
    F = joint_frames(so100.chain, q)
    for i, joint_name in enumerate(so100.joint_names):
        j = urdf.joints[joint_name]
        T_child = ref[j.child]
        axis = T_child[:, :3, :3] @ (j.axis / np.linalg.norm(j.axis))
        assert np.abs(F[:, i, :3, 2] - axis).max() <= AXIS_TOL, joint_name
        d = F[:, i, :3, 3] - T_child[:, :3, 3]
        assert np.linalg.norm(np.cross(d, axis), axis=1).max() <= POS_TOL_M, joint_name

    # The tool frame as the README and so100.xml define it, on the URDF's gripper link:
    # 7.9 mm off the roll axis (+x, away from the jaw pivot at x = -20.2 mm), 99.1 mm out
    # along -y (74.7 mm past the jaw pivot at y = -24.4 mm), z = -y (out of the fingers),
    # x = x, so y = z cross x = +z.
    T_gripper_tool = np.eye(4)
    T_gripper_tool[:3, :3] = np.column_stack([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    T_gripper_tool[:3, 3] = [0.0079, -0.0991, 0.0]
    T_ref = ref["gripper"] @ T_gripper_tool
    assert np.abs(F[:, 5, :3, 3] - T_ref[:, :3, 3]).max() <= POS_TOL_M
    assert np.abs(F[:, 5, :3, :3] - T_ref[:, :3, :3]).max() <= AXIS_TOL


# ---------------------------------------------------------------- the backends against each other


@pytest.mark.parametrize("name", ["so101", "so100", "koch", "lekiwi"])
def test_numpy_casadi_and_mujoco_fk_agree(name, request):
    robot = request.getfixturevalue(name)
    q = robot.random_configurations(N_BACKENDS, seed=4)
    T = fk(robot.chain, q)

    f = fk_casadi(robot.chain).map(len(q))
    T_ca = np.asarray(f(q.T)).reshape(4, len(q), 4).transpose(1, 0, 2)
    assert np.abs(T_ca - T).max() <= BACKEND_TOL

    # MuJoCo's FK of the tool site, expressed in the base frame.
    sid = robot.model.site(robot.tool_frame).id
    T_base_world = np.linalg.inv(robot.T_world_base)
    T_mj = np.empty_like(T)
    for k, data in enumerate(_mj_frames(robot, q)):
        T_world_tool = np.eye(4)
        T_world_tool[:3, :3] = data.site_xmat[sid].reshape(3, 3)
        T_world_tool[:3, 3] = data.site_xpos[sid]
        T_mj[k] = T_base_world @ T_world_tool
    assert np.abs(T_mj - T).max() <= BACKEND_TOL


@pytest.mark.parametrize("name", ["so101", "koch", "lekiwi"])
def test_joint_frames_consistent_with_fk_and_mujoco(name, request):
    """Tool frame = fk; joint i frame: z = MuJoCo's joint axis, origin = its anchor (1e-10)."""
    robot = request.getfixturevalue(name)
    q = robot.random_configurations(N_BACKENDS, seed=5)
    F = joint_frames(robot.chain, q)
    assert F.shape == (len(q), 6, 4, 4)
    assert np.abs(F[:, 5] - fk(robot.chain, q)).max() <= BACKEND_TOL
    pos, axis = fk_position_axis(robot.chain, q)
    assert np.abs(pos - F[:, 5, :3, 3]).max() <= BACKEND_TOL
    assert np.abs(axis - F[:, 5, :3, 2]).max() <= BACKEND_TOL

    R_bw = robot.T_world_base[:3, :3].T
    p_w = robot.T_world_base[:3, 3]
    jids = [robot.model.joint(n).id for n in robot.joint_names]
    err_axis = err_anchor = 0.0
    for k, data in enumerate(_mj_frames(robot, q)):
        for i, j in enumerate(jids):
            err_axis = max(err_axis, np.abs(R_bw @ data.xaxis[j] - F[k, i, :3, 2]).max())
            anchor = R_bw @ (data.xanchor[j] - p_w)
            err_anchor = max(err_anchor, np.abs(anchor - F[k, i, :3, 3]).max())
    assert err_axis <= BACKEND_TOL
    assert err_anchor <= BACKEND_TOL
    # each joint frame turns about its own z: frame i's z is unchanged by joint i's angle
    q2 = q.copy()
    q2[:, 2] += 0.3
    F2 = joint_frames(robot.chain, q2)
    assert np.abs(F2[:, 2, :3, 2] - F[:, 2, :3, 2]).max() <= BACKEND_TOL


def test_fk_shapes_and_single_configuration(so101):
    q = so101.random_configurations(7, seed=6)
    T = fk(so101.chain, q)
    assert T.shape == (7, 4, 4)
    assert np.abs(fk(so101.chain, q[3]) - T[3]).max() == 0.0
    assert np.abs(T[:, 3] - [0, 0, 0, 1]).max() == 0.0
    R = T[:, :3, :3]
    assert np.abs(R @ R.transpose(0, 2, 1) - np.eye(3)).max() <= 1e-12
    assert joint_frames(so101.chain, q[0]).shape == (6, 4, 4)
    pos, axis = fk_position_axis(so101.chain, q[0])
    assert pos.shape == axis.shape == (3,)
    # larger than one internal block, so the chunking is exercised
    qb = so101.random_configurations((1 << 15) + 5, seed=7)
    assert np.abs(fk(so101.chain, qb)[-5:] - fk(so101.chain, qb[-5:])).max() <= 1e-15


@pytest.mark.parametrize("bad", [np.zeros(4), np.zeros((3, 6)), np.zeros((2, 2, 5))])
def test_fk_rejects_wrong_shapes(so101, bad):
    with pytest.raises(ValueError, match=r"shape \(5,\) or \(N, 5\)"):
        fk(so101.chain, bad)


def test_readme_zero_mapping_matches_the_reference_files(reference_dir):
    """The docs' table of zeros and names (docs/robots.md) is the mapping these tests use
    (1e-12 rad)."""
    readme = (Path(__file__).resolve().parents[1] / "docs" / "robots.md").read_text()
    rows = re.findall(
        r"^\| `(\w+)` \| `(\w+)` \| ([-\d.]+) \| `(\w+)` \| ([-\d.]+) \|$", readme, re.M
    )
    assert [r[0] for r in rows] == [*REFERENCES["koch"][2], "gripper"]
    so100 = read_urdf(reference_dir / "so100/so100.urdf")
    koch = read_urdf(reference_dir / REFERENCES["koch"][0])
    koch_names = {**REFERENCES["koch"][2], "gripper": "joint_6"}
    for planner_name, so100_name, so100_mid, koch_name, koch_mid in rows:
        assert so100_name == planner_name
        assert koch_name == koch_names[planner_name]
        assert float(so100_mid) == pytest.approx(so100.joints[so100_name].middle, abs=1e-12)
        assert float(koch_mid) == pytest.approx(koch.joints[koch_name].middle, abs=1e-12)
