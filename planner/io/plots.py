"""Pictures (matplotlib, Agg: no display or GPU needed), written safely."""

from __future__ import annotations

import io
import os

from planner.io.files import atomic_write, check_output_file, replace_outputs

__all__ = ["FIGURE_SUFFIXES", "plot_map", "plot_sweep", "pyplot", "save_figure", "save_npz"]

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
    """Heat map of the approach error with contours at 2 and 10 deg and the reach
    boundary."""
    import numpy as np

    plt = pyplot()
    e = np.array(m.error_deg, dtype=float)
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    extent = [m.radius_m[0], m.radius_m[-1], m.height_m[0], m.height_m[-1]]
    shown = np.clip(e, 0, 45)
    im = ax.imshow(
        shown,
        origin="lower",
        extent=extent,
        aspect="equal",
        cmap="viridis_r",
        vmin=0,
        vmax=45,
        interpolation="nearest",
    )
    cb = fig.colorbar(im, ax=ax, shrink=0.85)
    cb.set_label("approach error [deg] (clipped at 45)")
    R, Z = np.meshgrid(m.radius_m, m.height_m)
    fin = np.isfinite(e)
    reach = fin if m.reachable is None else np.asarray(m.reachable, bool)
    if reach.any() and (~reach).any():
        ax.contour(R, Z, reach.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    if fin.sum() > 4:
        filled = np.where(fin, e, 1e3)
        cs = ax.contour(
            R, Z, filled, levels=[2.0, 10.0], colors=["white", "tab:red"], linewidths=1.4
        )
        ax.clabel(cs, fmt={2.0: "2 deg", 10.0: "10 deg"}, fontsize=8)
    ax.plot([], [], "k-", label="reach boundary (exact position)")
    ax.plot([], [], "-", color="white", label="2 deg")
    ax.plot([], [], "-", color="tab:red", label="10 deg")
    ax.legend(loc="upper right", fontsize=8, facecolor="0.85")
    ax.set_xlabel("radius from the pan axis [m]")
    ax.set_ylabel("height, base frame [m]")
    ax.set_title(f"{robot_name}: approach {m.approach}, {m.mode} mode")
    save_figure(fig, path)
    plt.close(fig)
