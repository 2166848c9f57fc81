"""A second arm holds the part: hand-over planning for two five-joint arms.

The helper's five joints put the held part in a five-parameter family of poses
(``T_world_part = T_world_helper T_helper_tool(q_h) T_tool_part``). The optimiser chooses
the hold so that every target on the part becomes exact for the working arm, with the
largest joint margins and distance between the arms, and measures how the grasp error
spreads.

- :mod:`~planner.handover.setup`: :func:`handover_setup`, both arms and the part's targets.
- :mod:`~planner.handover.grasp`: :class:`Grasp`, the part in the helper's gripper.
- :mod:`~planner.handover.spheres`: the arms' collision spheres for the NLP.
- :mod:`~planner.handover.nlp`: :func:`build_handover_nlp`, the CasADi NLP (IPOPT).
- :mod:`~planner.handover.seeds`: :func:`handover_seeds`, starts from the arms' structure.
- :mod:`~planner.handover.cell`: :func:`build_cell`, both arms in one MuJoCo model.
- :mod:`~planner.handover.robustness`: :func:`grasp_robustness`.
- :mod:`~planner.handover.brackets`: :func:`bracketed_figures`, the Monte Carlo run's
  success rate and percentiles with only the draws that decide them solved exactly.
- :mod:`~planner.handover.reach`: :func:`reach_gap`, how far out of reach the targets
  stay when no hold brings them in.
- :mod:`~planner.handover.solve`: :func:`plan_handover`, all of it.
- :mod:`~planner.handover.dense`: :func:`dense_search`, the grid over the helper's joints
  the NLP is measured against.
"""

from planner.handover.brackets import BracketedFigures, bracketed_figures
from planner.handover.cell import HandoverCell, build_cell
from planner.handover.dense import DenseResult, dense_search, hold_objective
from planner.handover.grasp import Grasp, grasp_variants, perturbed_grasps
from planner.handover.nlp import (
    CLEARANCE_SCALE_M,
    W_CLEARANCE,
    HandoverNLP,
    build_handover_nlp,
    margin_objective,
)
from planner.handover.reach import (
    REACH_IPOPT_OPTIONS,
    ReachGap,
    ReachNLP,
    build_reach_nlp,
    reach_gap,
)
from planner.handover.result import HANDOVER_STATUSES, HandoverPlan, HandoverTarget, Residual
from planner.handover.robustness import GraspRobustness, grasp_robustness
from planner.handover.seeds import (
    Seed,
    SeedScan,
    WorkingReach,
    handover_seeds,
    map_holds,
    working_reach,
)
from planner.handover.setup import (
    MAX_HANDOVER_TARGETS,
    MAX_HELD_OBSTACLES,
    HandoverSetup,
    handover_setup,
    rpy_deg_of,
)
from planner.handover.solve import (
    ARM_CLEARANCE_M,
    DEFAULT_STARTS,
    hold_slots,
    plan_handover,
    rank_seeds,
    solve_nlp,
)
from planner.handover.spheres import ArmSpheres, arm_spheres, sphere_centres

__all__ = [
    "ARM_CLEARANCE_M",
    "CLEARANCE_SCALE_M",
    "DEFAULT_STARTS",
    "HANDOVER_STATUSES",
    "MAX_HANDOVER_TARGETS",
    "MAX_HELD_OBSTACLES",
    "REACH_IPOPT_OPTIONS",
    "W_CLEARANCE",
    "ArmSpheres",
    "BracketedFigures",
    "DenseResult",
    "Grasp",
    "GraspRobustness",
    "HandoverCell",
    "HandoverNLP",
    "HandoverPlan",
    "HandoverSetup",
    "HandoverTarget",
    "ReachGap",
    "ReachNLP",
    "Residual",
    "Seed",
    "SeedScan",
    "WorkingReach",
    "arm_spheres",
    "bracketed_figures",
    "build_cell",
    "build_handover_nlp",
    "build_reach_nlp",
    "dense_search",
    "grasp_robustness",
    "grasp_variants",
    "handover_seeds",
    "handover_setup",
    "hold_objective",
    "hold_slots",
    "map_holds",
    "margin_objective",
    "perturbed_grasps",
    "plan_handover",
    "rank_seeds",
    "reach_gap",
    "rpy_deg_of",
    "solve_nlp",
    "sphere_centres",
    "working_reach",
]
