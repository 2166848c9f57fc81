"""Pictures (matplotlib, Agg: no display or GPU needed), written safely."""

from __future__ import annotations

import io
import os

from planner.io.files import atomic_write, check_output_file, replace_outputs

__all__ = [
    "FIGURE_SUFFIXES",
    "plot_desk_map",
    "plot_map",
    "plot_sweep",
    "pyplot",
    "save_figure",
    "save_npz",
]

FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
"""The picture formats :func:`save_figure` writes (matplotlib's, by the file's suffix)."""


def save_figure(fig, path: str | os.PathLike, force: bool | None = None) -> None:
    """Render to memory, then publish through a temporary file
    (:func:`planner.io.files.atomic_write`): an interrupted run leaves the old file or the new
    one, an existing file is replaced only with ``force`` (None:
    :func:`planner.io.files.replace_outputs`), and the file gets the usual permissions."""
    force = replace_outputs(force)
    p = check_output_file(path, FIGURE_SUFFIXES, "plot", force)
    buf = io.BytesIO()
    fig.savefig(buf, format=p.suffix.lstrip(".").lower(), dpi=120, bbox_inches="tight")
    atomic_write(p, buf.getvalue(), force, "plot")


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_sweep(path, robot_name: str, target, rows: list[dict]) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    off = [r["offset_deg"] for r in rows]
    ax.plot(
        off,
        [r["approach_error_deg"] for r in rows],
        "o-",
        label="weighted optimum (approach error)",
    )
    lb = [r["lower_bound_deg"] for r in rows]
    if all(v is not None for v in lb):
        ax.plot(off, lb, "s--", label="exact position: certified bound")
    ax.axhline(10.0, color="tab:red", lw=1, ls=":", label="10 deg (marginal limit)")
    ax.plot(off, off, color="0.6", lw=0.8, label="error = offset")
    ax.set_xlabel("requested azimuth offset from radial [deg]")
    ax.set_ylabel("approach error [deg]")
    ax.set_title(f"{robot_name}: horizontal approach at ({', '.join(f'{t:g}' for t in target)}) m")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, path)
    plt.close(fig)


def save_npz(path, arrays: dict, force: bool | None = None) -> None:
    """np.savez into memory, then published like :func:`save_figure`."""
    import numpy as np

    force = replace_outputs(force)
    p = check_output_file(path, (".npz",), "arrays", force)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(p, buf.getvalue(), force, "arrays")


def plot_map(path, robot_name: str, m) -> None:
    """Heat map of an arm-plane map (:class:`planner.maps.ReachMap`) with contours at 2 and
    10 deg and the exact-position reach boundary."""
    import numpy as np

    plt = pyplot()
    e = np.array(m.error_deg, dtype=float)
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    # the cells are centred on their grid points: the image spans half a step beyond them
    hr = 0.5 * (m.radius_m[1] - m.radius_m[0]) if len(m.radius_m) > 1 else 0.005
    hz = 0.5 * (m.height_m[1] - m.height_m[0]) if len(m.height_m) > 1 else 0.005
    extent = [m.radius_m[0] - hr, m.radius_m[-1] + hr, m.height_m[0] - hz, m.height_m[-1] + hz]
    shown = np.clip(e, 0, 45)
    cmap = plt.get_cmap("viridis_r").with_extremes(bad="0.8")
    im = ax.imshow(
        shown,
        origin="lower",
        extent=extent,
        aspect="equal",
        cmap=cmap,
        vmin=0,
        vmax=45,
        interpolation="nearest",
    )
    cb = fig.colorbar(im, ax=ax, shrink=0.85)
    cb.set_label("approach error [deg] (clipped at 45)")
    R, Z = np.meshgrid(m.radius_m, m.height_m)
    reach = np.asarray(m.reachable, bool)
    fin = np.isfinite(e)
    if reach.any() and (~reach).any():
        ax.contour(R, Z, reach.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    if fin.sum() > 4:
        filled = np.where(fin, e, 1e3)
        cs = ax.contour(
            R, Z, filled, levels=[2.0, 10.0], colors=["white", "tab:red"], linewidths=1.4
        )
        ax.clabel(cs, fmt={2.0: "2 deg", 10.0: "10 deg"}, fontsize=8)
    ax.plot([], [], "k-", label="reach boundary (tool point exactly on the cell)")
    if m.mode == "exact":
        ax.fill([], [], facecolor="0.8", edgecolor="k", lw=0.6, label="out of reach")
    ax.plot([], [], "-", color="white", label="2 deg")
    ax.plot([], [], "-", color="tab:red", label="10 deg")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8, facecolor="0.75")
    ax.set_xlabel("radius from the pan axis [m]")
    ax.set_ylabel("height, base frame [m]")
    what = (
        "exact position, pan free (planner ik --exact-position)"
        if m.mode == "exact"
        else "1000:1 weighted optimum (planner ik)"
    )
    ax.set_title(f"{robot_name}: approach {m.approach}\n{what}", fontsize=10)
    save_figure(fig, path)
    plt.close(fig)


def plot_desk_map(path, robot_name: str, m, tolerance_deg: float) -> None:
    """Top-down heat map of a desk map (:class:`planner.maps.DeskMap`): the approach error
    per cell, a contour at ``tolerance_deg``, the cells out of reach marked, the arm base
    and the pan axis drawn."""
    import numpy as np
    from matplotlib.patches import Patch

    plt = pyplot()
    e = np.array(m.error_deg, dtype=float)
    reach = np.asarray(m.reachable, bool)
    fig, ax = plt.subplots(figsize=(7.0, 6.2))
    hx = 0.5 * (m.x_m[1] - m.x_m[0]) if len(m.x_m) > 1 else 0.005
    hy = 0.5 * (m.y_m[1] - m.y_m[0]) if len(m.y_m) > 1 else 0.005
    extent = [m.x_m[0] - hx, m.x_m[-1] + hx, m.y_m[0] - hy, m.y_m[-1] + hy]
    cmap = plt.get_cmap("viridis_r").with_extremes(bad="0.85")
    im = ax.imshow(
        np.clip(e, 0, 45),
        origin="lower",
        extent=extent,
        aspect="equal",
        cmap=cmap,
        vmin=0,
        vmax=45,
        interpolation="nearest",
    )
    cb = fig.colorbar(im, ax=ax, shrink=0.85)
    cb.set_label("approach error [deg] (clipped at 45)")
    handles = []
    if (~reach).any():
        # out of reach: grey in exact mode (no value), hatched over the weighted values
        mask = np.where(reach, np.nan, 1.0)
        ax.contourf(
            m.x_m,
            m.y_m,
            mask,
            levels=[0.5, 1.5],
            colors="none",
            hatches=["////"],
        )
        handles.append(
            Patch(
                facecolor="0.85" if m.mode == "exact" else "none",
                hatch="////",
                edgecolor="0.3",
                label="out of reach (no configuration puts the tool point there)",
            )
        )
    X, Y = np.meshgrid(m.x_m, m.y_m)
    ok = reach & np.isfinite(e)
    if ok.sum() > 3 and len(m.x_m) > 1 and len(m.y_m) > 1:
        filled = np.where(ok, e, 1e3)
        if np.nanmin(filled) < tolerance_deg:
            ax.contour(X, Y, filled, levels=[tolerance_deg], colors="white", linewidths=1.6)
    handles.append(plt.Line2D([], [], color="white", lw=1.6, label=f"{tolerance_deg:g} deg"))
    T = m.T_map_base
    bx, by = T[0, 3], T[1, 3]
    ax.plot(bx, by, "s", color="k", ms=7, mfc="none", mew=1.5)
    ux, uy = T[0, 0], T[1, 0]
    n = float(np.hypot(ux, uy)) or 1.0
    span = 0.08 * max(extent[1] - extent[0], extent[3] - extent[2])
    ax.annotate(
        "",
        xy=(bx + span * ux / n, by + span * uy / n),
        xytext=(bx, by),
        arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.3},
    )
    handles.append(
        plt.Line2D(
            [], [], marker="s", color="k", mfc="none", ls="", label="arm base (arrow: its x)"
        )
    )
    ax.plot(*m.pan_xy, "o", color="tab:red", ms=8, mfc="none", mew=2)
    ax.plot(*m.pan_xy, "+", color="tab:red", ms=8, mew=2)
    handles.append(
        plt.Line2D([], [], marker="o", color="tab:red", mfc="none", ls="", label="pan axis")
    )
    if m.frame != "base":
        ax.plot(0.0, 0.0, "x", color="k", ms=8, mew=1.5)
        handles.append(
            plt.Line2D([], [], marker="x", color="k", ls="", label="mobile base centre (origin)")
        )
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=2,
        fontsize=8,
        facecolor="0.75",
    )
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel(f"x [m], {m.frame} frame")
    ax.set_ylabel(f"y [m], {m.frame} frame")
    a = ", ".join(f"{v:+.2f}" for v in m.axis)
    what = (
        "exact position (planner ik --exact-position)"
        if m.mode == "exact"
        else ("1000:1 weighted optimum (planner ik)")
    )
    ax.set_title(
        f"{robot_name}: approach axis ({a}) at height {m.height_m:.3f} m\n{what}", fontsize=10
    )
    save_figure(fig, path)
    plt.close(fig)
