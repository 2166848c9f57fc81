"""Pictures (matplotlib, Agg: no display or GPU needed), written safely."""

from __future__ import annotations

import io
import os
from pathlib import Path

from planner.errors import InputError, OutputExistsError
from planner.io.files import atomic_write
from planner.io.paths import path_kind

__all__ = ["check_output_path", "plot_map", "plot_sweep", "pyplot", "save_figure", "save_npz"]


def check_output_path(
    path: str | os.PathLike, suffix: str | None = None, force: bool = True
) -> Path:
    """A path whose folder exists (and with the right suffix), else a one-line error; with
    ``force`` False, an existing file is an error too (:class:`OutputExistsError`)."""
    p = Path(path)
    if suffix is not None and p.suffix.lower() != suffix:
        raise InputError(f"{p}: expected a {suffix} file name")
    folder = p.parent if str(p.parent) else Path(".")
    if path_kind(folder)[0] != "folder":
        raise InputError(f"{str(p)[:200]}: folder {str(folder)[:200]} does not exist")
    kind, detail = path_kind(p)
    if kind == "folder":
        raise InputError(f"{p} is a folder; give a file name")
    if kind == "bad_name":
        raise InputError(f"{str(p)[:200]!r} cannot be written ({detail})")
    if kind != "missing" and not force:
        raise OutputExistsError(f"{p} exists; pass --force to replace it")
    return p


def save_figure(fig, path: str | os.PathLike) -> None:
    """Render to memory, then write through a temporary file renamed into place
    (:func:`planner.io.files.atomic_write`): an interrupted run leaves the old file or the new
    one, and the file gets the usual permissions."""
    p = check_output_path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=p.suffix.lstrip(".") or "png", dpi=120, bbox_inches="tight")
    atomic_write(p, buf.getvalue(), force=True, what="plot")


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


def save_npz(path, **arrays) -> None:
    """np.savez into memory, then through a temporary file renamed into place."""
    import numpy as np

    p = check_output_path(path, ".npz")
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(p, buf.getvalue(), force=True, what="arrays")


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
