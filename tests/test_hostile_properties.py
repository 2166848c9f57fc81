"""Property tests (hypothesis) for the classes of hostile input: sizes, nesting depth,
non-finite values, paths.

- sizes: the sweep-line polygon check accepts exactly the polygons the direct comparison
  of every pair of edges accepts (on small integer grids, where touching and collinear
  edges are common, and on star-shaped outlines with swapped vertices); more vertices
  than the budget is a one-line error;
- nesting depth and integer sizes: any JSON or TOML document parses, or is refused with a
  DocumentError exactly when it nests deeper than MAX_DEPTH or holds an integer beyond
  2^53;
- non-finite values: NaN, infinities and out-of-range values put anywhere in a dataset's
  arm columns or timestamps are reported with exactly their (episode, frame) and never
  reach a verdict; in limits and calibration files they are one-line errors;
- paths: whatever data_path template info.json holds, the reader refuses it or reads only
  files inside the dataset folder (a planted dataset beside it is never read).
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from fuzzing import assert_one_line_error, fuzz_settings, toml_dumps
from hypothesis import assume, given
from hypothesis import strategies as st

from planner.errors import InputError
from planner.io import DocumentError, parse_json, parse_toml
from planner.io.documents import MAX_DEPTH, MAX_INT
from planner.problem import MAX_POLYGON_VERTICES
from planner.problem.polygon import validate_polygon

# ----------------------------------------------------------------------- sizes


def _touch(a, b, c, d) -> bool:
    """Closed segments ab and cd share a point (exact for small integers)."""

    def cross(o, p, q):
        return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])

    def on(p, q, r):
        return min(q[0], r[0]) <= p[0] <= max(q[0], r[0]) and min(q[1], r[1]) <= p[1] <= max(
            q[1], r[1]
        )

    d1, d2, d3, d4 = cross(c, d, a), cross(c, d, b), cross(a, b, c), cross(a, b, d)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return (
        (d1 == 0 and on(a, c, d))
        or (d2 == 0 and on(b, c, d))
        or (d3 == 0 and on(c, a, b))
        or (d4 == 0 and on(d, a, b))
    )


def simple_by_pairs(v) -> bool:
    """The direct test: no two non-neighbouring edges meet, no edge doubles back along its
    neighbour, the area is not zero."""
    n = len(v)
    for i in range(n):
        a, b, c = v[i - 1], v[i], v[(i + 1) % n]
        e1 = (b[0] - a[0], b[1] - a[1])
        e2 = (c[0] - b[0], c[1] - b[1])
        if e1[0] * e2[1] - e1[1] * e2[0] == 0 and e1[0] * e2[0] + e1[1] * e2[1] < 0:
            return False
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if _touch(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                return False
    area = sum(v[i][0] * v[(i + 1) % n][1] - v[(i + 1) % n][0] * v[i][1] for i in range(n))
    return area != 0


def _accepts(points) -> bool:
    try:
        validate_polygon(points)
    except InputError as exc:
        assert_one_line_error(exc)
        return False
    return True


@st.composite
def grid_polygons(draw):
    n = draw(st.integers(3, 12))
    g = draw(st.sampled_from([2, 3, 4, 6, 10]))
    pts = draw(st.lists(st.tuples(st.integers(0, g), st.integers(0, g)), min_size=n, max_size=n))
    assume(all(pts[i] != pts[(i + 1) % n] for i in range(n)))
    assume(pts[0] != pts[-1])
    return pts


@fuzz_settings(0.5)
@given(grid_polygons(), st.sampled_from([1.0, 0.37, 1e-3]))
def test_sweep_accepts_what_the_pairwise_test_accepts(pts, scale):
    """Metre-sized and millimetre-sized copies: the area bound (1e-6 m^2) aside, the sweep
    and the direct comparison of every pair agree."""
    scaled = [(x * scale, y * scale) for x, y in pts]
    want = simple_by_pairs(pts)
    area = (
        abs(
            sum(
                x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1], strict=True)
            )
        )
        / 2
    )
    assume(not 0.5e-6 <= area * scale * scale <= 2e-6)  # the area bound's own rounding
    if area * scale * scale < 1e-6:
        want = False
    assert _accepts(scaled) == want, pts


@fuzz_settings(0.02)
@given(st.integers(16, 150), st.integers(0, 2**32 - 1), st.integers(0, 3))
def test_sweep_on_star_shaped_outlines_with_swaps(n, seed, swaps):
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    radii = rng.uniform(0.3, 1.0, n)
    pts = [
        (float(r * math.cos(a)), float(r * math.sin(a))) for a, r in zip(angles, radii, strict=True)
    ]
    for _ in range(swaps):
        i, j = rng.integers(0, n, 2)
        pts[i], pts[j] = pts[j], pts[i]
    assume(all(pts[i] != pts[(i + 1) % n] for i in range(n)))
    assert _accepts(pts) == simple_by_pairs(pts)  # random floats: no exact ties


@fuzz_settings(0.01)
@given(st.integers(MAX_POLYGON_VERTICES + 1, MAX_POLYGON_VERTICES + 3000))
def test_more_vertices_than_the_budget_is_one_line(n):
    pts = [(math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n)) for k in range(n)]
    with pytest.raises(InputError) as info:
        validate_polygon(pts)
    assert_one_line_error(info.value)
    assert f"at most {MAX_POLYGON_VERTICES} vertices, got {n}" in str(info.value)


# ----------------------------------------------------------------------- nesting depth


def _depth(v) -> int:
    if isinstance(v, dict):
        return 1 + max((_depth(x) for x in v.values()), default=0)
    if isinstance(v, list):
        return 1 + max((_depth(x) for x in v), default=0)
    return 0


def _max_int(v) -> int:
    if isinstance(v, dict):
        return max((_max_int(x) for x in v.values()), default=0)
    if isinstance(v, list):
        return max((_max_int(x) for x in v), default=0)
    return abs(v) if isinstance(v, int) and not isinstance(v, bool) else 0


_INTS = st.one_of(
    st.integers(-(2**53), 2**53),
    st.integers(2**53 + 1, 10**400),
    st.integers(-(10**400), -(2**53) - 1),
)
_SCALARS = st.one_of(
    _INTS, st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=5), st.booleans()
)


@st.composite
def nested(draw):
    """A value nested to a chosen depth (up to twice the bound) with scalars around it."""
    depth = draw(st.integers(0, 2 * MAX_DEPTH))
    v = draw(_SCALARS)
    for _ in range(depth):
        if draw(st.booleans()):
            v = [v, *draw(st.lists(_SCALARS, max_size=2))]
        else:
            v = {draw(st.sampled_from(["a", "b", "key"])): v}
    return v


@fuzz_settings(0.1)
@given(nested())
def test_json_documents_are_parsed_or_refused_by_the_bounds(v):
    doc = {"x": v}
    text = json.dumps(doc)
    too_deep = _depth(doc) > MAX_DEPTH
    too_big = _max_int(doc) > MAX_INT
    if len(str(_max_int(doc))) > 30:  # refused while parsing, before the value exists
        too_big = True
    try:
        got = parse_json(text)
    except DocumentError as exc:
        assert_one_line_error(exc)
        assert too_deep or too_big, (str(exc), text[:200])
        return
    assert not too_deep and not too_big
    assert got == json.loads(text)


@fuzz_settings(0.1)
@given(nested())
def test_toml_documents_are_parsed_or_refused_by_the_bounds(v):
    doc = {"x": v}
    text = toml_dumps(doc)
    import tomllib

    try:
        ref = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError, ValueError):
        ref = None
    try:
        got = parse_toml(text)
    except DocumentError as exc:
        assert_one_line_error(exc)
        assert ref is None or _depth(ref) > MAX_DEPTH or _max_int(ref) > MAX_INT, str(exc)
        return
    assert got == ref
    assert _depth(got) <= MAX_DEPTH and _max_int(got) <= MAX_INT


@fuzz_settings(0.05)
@given(st.integers(0, 200_000), st.sampled_from(["[", '{"a": ', '[{"a": ']))
def test_deep_json_text_never_recurses(k, opener):
    closer = {"[": "]", '{"a": ': "}", '[{"a": ': "}]"}[opener]
    text = opener * k + "0" + closer * k
    levels = k * (opener.count("{") + opener.count("["))
    try:
        parse_json(text)
    except DocumentError as exc:
        assert_one_line_error(exc)
        assert levels > MAX_DEPTH, (levels, str(exc))
    else:
        assert levels <= MAX_DEPTH


def _pairs_text(node) -> str:
    """JSON text of a tree whose objects are lists of (key, value) pairs (keys may repeat)."""
    if isinstance(node, tuple):
        return "{" + ", ".join(f"{json.dumps(k)}: {_pairs_text(v)}" for k, v in node) + "}"
    if isinstance(node, list):
        return "[" + ", ".join(_pairs_text(v) for v in node) + "]"
    return json.dumps(node)


def _first_duplicate(node, path=()):
    """(path of the object, key) of the first object, in parse order (inner objects end
    first), that gives a key twice; None when there is none."""
    if isinstance(node, list):
        steps = list(enumerate(node))
    elif isinstance(node, tuple):
        steps = list(node)
    else:
        steps = []
    for step, child in steps:
        hit = _first_duplicate(child, (*path, step))
        if hit is not None:
            return hit
    if isinstance(node, tuple):
        keys = [k for k, _ in node]
        for i, k in enumerate(keys):
            if k in keys[:i]:
                return path, k
    return None


_KEYS = st.sampled_from(["fps", "names", "a", "x y"])
_PAIR_TREES = st.recursive(
    st.integers(-5, 5) | st.text("ab", max_size=2),
    lambda inner: (
        st.lists(inner, max_size=3) | st.lists(st.tuples(_KEYS, inner), max_size=4).map(tuple)
    ),
    max_leaves=12,
)


@fuzz_settings(0.1)
@given(st.lists(st.tuples(_KEYS, _PAIR_TREES), max_size=4).map(tuple))
def test_json_objects_with_a_key_twice_are_refused_naming_it(tree):
    from planner.io import DuplicateKeyError
    from planner.io.documents import key_path

    text = _pairs_text(tree)
    hit = _first_duplicate(tree)
    try:
        got = parse_json(text)
    except DuplicateKeyError as exc:
        assert_one_line_error(exc)
        assert hit is not None, text
        path, key = hit
        assert exc.key == key
        where = f" in the object {key_path(list(path))}" if path else ""
        assert str(exc) == (
            f"the key {json.dumps(key)} is given twice{where}; JSON keys are unique: keep one"
        )
        return
    assert hit is None, text
    assert got == json.loads(text)


def test_every_json_reader_of_the_package_refuses_keys_given_twice():
    """json.load/json.loads appear only in planner/io/documents.py, with the hook, so
    info.json, limits and calibration files all refuse a key given twice."""
    import re
    from pathlib import Path

    from planner.io import unique_keys

    root = Path(__file__).resolve().parents[1] / "planner"
    readers = {
        str(p.relative_to(root.parent))
        for p in root.rglob("*.py")
        if re.search(r"\bjson\.loads?\(|JSONDecoder\(", p.read_text())
    }
    assert readers == {"planner/io/documents.py"}
    assert parse_json('{"a": {"b": 1}}') == {"a": {"b": 1}}
    with pytest.raises(DocumentError, match='the key "b" is given twice in the object a;'):
        parse_json('{"a": {"b": 1, "b": 1}}')
    with pytest.raises(DocumentError, match='^the key "fps" is given twice; JSON keys'):
        parse_json('{"fps": 30, "features": {}, "fps": 30}')
    with pytest.raises(DocumentError, match='^the key "b" is given twice; JSON keys'):
        parse_json('{"a": {"b": 1, "b": 2}, "c": NaN}')  # a fault after it: the key alone
    assert unique_keys([("a", 1), ("b", 2)]) == {"a": 1, "b": 2}


# ----------------------------------------------------------------------- non-finite values


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    pytest.importorskip("pyarrow")
    from lerobot_data import smooth_random_episodes, write_dataset

    from planner import load_robot

    robot = load_robot("so101")
    root = tmp_path_factory.mktemp("nf") / "ds"
    write_dataset(root, robot, smooth_random_episodes(robot, 3, 12, seed=1), frames_per_file=20)
    return robot, root


_BAD = st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -2e5])


@fuzz_settings(0.03)
@given(
    st.lists(st.tuples(st.integers(0, 35), st.integers(0, 5), _BAD), min_size=1, max_size=4),
    st.sampled_from(["observation.state", "action", "timestamp"]),
)
def test_bad_values_anywhere_are_reported_by_episode_and_frame(
    small_dataset, tmp_path_factory, edits, column
):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from planner.lerobot import NaNRowsError, read_dataset
    from planner.lerobot.dataset import MAX_TIMESTAMP

    robot, root = small_dataset
    work = tmp_path_factory.mktemp("nfcase") / "ds"
    shutil.copytree(root, work)
    final = {(row, col if column != "timestamp" else 0): x for row, col, x in edits}
    non_finite, too_big = set(), set()
    offset = 0
    rows = []  # (episode, frame, timestamp) of every row, for the order check
    for path in sorted((work / "data").rglob("*.parquet")):
        t = pq.read_table(path)
        n = t.num_rows
        ep = np.asarray(t.column("episode_index"))
        fr = np.asarray(t.column("frame_index"))
        if column == "timestamp":
            v = np.asarray(t.column("timestamp"), dtype=np.float64).copy()[:, None]
        else:
            a = t.column(column).combine_chunks()
            v = np.asarray(a.flatten()).reshape(n, -1).astype(np.float64)
        for (row, col), x in final.items():
            if offset <= row < offset + n:
                v[row - offset, col] = x
                frame = (int(ep[row - offset]), int(fr[row - offset]))
                if not math.isfinite(x):
                    non_finite.add(frame)
                elif column != "timestamp" or not 0.0 <= x <= MAX_TIMESTAMP:
                    too_big.add(frame)
        if column == "timestamp":
            rows.extend(zip(ep.tolist(), fr.tolist(), v[:, 0].tolist(), strict=True))
            new = pa.array(v[:, 0])
        else:
            new = pa.FixedSizeListArray.from_arrays(pa.array(v.ravel()), v.shape[1])
        pq.write_table(t.set_column(t.schema.get_field_index(column), column, new), path)
        offset += n
    # timestamps in range must still grow from frame to frame in an episode
    rows.sort()
    out_of_order = {
        (e, f)
        for (e0, _, t0), (e, f, t) in zip(rows, rows[1:], strict=False)
        if e == e0 and not t > t0
    }
    if not (non_finite or too_big or out_of_order):
        assert read_dataset(work, robot).n_frames == 36
        return
    with pytest.raises(NaNRowsError) as info:
        read_dataset(work, robot)
    assert_one_line_error(info.value)
    assert info.value.feature == column
    # every bad frame, by (episode, frame); the non-finite ones first
    if non_finite:
        assert set(info.value.frames) == non_finite
        assert "NaN, infinite or missing" in str(info.value)
    elif too_big:
        assert set(info.value.frames) == too_big
        assert "out-of-range" in str(info.value)
    else:
        assert set(info.value.frames) == out_of_order
        assert "out-of-order" in str(info.value)


@fuzz_settings(0.05)
@given(
    st.sampled_from(["shoulder_pan", "elbow_flex", "wrist_roll"]),
    st.one_of(_BAD, st.floats(-1e6, 1e6), st.integers(-(10**30), 10**30)),
    st.booleans(),
)
def test_limits_with_bad_numbers_are_one_line(joint, value, json_file):
    from planner.lerobot import LimitsFileError, parse_limits

    data = {
        "joints": {
            joint: [min(value, -1.0), 90.0] if not isinstance(value, int) else [value, 10**31]
        }
    }
    if json_file:
        text = json.dumps(data)
        try:
            data = parse_json(text)
        except DocumentError as exc:
            assert_one_line_error(exc)
            return
    try:
        limits = parse_limits(data)
    except LimitsFileError as exc:
        assert_one_line_error(exc)
        return
    for lo, hi in limits.joints.values():
        assert math.isfinite(lo) and math.isfinite(hi) and abs(lo) <= 1e6 and abs(hi) <= 1e6


@fuzz_settings(0.05)
@given(
    st.sampled_from(["range_min", "range_max", "homing_offset", "id"]),
    st.one_of(_BAD, st.integers(-(10**40), 10**40)),
)
def test_calibration_with_bad_numbers_is_one_line(field, value):
    from lerobot_data import SO101_CALIBRATION

    from planner.lerobot import Calibration, CalibrationError

    data = json.loads(json.dumps(SO101_CALIBRATION))
    data["elbow_flex"][field] = value
    try:
        cal = Calibration.from_dict(data)
    except CalibrationError as exc:
        assert_one_line_error(exc)
        return
    m = cal["elbow_flex"]
    assert all(
        abs(getattr(m, f)) <= 1_000_000 for f in ("range_min", "range_max", "homing_offset", "id")
    )


# ----------------------------------------------------------------------- paths

_TOKENS = [
    "data",
    "chunk-",
    "/",
    "..",
    ".",
    "~",
    "*",
    "**",
    "?",
    "[0-9]",
    "{chunk_index:03d}",
    "{file_index:03d}",
    "{episode_index:06d}",
    "{episode_chunk}",
    "{",
    "}",
    "{nope}",
    "{chunk_index!r}",
    "{chunk_index.real}",
    "{file_index:zz}",
    "\\",
    ".parquet",
    "file-",
    "../outside",
    "%2e%2e",
]


@pytest.fixture(scope="module")
def planted(tmp_path_factory, small_dataset):
    """A dataset folder and, beside it, another one (``outside``) that must never be read."""
    _, root = small_dataset
    base = tmp_path_factory.mktemp("paths")
    inner = base / "ds"
    shutil.copytree(root, inner)
    shutil.copytree(root, base / "outside")
    return inner


@fuzz_settings(0.1)
@given(st.lists(st.sampled_from(_TOKENS), min_size=1, max_size=8).map("".join))
def test_any_data_path_is_refused_or_stays_inside(planted, template):
    from planner.lerobot import DatasetError, load_dataset_info

    info_file = planted / "meta/info.json"
    info = json.loads(info_file.read_text())
    info["data_path"] = template
    info_file.write_text(json.dumps(info))
    try:
        got = load_dataset_info(planted)
    except DatasetError as exc:
        assert_one_line_error(exc)
        outside = str((planted.parent / "outside").resolve())
        assert outside not in str(exc) or "leads outside" in str(exc)  # nothing there read
        return
    root = planted.resolve()
    for p in got.data_files:
        assert root in p.resolve().parents, (template, p)
