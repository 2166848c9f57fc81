"""Pictures (matplotlib, Agg: no display or GPU needed), written safely."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import InputError

__all__ = ["check_output_path", "save_figure", "plot_sweep"]


def check_output_path(path: str | os.PathLike, suffix: str | None = None) -> Path:
    """A path whose folder exists (and with the right suffix), else a one-line error."""
    p = Path(path)
    if suffix is not None and p.suffix.lower() != suffix:
        raise InputError(f"{p}: expected a {suffix} file name")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{p}: folder {folder} does not exist")
    if p.is_dir():
        raise InputError(f"{p} is a folder; give a file name")
    return p


def save_figure(fig, path: str | os.PathLike) -> None:
    """Write to a temporary file in the same folder, then rename into place."""
    p = check_output_path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=p.suffix, dir=p.parent or ".")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
        os.replace(tmp, p)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_sweep(path, robot_name: str, target, rows: list[dict]) -> None:
    plt = _pyplot()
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
