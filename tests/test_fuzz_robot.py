"""Property tests of the model loader: random and mutated URDF and MJCF files end in a
valid robot or a one-line ``PlannerError``, never another exception; hostile XML (entity
expansion, deep nesting, huge numbers, external references) is rejected before MuJoCo's
compiler sees it, and nothing outside the given file is opened.

Each input kind (URDF, MJCF) gets ``FUZZ_EXAMPLES`` (2,000) derandomized cases, half
mutations of real descriptions and half random arms: the same inputs on every run. The seeds are the project's own documents (the built-in MJCF models and the toy URDF
of ``tests/utils.py``) and, when present, the public reference descriptions.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import REFERENCE
from fuzzing import (
    FileAccessWatch,
    assert_one_line_error,
    fuzz_settings,
    hostile_strings,
    in_directory,
    mutated_xml,
)
from hypothesis import event, given
from hypothesis import strategies as st
from utils import URDF_WITH_FIVE_JOINTS

from planner import load_robot
from planner.errors import JointLimitError, PlannerError, RobotFileError

MODELS = Path(__file__).resolve().parents[1] / "planner" / "model" / "builtin"

URDF_SEEDS = [URDF_WITH_FIVE_JOINTS] + [
    p.read_text()
    for p in sorted(REFERENCE.glob("*/*.urdf"))
    if p.is_file() and p.stat().st_size < 200_000
]
MJCF_SEEDS = [(MODELS / f"{n}.xml").read_text() for n in ("so101", "so100", "koch")] + [
    p.read_text() for p in sorted(REFERENCE.glob("*/*.xml")) if p.is_file()
]

_NAMES = sorted(
    {
        name
        for text in URDF_SEEDS + MJCF_SEEDS
        for name in __import__("re").findall(r'name="([^"]+)"', text)
    }
)


def _check_loaded(robot) -> None:
    """What a robot that loaded must satisfy: five joints with finite limits of at most one
    turn, and finite forward kinematics everywhere inside them."""
    assert len(robot.joint_names) == 5
    assert np.all(np.isfinite(robot.lower)) and np.all(np.isfinite(robot.upper))
    assert np.all(robot.lower < robot.upper)
    assert np.all(robot.upper - robot.lower <= 2 * math.pi + 1e-9)
    assert np.all(np.isfinite(robot.chain.A))
    q = robot.random_configurations(8, seed=0)
    q = np.vstack([q, robot.lower, robot.upper])
    T = robot.fk(q)
    assert np.all(np.isfinite(T))


def _load_case(text: bytes, suffix: str, tool_frame: str | None) -> None:
    with tempfile.TemporaryDirectory() as tmp, in_directory(Path(tmp)):
        path = Path(tmp) / f"robot{suffix}"
        path.write_bytes(text)
        try:
            robot = load_robot(path, tool_frame=tool_frame)
        except PlannerError as exc:
            assert_one_line_error(exc)
            event(f"rejected: {type(exc).__name__}")
        else:
            _check_loaded(robot)
            event("loaded")
        # nothing is written next to the file or into the working directory
        # (MuJoCo writes MUJOCO_LOG.TXT on a warning unless told otherwise)
        assert sorted(os.listdir(tmp)) == [path.name]


_TOOL_FRAMES = st.one_of(
    st.none(),
    st.sampled_from(_NAMES),
    hostile_strings(nul=False),
)


@fuzz_settings(0.5)
@given(text=mutated_xml(URDF_SEEDS), tool_frame=_TOOL_FRAMES)
def test_mutated_urdf_loads_or_fails_cleanly(text, tool_frame):
    _load_case(text, ".urdf", tool_frame)


@fuzz_settings(0.5)
@given(text=mutated_xml(MJCF_SEEDS), tool_frame=_TOOL_FRAMES)
def test_mutated_mjcf_loads_or_fails_cleanly(text, tool_frame):
    _load_case(text, ".xml", tool_frame)


# ------------------------------------------------------------ random arms

_AXES = ["1 0 0", "0 1 0", "0 0 1", "-1 0 0", "0 -1 0", "0 0 -1", "0 0 0", "1 1 0"]
_HOSTILE_NUMBERS = [
    "nan",
    "-inf",
    "Infinity",
    "1e999",
    "1e300",
    "-1e308",
    "5e-324",
    "",
    "abc",
    "1 2",
    "9" * 400,
]


@st.composite
def _arm_numbers(draw, n: int) -> list[float | str]:
    """n plausible numbers in [-0.4, 0.4] (1 mm steps), a few of them sometimes replaced by
    hostile text (cheap draws: thousands of cases a test)."""
    values: list[float | str] = [
        v / 1000 for v in draw(st.lists(st.integers(-400, 400), min_size=n, max_size=n))
    ]
    for _ in range(draw(st.sampled_from([0, 0, 0, 0, 1, 2]))):
        values[draw(st.integers(0, n - 1))] = draw(st.sampled_from(_HOSTILE_NUMBERS))
    return values


def _fmt(v: float | str, scale: float = 1.0, sign: int = 0) -> str:
    """A number as text, scaled and with its sign forced (hostile text stays as it is)."""
    if isinstance(v, str):
        return v
    v = abs(v) * sign if sign else v
    return f"{v * scale:g}"


@st.composite
def random_urdf_arm(draw) -> bytes:
    """A URDF of a base, moving joints (five, mostly revolute) and a tool frame, with
    random origins, axes and limits, sometimes a hostile number."""
    n = draw(st.sampled_from([5, 5, 5, 5, 4, 6]))
    kinds = ["revolute"] * 40 + ["continuous", "prismatic", "fixed", "floating", "bogus"]
    x = iter(draw(_arm_numbers(8 * (n + 1))))
    links = [f"l{i}" for i in range(n + 1)] + ["tool"]
    joints = []
    for i in range(n + 1):
        kind = "fixed" if i == n else draw(st.sampled_from(kinds))
        xyz = " ".join(_fmt(next(x)) for _ in range(3))
        rpy = " ".join(_fmt(next(x), 8) for _ in range(3))
        lo, hi = _fmt(next(x), 8, -1), _fmt(next(x), 8, 1)
        axis = draw(st.sampled_from(_AXES))
        joints.append(
            f'<joint name="j{i}" type="{kind}"><origin xyz="{xyz}" rpy="{rpy}"/>'
            f'<parent link="{links[i]}"/><child link="{links[i + 1]}"/><axis xyz="{axis}"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/></joint>'
        )
    body = "".join(f'<link name="{name}"/>' for name in links) + "".join(joints)
    return f'<robot name="random">{body}</robot>'.encode()


@st.composite
def random_mjcf_arm(draw) -> bytes:
    """An MJCF of nested bodies with (mostly) hinge joints, capsules and a tool site, with
    random positions, axes, ranges and compiler angle units, sometimes a hostile number."""
    n = draw(st.sampled_from([5, 5, 5, 5, 4, 6]))
    angle = draw(st.sampled_from(["radian", "degree", None]))
    deg = 1.0 if angle == "radian" else 180 / math.pi  # MJCF's default unit is degrees
    x = iter(draw(_arm_numbers(6 * n + 3)))
    kinds = ["hinge"] * 40 + ["slide", "ball", "free"]
    opening = ""
    for i in range(n):
        pos = " ".join(_fmt(next(x)) for _ in range(3))
        lo, hi = _fmt(next(x), 8 * deg, -1), _fmt(next(x), 8 * deg, 1)
        size = next(x)
        size = size if isinstance(size, str) else f"{abs(size) / 10 + 0.005:g}"
        attrs = (
            f'name="j{i}" type="{draw(st.sampled_from(kinds))}" '
            f'axis="{draw(st.sampled_from(_AXES))}" range="{lo} {hi}"'
        )
        opening += (
            f'<body name="b{i}" pos="{pos}"><joint {attrs}/>'
            f'<geom type="capsule" size="{size}" fromto="0 0 0 0.05 0 0"/>'
        )
    site = f'<site name="tool" pos="{" ".join(_fmt(next(x)) for _ in range(3))}"/>'
    compiler = f'<compiler angle="{angle}"/>' if angle else ""
    return (
        f'<mujoco model="random">{compiler}<worldbody><body name="base">'
        f"{opening}{site}{'</body>' * n}</body></worldbody></mujoco>"
    ).encode()


@fuzz_settings(0.5)
@given(text=random_urdf_arm())
def test_random_urdf_arm_loads_or_fails_cleanly(text):
    _load_case(text, ".urdf", "tool")


@fuzz_settings(0.5)
@given(text=random_mjcf_arm())
def test_random_mjcf_arm_loads_or_fails_cleanly(text):
    _load_case(text, ".xml", "tool")


# --------------------------------------------------------------------- hostile XML


def _laughs(levels: int = 9) -> str:
    ents = ['<!ENTITY lol0 "lol">'] + [
        f'<!ENTITY lol{i} "{f"&lol{i - 1};" * 10}">' for i in range(1, levels + 1)
    ]
    return (
        f'<?xml version="1.0"?><!DOCTYPE robot [{"".join(ents)}]>'
        f'<robot name="&lol{levels};"><link name="a"/></robot>'
    )


def _chain_urdf(n: int) -> str:
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>'
        for i in range(n)
    )
    return f'<robot name="r">{links}{joints}</robot>'


def hostile_documents(secret: Path) -> dict[str, tuple[str, str, str]]:
    """name -> (file suffix, text, a phrase of the expected message). ``secret`` is a
    folder outside the file's own, holding files the documents point at."""
    s = secret
    deep = 100_000
    return {
        "billion_laughs": (".urdf", _laughs(), "DTD"),
        "quadratic_blowup": (
            ".urdf",
            f'<!DOCTYPE r [<!ENTITY a "{"x" * 50_000}">]><robot name="r">{"&a;" * 50_000}</robot>',
            "DTD",
        ),
        "external_entity": (
            ".urdf",
            f'<!DOCTYPE r [<!ENTITY x SYSTEM "file://{s}/secret.txt">]><robot name="&x;"/>',
            "DTD",
        ),
        "parameter_entity": (
            ".xml",
            f'<!DOCTYPE m [<!ENTITY % p SYSTEM "file://{s}/secret.dtd"> %p;]><mujoco/>',
            "DTD",
        ),
        "external_dtd": (
            ".xml",
            f'<!DOCTYPE mujoco SYSTEM "file://{s}/secret.dtd"><mujoco/>',
            "DTD",
        ),
        "xinclude": (
            ".xml",
            '<mujoco xmlns:xi="http://www.w3.org/2001/XInclude">'
            f'<xi:include href="{s}/secret.xml" parse="xml"/></mujoco>',
            "outside file",
        ),
        "mjcf_include": (".xml", f'<mujoco><include file="{s}/secret.xml"/></mujoco>', "include"),
        "mjcf_model_asset": (
            ".xml",
            f'<mujoco><asset><model name="m" file="{s}/secret.xml"/></asset>'
            '<worldbody><body name="b"><attach model="m" prefix="a"/></body></worldbody></mujoco>',
            "outside file",
        ),
        "mjcf_mesh_texture_hfield_skin": (
            ".xml",
            f'<mujoco><compiler meshdir="{s}" texturedir="{s}" assetdir="{s}"/><asset>'
            f'<mesh name="m" file="{s}/secret.stl"/><hfield name="h" file="{s}/secret.png"/>'
            f'<texture name="t" type="2d" file="{s}/secret.png"/><material name="mat" '
            'texture="t"/></asset><deformable><skin file="'
            f'{s}/secret.skn"/></deformable><worldbody><geom type="mesh" mesh="m"/>'
            '<geom type="hfield" hfield="h"/><body name="tool"/></worldbody></mujoco>',
            "",
        ),
        "urdf_mesh_uris": (
            ".urdf",
            '<robot name="r"><link name="a"><visual><geometry><mesh filename="file://'
            f'{s}/secret.stl"/></geometry></visual><collision><geometry><mesh filename="'
            f'{s}/secret.stl"/></geometry></collision></link><mujoco><include file="'
            f'{s}/secret.xml"/><compiler meshdir="{s}"/></mujoco></robot>',
            "",
        ),
        "processing_instruction": (
            ".xml",
            f'<?xml-stylesheet href="file://{s}/secret.txt"?><mujoco/>',
            "",
        ),
        "deep_nesting": (".xml", "<mujoco>" + "<a>" * deep + "</a>" * deep + "</mujoco>", "deep"),
        "deep_bodies": (
            ".xml",
            "<mujoco><worldbody>"
            + '<body><joint/><geom size="0.01"/>' * 5000
            + "</body>" * 5000
            + "</worldbody></mujoco>",
            "deep",
        ),
        "long_chain": (".urdf", _chain_urdf(1000), "links"),
        "many_attributes": (
            ".xml",
            "<mujoco " + " ".join(f'a{i}="1"' for i in range(100_000)) + "/>",
            "attributes",
        ),
        "many_elements": (
            ".xml",
            "<mujoco><worldbody>" + '<geom size="1"/>' * 300_000 + "</worldbody></mujoco>",
            "elements",
        ),
        "huge_numbers": (
            ".urdf",
            URDF_WITH_FIVE_JOINTS.replace('xyz="0.1 0 0"', 'xyz="1e308 1e308 1e308"', 1),
            "",
        ),
        "overflowing_number": (
            ".urdf",
            URDF_WITH_FIVE_JOINTS.replace('xyz="0.1 0 0"', 'xyz="1e999 0 0"', 1),
            "",
        ),
        "very_long_number": (
            ".urdf",
            URDF_WITH_FIVE_JOINTS.replace('xyz="0.1 0 0"', f'xyz="{"9" * 1_000_000} 0 0"', 1),
            "",
        ),
        "nan_limit": (
            ".urdf",
            URDF_WITH_FIVE_JOINTS.replace('lower="-1.5"', 'lower="nan"', 1),
            "finite",
        ),
        "inf_limits": (
            ".urdf",
            URDF_WITH_FIVE_JOINTS.replace(
                'lower="-1.5" upper="1.5"', 'lower="-inf" upper="inf"', 1
            ),
            "finite",
        ),
        "nan_origin": (
            ".urdf",
            URDF_WITH_FIVE_JOINTS.replace('xyz="0.1 0 0"', 'xyz="nan 0 0"', 1),
            "finite",
        ),
    }


def _sentinels(folder: Path) -> None:
    for name in (
        "secret.txt",
        "secret.dtd",
        "secret.xml",
        "secret.stl",
        "secret.png",
        "secret.skn",
    ):
        (folder / name).write_text("<mujoco/>" if name.endswith(".xml") else "SENTINEL\n")


@pytest.fixture(scope="module")
def outside(tmp_path_factory):
    """A folder outside every robot file's own, with files the hostile documents name,
    watched for any open or read."""
    folder = tmp_path_factory.mktemp("outside")
    _sentinels(folder)
    watch = FileAccessWatch(folder)
    if not watch.available:
        pytest.skip("inotify is not available here")
    yield folder, watch
    watch.close()


def test_file_access_watch_sees_an_open(outside):
    folder, watch = outside
    watch.events()
    (folder / "secret.txt").read_bytes()
    assert "secret.txt" in watch.events()


_HOSTILE = sorted(hostile_documents(Path("/x")))


@pytest.mark.parametrize("name", _HOSTILE)
def test_hostile_xml_is_rejected_without_reading_outside_files(name, outside, tmp_path):
    folder, watch = outside
    suffix, text, phrase = hostile_documents(folder)[name]
    path = tmp_path / f"hostile{suffix}"
    path.write_text(text)
    watch.events()
    with in_directory(tmp_path), pytest.raises(PlannerError) as info:
        load_robot(path)
    assert watch.events() == [], f"{name}: opened files outside {path}"
    assert_one_line_error(info.value)
    assert str(path) in str(info.value), "the message names the file"
    assert phrase.lower() in str(info.value).lower(), str(info.value)
    assert sorted(os.listdir(tmp_path)) == [path.name]  # no MUJOCO_LOG.TXT or other file
    if phrase in ("DTD", "deep", "links", "attributes", "elements", "outside file", "include"):
        # rejected by the planner's own checks, before MuJoCo's compiler saw the text
        assert isinstance(info.value, RobotFileError)
        assert "MuJoCo could not compile" not in str(info.value)
    if phrase == "finite":
        assert isinstance(info.value, (RobotFileError, JointLimitError))
