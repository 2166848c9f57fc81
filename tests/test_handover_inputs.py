"""Hand-over inputs and figures at their edges: a helper start that looks like radians, and
re-aims out of reach in the grasp-error draws."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from placement_helpers import problem_from, toml_data

from planner.model import UnitsWarning
from planner.problem.held import helper_start


def test_helper_start_that_looks_like_radians_is_said():
    data = toml_data("handover_usb_side_socket.toml")
    data["helper_arm"]["start_deg"] = {"shoulder_pan": 1.5, "elbow_flex": -1.0}
    problem = problem_from(data)
    from planner.problem.held import helper_robot

    with pytest.warns(UnitsWarning, match="start_deg.*look like radians"):
        q = helper_start(problem, helper_robot(problem))
    assert q[0] == pytest.approx(np.radians(1.5))  # still read as degrees, as documented
    data["helper_arm"]["start_deg"] = {"shoulder_pan": 20.0, "elbow_flex": -10.0}
    problem = problem_from(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitsWarning)
        helper_start(problem, helper_robot(problem))
