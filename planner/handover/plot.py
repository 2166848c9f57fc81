"""A picture of a hand-over: both arms, the held part and its targets, from above and
from the side (matplotlib, Agg)."""

from __future__ import annotations

import numpy as np

from planner.handover.result import HandoverPlan
from planner.handover.setup import HandoverSetup
from planner.io.plots import pyplot, save_figure

__all__ = ["plot_handover"]


def _chain_points(robot, q, T_world_base) -> np.ndarray:
    F = robot.joint_frames(np.asarray(q, dtype=float))
    P = np.vstack([[0.0, 0.0, 0.0], F[:, :3, 3]])
    return P @ T_world_base[:3, :3].T + T_world_base[:3, 3]


def plot_handover(
    path, setup: HandoverSetup, plan: HandoverPlan, force: bool | None = None
) -> None:
    """Write the picture of ``plan`` to ``path`` (.png, .svg or .pdf)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    views = ((0, 1, "top view", "x [m]", "y [m]"), (0, 2, "side view", "x [m]", "z [m]"))
    I = np.asarray(setup.working.T_world_base)
    for ax, (i, j, title, xl, yl) in zip(axes, views, strict=True):
        ax.axhline(setup.table_height if j == 2 else np.nan, color="0.6", lw=1)
        q_h = plan.q_helper if plan.q_helper is not None else plan.q_helper_start
        H = _chain_points(setup.helper, q_h, setup.T_world_helper)
        ax.plot(
            H[:, i], H[:, j], "-o", color="tab:orange", ms=3, label=f"helper ({setup.helper_side})"
        )
        for t in plan.targets:
            if t.q is None:
                continue
            W = _chain_points(setup.working, t.q, I)
            ax.plot(
                W[:, i],
                W[:, j],
                "-o",
                color="tab:blue",
                ms=3,
                label=f"working arm ({setup.working_side})",
            )
            break
        if plan.T_world_part is not None:
            T = plan.T_world_part
            C = setup.part_corners
            if len(C):
                Pc = C @ T[:3, :3].T + T[:3, 3]
                ax.scatter(Pc[:, i], Pc[:, j], s=6, color="tab:green", label="part corners")
            Pt = setup.part_points @ T[:3, :3].T + T[:3, 3]
            ax.scatter(Pt[:, i], Pt[:, j], marker="x", color="tab:red", label="targets")
        ax.set_title(title)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(f"hand-over of {plan.workpiece}: {plan.status}")
    save_figure(fig, path, force)
    plt.close(fig)
