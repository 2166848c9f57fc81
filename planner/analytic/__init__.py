"""The closed-form structure of the pan + planar three-link + roll arm.

- :mod:`~planner.analytic.planar`: :class:`PlanarArm` (the decomposition's constants,
  cached per robot by :func:`planar_arm`), the lateral (pan/roll) equations and the
  closed-form exact-position IK (:func:`analytic_ik`, :func:`analytic_ik_many`).
- :mod:`~planner.analytic.kernels`: the same maths compiled (numba), one scalar at a time.
"""

from planner._lazy import lazy_exports

__all__ = [
    "PlanarArm",
    "analytic_ik",
    "analytic_ik_many",
    "pan_intervals",
    "planar_arm",
    "roll_roots",
    "rot_z",
    "solve_planar",
    "wrap_into",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.analytic.planar": (
            "PlanarArm",
            "analytic_ik",
            "analytic_ik_many",
            "pan_intervals",
            "planar_arm",
            "roll_roots",
            "rot_z",
            "solve_planar",
            "wrap_into",
        ),
    },
)
