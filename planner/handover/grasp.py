"""The grasp of the held part: where it sits in the helper's gripper.

The helper's tool frame has its z axis along the helper's approach and its x axis along
the jaw line (:meth:`planner.problem.HeldByHelper.T_part_tool`), and the part's pose in the world is ``T_world_part = T_world_helper @ T_helper_tool(q) @
T_tool_part`` with ``T_tool_part = inv(T_part_tool)``. The jaw line has no sign (the two
fingertips close along it), so a grasp has two variants: the stated jaw and its reverse
(the part turned half a turn about the approach axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.errors import InputError

__all__ = ["Grasp", "grasp_variants", "perturbed_grasps"]


@dataclass(frozen=True, eq=False)
class Grasp:
    """One way the part sits in the helper's gripper.

    Attributes:
        T_tool_part: (4, 4) the part frame in the helper's tool frame.
        flipped: True for the variant with the jaw line reversed.
        error_m: how far the part may sit off this grasp [m].
        error_rad: how far it may be turned off it [rad].
    """

    T_tool_part: np.ndarray
    flipped: bool = False
    error_m: float = 0.0
    error_rad: float = 0.0

    def __post_init__(self) -> None:
        T = np.array(self.T_tool_part, dtype=float)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise InputError(f"a grasp must be a finite (4, 4) transform, got shape {T.shape}")
        T.setflags(write=False)
        object.__setattr__(self, "T_tool_part", T)

    @property
    def T_part_tool(self) -> np.ndarray:
        return _inverse(self.T_tool_part)


def _inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def grasp_variants(held, error_mm: float = 0.0, error_deg: float = 0.0) -> tuple[Grasp, Grasp]:
    """The two variants (jaw as given, jaw reversed) of a grasp.

    Args:
        held: the file's :class:`planner.problem.HeldByHelper` (its tool frame in the part
            frame: :meth:`~planner.problem.HeldByHelper.T_part_tool`).
        error_mm, error_deg: the grasp's stated error.
    """
    return tuple(  # type: ignore[return-value]
        Grasp(
            _inverse(held.T_part_tool(sign)), sign < 0, error_mm / 1000.0, math.radians(error_deg)
        )
        for sign in (1.0, -1.0)
    )


def perturbed_grasps(grasp: Grasp, samples: int, seed: int) -> np.ndarray:
    """(samples, 4, 4) seeded draws of ``T_tool_part`` within the grasp's stated error: a
    shift uniform in the ball of radius ``error_m`` and a turn about a uniform random axis
    by an angle uniform in [0, ``error_rad``], both applied in the part frame."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(samples, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    shift = d * (grasp.error_m * rng.uniform(size=(samples, 1)) ** (1.0 / 3.0))
    k = rng.normal(size=(samples, 3))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    ang = grasp.error_rad * rng.uniform(size=samples)
    out = np.empty((samples, 4, 4))
    for i in range(samples):
        D = np.eye(4)
        D[:3, :3] = _axis_angle(k[i], float(ang[i]))
        D[:3, 3] = shift[i]
        out[i] = grasp.T_tool_part @ D
    return out


def _axis_angle(k: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)
