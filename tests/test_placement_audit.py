"""Placements that audits of random problems found below a dense grid search.

The audits (260 fixture and LeKiwi base problems, then 150 new ones: random targets,
approaches, footprints, keep-outs and regions) scored a grid over the pose (10-15 mm, 3-4
deg, then refined about its best poses) with the solver's own exact merit. On these files
the solver ended below the grid's best pose, or called the problem infeasible where that
pose is clear: a piece of an L-shaped region whose basin ranked third left out of the
seeds, an SCP stopped by its iteration cap or by a program below its start, no re-choice
of a target's option at the final pose, a promising start dropped, a narrow window of
yaws where a large footprint clears the keep-outs that no clear swept pose was in, a yaw
that turned the long way round, and a LeKiwi yaw whose scan program judged a top-down
target out of reach from a tangent drawn elsewhere. Each pose below is the grid's; its
merit is computed here with the merit function, and the solver must reach it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.placement import build_base_model, build_fixture_model, place_base, place_fixture
from planner.placement.base import base_merit
from planner.placement.fixture import fixture_merit
from planner.problem import load_problem, robot_for
from planner.settings import PlacementStatus

DATA = Path(__file__).parent / "data" / "placement_audit"

# file: the grid's pose (x [m], y [m], yaw [rad]) of the thing placed
GRID_POSES = {
    "bs_47028": (0.7978235694518819, 0.12545894865408327, 2.0740874880160725),
    "bs_5031": (0.7822838571018791, 0.14223265631412102, 3.9269703268135583),
    "bs_6010": (0.5939667995420795, 0.1707840714440283, -1.1628187473025853),
    "bs_6015": (1.618583532743811, 0.3070528631438262, -2.768356439368523),
    "bs_6022": (1.5392840716592067, 0.4514449523406573, -2.7243195339054536),
    "bs_6042": (0.35473729942904275, 0.1848076004679879, 0.9943209087223752),
    "bs_6044": (0.7879145095983162, -0.37542756646078235, 1.0979148007706405),
    "fx_1020": (0.3681987992468635, 0.23699998064042957, -2.4879505891475295),
    "fx_1024": (0.30239999999615724, -0.18499999993989724, -4.860453227205552),
    "fx_1025": (0.2896973387208092, 0.11391996272984221, 1.0978121220825292),
    "fx_1076": (0.28349172199820827, 0.06758385099788267, 1.6371170552667316),
    "fx_2030": (0.2574709659956175, -0.2960965956618523, -0.528999889500001),
    "fx_2051": (0.38699971001378786, -0.266999999995692, -2.245226473344947),
}


def _merit(kind, model, pose, kappa) -> tuple[float, float]:
    """(merit, violation) of a pose by the exact merit, the best option of every target."""
    xy, yaw = np.array([pose[:2]], dtype=float), float(pose[2])
    if kind == "fx":
        ev = fixture_merit(model, None, xy, yaw, kappa)
    else:
        ev = base_merit(model, None, xy, yaw)
    return float(ev["merit"][0]), float(ev["violation"][0])


@pytest.mark.parametrize("name", sorted(GRID_POSES))
def test_the_solver_reaches_the_grid_pose(name):
    kind = name[:2]
    problem = load_problem(DATA / f"{name}.toml")
    robot = robot_for(problem)
    if kind == "fx":
        model = build_fixture_model(problem, robot=robot)
        r = place_fixture(problem, model=model, verify=False)
        kappa = 1.0 if r.status == PlacementStatus.OPTIMAL else 0.0
    else:
        model = build_base_model(problem, robot)
        r = place_base(problem, model=model, verify=False)
        kappa = 0.0
    grid, violation = _merit(kind, model, GRID_POSES[name], kappa)
    assert violation <= 1e-6  # the grid's pose is clear
    assert r.status != PlacementStatus.INFEASIBLE
    mine, _ = _merit(kind, model, r.pose, kappa)
    assert mine >= grid - 1e-6


def test_a_base_yaw_is_the_short_turn():
    """The pose of bs_5031 is the grid's with the yaw a turn less: 176.5 deg from where the
    base stands, where the SCP had stepped past 180 and counted 183.5."""
    problem = load_problem(DATA / "bs_5031.toml")
    robot = robot_for(problem)
    model = build_base_model(problem, robot)
    r = place_base(problem, model=model, verify=False)
    turn = r.pose[2] - model.current[2]
    assert abs(turn) <= math.pi + 1e-12
    assert abs(math.remainder(r.pose[2] - GRID_POSES["bs_5031"][2], 2 * math.pi)) < math.radians(1)
