"""The tool's track over many recorded frames: batched FK split across CPU cores.

:func:`planner.kinematics.fk_position_axis` is vectorised numpy; its work on separate
blocks of frames is independent and numpy releases the GIL inside it, so a thread pool
over small blocks uses every core without copying the joint angles.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from planner.model import Robot

__all__ = ["tool_track", "default_workers"]

# Frames per task. Small blocks keep the working set in cache and keep each BLAS product
# inside the FK below OpenBLAS's threading threshold (m * n * k <= 262144; the FK's
# largest product is (4, 3) @ (3, 3n), 36 n): above it OpenBLAS starts its own threads
# in every product, which on top of this pool oversubscribes the cores (measured: 5-10x
# slower on a loaded 2-core machine).
_BLOCK = 4096


def default_workers() -> int:
    """The CPU cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def tool_track(
    robot: Robot, q: np.ndarray, *, workers: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Tool-point positions and approach axes for every frame.

    Args:
        robot: the arm.
        q: (N, 5) joint angles [rad].
        workers: threads to use (default: every core this process may use).

    Returns:
        ``(positions (N, 3) [m], axes (N, 3))`` in the robot's base frame; the axis is the
        tool frame's z (the approach axis).
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 5:
        raise ValueError(f"joint angles must have shape (N, 5), got {q.shape}")
    n = q.shape[0]
    workers = default_workers() if workers is None else max(1, int(workers))
    if n <= _BLOCK:
        return robot.fk_position_axis(q)
    positions = np.empty((n, 3))
    axes = np.empty((n, 3))

    def work(start: int) -> None:
        sl = slice(start, min(start + _BLOCK, n))
        positions[sl], axes[sl] = robot.fk_position_axis(q[sl])

    starts = range(0, n, _BLOCK)
    if workers == 1:
        for start in starts:
            work(start)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for _ in pool.map(work, starts):
                pass
    return positions, axes
