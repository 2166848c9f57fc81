"""Keep-outs: the packed, indexed clearances of planner.placement.keepouts against the
scalar ones of planner.placement.convex, placement among many keep-outs (property tests
over their number and size), the memory of 500 keep-outs (measured in a child process),
and the size bounds of every placement input (one-line errors).

Tolerances: packed and scalar clearances agree to 1e-7 m (their sums are in another
order; a hull's short edges make its normals' rounding that large); a feasible pose's footprint
overlaps no keep-out (exact polygon test, independent of the planner) and its targets are
within tolerance by exact IK; the memory bound is 1 GiB of peak resident memory for
``planner place`` / ``check`` / ``base`` on a 500-keep-out file (the time bound is in
benchmarks/placement.py, not here).
"""

from __future__ import annotations

import copy
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fuzzing import toml_dumps
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from placement_helpers import (
    exact_residuals,
    polygons_overlap,
    problem_from,
    toml_data,
)
from scipy.spatial import ConvexHull

from planner.cli import main
from planner.placement import STATUSES, place_base, place_fixture
from planner.placement.convex import convex_separation, polygon_clearance, signed_distance
from planner.placement.keepouts import KeepOuts
from planner.placement.outer import MAX_PLACED_TARGETS
from planner.problem import resolve_targets, robot_for
from planner.problem.schema import MAX_KEEP_OUT_VERTICES, MAX_KEEP_OUTS, MAX_PLACEMENT_VERTICES

ROOT = Path(__file__).resolve().parents[1]
CLUTTER = ROOT / "benchmarks" / "problems"
SIDE = "fix_placement_usb_side_socket.toml"
VALVE = "fix_lekiwi_valve.toml"
_AGREE = 1e-7
"""[m] Packed against scalar clearances (found apart by up to 2.2e-8 m at a clearance of
0.9 m: the packed sums are in another order; a tenth of a micrometre is far below any
tolerance the planner is asked for)."""
FEW = settings(
    max_examples=8,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


# --------------------------------------------------------- packed against scalar


@st.composite
def convex_polygons(draw, n_min=3, n_max=9, span=0.3):
    """A convex polygon (counter-clockwise): the hull of random points about a centre."""
    c = np.array([draw(st.floats(-1, 1)), draw(st.floats(-1, 1))])
    r = draw(st.floats(0.005, span))
    n = draw(st.integers(n_min, n_max))
    angles = np.sort(
        np.array([draw(st.floats(0, 2 * math.pi, exclude_max=True)) for _ in range(n)])
    )
    pts = c + r * np.column_stack([np.cos(angles), np.sin(angles)])
    try:
        hull = ConvexHull(pts)
    except Exception:  # noqa: BLE001  (degenerate draws: a square instead)
        return c + r * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) / 2
    V = pts[hull.vertices]
    return V if len(V) >= 3 else c + r * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) / 2


@given(
    pieces=st.lists(convex_polygons(), min_size=1, max_size=12),
    foot=convex_polygons(n_min=3, n_max=6, span=0.1),
    poses=st.lists(
        st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-math.pi, math.pi)),
        min_size=1,
        max_size=4,
    ),
    reach=st.floats(0.0, 0.5),
)
@settings(max_examples=300, derandomize=True, database=None, deadline=None)
def test_packed_clearances_are_the_scalar_ones(pieces, foot, poses, reach):
    """Separating-axis gaps, clearances and point distances of the packed pieces equal
    the scalar functions' (1e-7 m), for polygon and point footprints; near() returns
    every piece whose bounding circle comes within reach (brute force)."""
    keep = KeepOuts(list(range(len(pieces))), pieces)
    every = np.arange(len(pieces))
    foot = foot - foot.mean(axis=0)
    o = np.array([p[:2] for p in poses])
    th = np.array([p[2] for p in poses])
    gaps = keep.polygon_gaps([foot], o, th, every)
    points = keep.polygon_gaps([np.zeros((1, 2))], o, th, every)
    dist = keep.point_distances(o, every)
    for n in range(len(o)):
        c, s = math.cos(th[n]), math.sin(th[n])
        Fw = foot @ np.array([[c, -s], [s, c]]).T + o[n]
        clr = keep.polygon_clearance([foot], o[n], th[n], every)
        for i, K in enumerate(pieces):
            assert abs(gaps[n, i] - convex_separation(Fw, K)[0]) < _AGREE
            assert abs(clr[i] - polygon_clearance(Fw, K)) < _AGREE
            assert abs(dist[n, i] - signed_distance(o[n], K)) < _AGREE
            A = keep.planes(i)[0]
            b = keep.planes(i)[1]
            assert abs(points[n, i] - float(np.max(A @ o[n] - b))) < _AGREE
        near = set(keep.near(o[n : n + 1], reach).tolist())
        want = {
            i
            for i in range(len(pieces))
            if np.linalg.norm(keep.centre[i] - o[n]) - keep.radius[i] <= reach + 1e-12
        }
        assert want <= near


def test_near_is_the_same_with_the_tree_and_without(monkeypatch):
    """near() gives the same pieces from its k-d tree (many pieces) as from testing every
    piece's bounding circle (up to 4096 pieces), for one point and for several."""
    rng = np.random.default_rng(3)
    corners = rng.uniform(-1, 1, (600, 2))
    sides = rng.uniform(0.005, 0.05, 600)
    squares = [
        c + s * np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
        for c, s in zip(corners, sides, strict=True)
    ]
    queries = [(rng.uniform(-1, 1, (k, 2)), r) for k in (1, 1, 2, 8) for r in (0.0, 0.05, 0.3)]
    direct = [KeepOuts(range(600), squares).near(p, r) for p, r in queries]
    monkeypatch.setattr("planner.placement.keepouts._BRUTE_MAX", 0)
    tree = [KeepOuts(range(600), squares).near(p, r) for p, r in queries]
    for a, b in zip(direct, tree, strict=True):
        assert np.array_equal(a, b)
    assert sum(len(a) for a in direct) > 0


# --------------------------------------------------------- placement among keep-outs


def _squares(rng, n, box, size_mm, clear):
    """n squares of side size_mm [mm] with corners in box (x0, x1, y0, y1), none within
    the circles ``clear`` (x, y, r) [m]."""
    out = []
    while len(out) < n:
        s = size_mm / 1000.0
        x, y = rng.uniform(box[0], box[1] - s), rng.uniform(box[2], box[3] - s)
        if all(math.hypot(x + s / 2 - cx, y + s / 2 - cy) > r + s for cx, cy, r in clear):
            out.append([[x, y], [x + s, y], [x + s, y + s], [x, y + s]])
    return out


def _footprint_at(problem, pose):
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return [
        (x + c * fx - s * fy, y + s * fx + c * fy) for fx, fy in problem.workpieces["hub"].footprint
    ]


@pytest.fixture(scope="module")
def so101():
    return robot_for(problem_from(toml_data(SIDE)))


@given(
    n=st.integers(0, 300),
    size_mm=st.floats(2.0, 40.0),
    seed=st.integers(0, 2**16),
)
@FEW
def test_fixture_placement_among_random_keep_outs(so101, n, size_mm, seed):
    """Any number (0-300) of keep-outs of any size (2-40 mm) over the region: the answer
    has a status of the vocabulary; a feasible pose's footprint overlaps none of them and
    its target is within tolerance by exact IK (recomputed here), or it says why not."""
    data = toml_data(SIDE)
    pl = data["workpieces"]["hub"]["placement"]
    rng = np.random.default_rng(seed)
    pl["keep_outs"] = pl["keep_outs"] + _squares(
        rng, n, (0.15, 0.45, -0.25, 0.25), size_mm, [(0.3191, -0.0348, 0.075)]
    )
    problem = problem_from(data)
    r = place_fixture(problem, robot=so101)
    assert r.status in STATUSES
    if not r.feasible:
        assert r.reason
        return
    foot = _footprint_at(problem, r.pose)
    for K in problem.workpieces["hub"].placement.keep_outs:
        assert not polygons_overlap(foot, K)
    if r.status in ("optimal", "not_robust"):
        moved = resolve_targets(problem, so101, workpiece_poses={"hub": r.pose})
        for (a_deg, p_mm), t in zip(exact_residuals(so101, moved), moved, strict=True):
            assert a_deg <= t.tolerance_deg and p_mm <= t.tolerance_mm


@given(
    n=st.integers(0, 300),
    size_mm=st.floats(2.0, 60.0),
    seed=st.integers(0, 2**16),
)
@FEW
def test_base_placement_among_random_keep_outs(n, size_mm, seed):
    """The same for the LeKiwi base on a floor strewn with keep-outs: a feasible base
    pose keeps the footprint disc clear of every one (centre distance >= radius)."""
    from placement_helpers import point_polygon_distance

    data = toml_data(VALVE)
    mb = data["scene"]["mobile_base"]
    rng = np.random.default_rng(seed)
    mb["keep_outs"] = mb["keep_outs"] + _squares(
        rng, n, (-0.5, 2.0, -1.0, 1.2), size_mm, [(0.383, 0.28, 0.25)]
    )
    problem = problem_from(data)
    r = place_base(problem, robot_for(problem), samples=200)
    assert r.status in STATUSES
    if not r.feasible:
        assert r.reason
        return
    for K in problem.scene.mobile_base.keep_outs:
        assert point_polygon_distance(r.pose[:2], K) >= r.footprint_radius_m - 1e-6


def test_keep_outs_that_cannot_touch_the_footprint_change_nothing(so101):
    """200 keep-outs a metre beyond the region (dropped when the model is built) leave
    the answer exactly as without them."""
    data = toml_data(SIDE)
    r0 = place_fixture(problem_from(data), robot=so101)
    pl = data["workpieces"]["hub"]["placement"]
    rng = np.random.default_rng(5)
    pl["keep_outs"] = pl["keep_outs"] + _squares(rng, 200, (1.5, 2.5, -1.0, 1.0), 10.0, [])
    r = place_fixture(problem_from(data), robot=so101)
    assert r.pose == r0.pose and r.objective == r0.objective
    assert r.margins["keep_out_m"] == r0.margins["keep_out_m"]


# ------------------------------------------------------------------ 500 keep-outs


_MEASURE = """
import resource, sys
from planner.cli import main
rc = main(sys.argv[1:])
print("MAXRSS_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)
sys.exit(rc)
"""


@pytest.mark.parametrize(
    "argv",
    [
        ["place", "fixture_clutter_500.toml"],
        ["check", "fixture_clutter_500.toml"],
        ["base", "base_clutter_500.toml"],
    ],
    ids=["place", "check", "base"],
)
def test_500_keep_outs_stay_under_a_gigabyte(argv):
    """planner place / check / base on a file with 500 keep-outs (benchmarks/problems)
    end normally, with a peak resident memory (getrusage in the child) under 1 GiB (it
    asked for 13.6 GB when every program carried every keep-out)."""
    # through sh, which forks the measured process: a process forked from this one would
    # inherit this one's peak (Linux keeps ru_maxrss across fork and exec)
    cmd = ["sh", "-c", '"$@"; exit $?', "sh", sys.executable, "-c", _MEASURE, argv[0]]
    cmd += [str(CLUTTER / argv[1]), "--json"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)
    if argv[0] == "base" and proc.returncode == 2:
        # the drive there among 500 keep-outs is past the drive planner's documented
        # bound (corner points of the visibility graph): one line, within the memory bound
        lines = [ln for ln in proc.stderr.splitlines() if not ln.startswith("MAXRSS_KB")]
        assert len(lines) == 1 and "corner points for the drive planner" in lines[0], lines
    else:
        assert proc.returncode == 0, proc.stderr
    kb = int(re.search(r"MAXRSS_KB (\d+)", proc.stderr).group(1))
    assert kb < 1024 * 1024, f"{kb / 1024:.0f} MiB"


# -------------------------------------------------------------------- size bounds


def _square(x, y, s=0.005):
    return [[x, y], [x + s, y], [x + s, y + s], [x, y + s]]


def _ngon(n, cx, cy, r):
    return [
        [cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n)]
        for k in range(n)
    ]


def _too_many_keep_outs(data):
    data["workpieces"]["hub"]["placement"]["keep_outs"] = [
        _square(0.0 + 0.01 * (i % 60), -0.45 + 0.01 * (i // 60)) for i in range(MAX_KEEP_OUTS + 1)
    ]


def _too_many_vertices(data):
    data["workpieces"]["hub"]["placement"]["keep_outs"] = [
        _ngon(MAX_PLACEMENT_VERTICES + 1, 0.05, 0.3, 0.04)
    ]


def _too_many_in_all(data):
    per = MAX_PLACEMENT_VERTICES
    count = MAX_KEEP_OUT_VERTICES // per + 1
    data["workpieces"]["hub"]["placement"]["keep_outs"] = [
        _ngon(per, 0.02 + 0.045 * (i % 12), 0.30 + 0.045 * (i // 12), 0.02) for i in range(count)
    ]


def _big_region(data):
    data["workpieces"]["hub"]["placement"]["region"] = _ngon(
        MAX_PLACEMENT_VERTICES + 1, 0.3, 0.0, 0.3
    )


def _big_footprint(data):
    data["workpieces"]["hub"]["footprint"] = _ngon(MAX_PLACEMENT_VERTICES + 1, 0.0, 0.0, 0.04)


def _too_many_targets(data):
    t = data["targets"][0]
    data["targets"] = [dict(copy.deepcopy(t), name=f"t{i}") for i in range(MAX_PLACED_TARGETS + 1)]


def _base_keep_outs(data):
    data["scene"]["mobile_base"]["keep_outs"] = [
        _square(-0.5 + 0.02 * (i % 100), -1.0 + 0.02 * (i // 100)) for i in range(MAX_KEEP_OUTS + 1)
    ]


BOUNDS = [
    # (edit, file, command, the error's text)
    (
        _too_many_keep_outs,
        SIDE,
        "place",
        f"has {MAX_KEEP_OUTS + 1} keep-outs; a placement takes at most {MAX_KEEP_OUTS}",
    ),
    (
        _too_many_keep_outs,
        SIDE,
        "check",
        f"has {MAX_KEEP_OUTS + 1} keep-outs; a placement takes at most {MAX_KEEP_OUTS}",
    ),
    (
        _too_many_vertices,
        SIDE,
        "place",
        f"keep_outs[0]: has {MAX_PLACEMENT_VERTICES + 1} vertices; a placement takes at most {MAX_PLACEMENT_VERTICES}",
    ),
    (
        _too_many_in_all,
        SIDE,
        "place",
        f"vertices in all; a placement takes at most {MAX_KEEP_OUT_VERTICES}",
    ),
    (_big_region, SIDE, "place", f"region: has {MAX_PLACEMENT_VERTICES + 1} vertices"),
    (_big_footprint, SIDE, "place", f"footprint: has {MAX_PLACEMENT_VERTICES + 1} vertices"),
    (
        _too_many_targets,
        SIDE,
        "place",
        f"{MAX_PLACED_TARGETS + 1} targets to place; a placement takes at most {MAX_PLACED_TARGETS}",
    ),
    (_base_keep_outs, VALVE, "base", f"mobile_base.keep_outs: has {MAX_KEEP_OUTS + 1} keep-outs"),
]


@pytest.mark.parametrize(
    "edit, name, command, text", BOUNDS, ids=lambda v: getattr(v, "__name__", None)
)
def test_every_placement_input_has_a_size_bound(tmp_path, capsys, edit, name, command, text):
    """Past each bound: exit 2 and one line on stderr that says which input and the
    bound."""
    data = toml_data(name)
    edit(data)
    path = tmp_path / name
    path.write_text(toml_dumps(data))
    assert main([command, str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"planner {command}: error: "), err
    assert text in err, err
