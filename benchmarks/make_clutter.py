"""Write the cluttered placement problems of benchmarks/problems/ (seeded, reproducible).

Each is a shipped fix file with many small keep-outs (4 to 12 mm squares: cables, screws,
the odd part) scattered over the desk or the floor, a patch of it left clear, and the
current pose of the thing placed left clear (a problem file must allow where it stands):

- ``fixture_clutter_500.toml``: fix_placement_usb_side_socket.toml with 500 keep-outs;
- ``base_clutter_500.toml``: fix_lekiwi_valve.toml with 500 keep-outs on the floor.

    python benchmarks/make_clutter.py
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "problems"


def clutter(n, box, keep_clear, seed=0):
    """n squares [[x, y], ...] with corners in ``box`` (x0, x1, y0, y1) [m], none within
    the circles ``keep_clear`` ((x, y, r), ...) [m]."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        x, y = rng.uniform(box[0], box[1]), rng.uniform(box[2], box[3])
        s = rng.uniform(0.004, 0.012)
        if any(np.hypot(x + s / 2 - cx, y + s / 2 - cy) < r + s for cx, cy, r in keep_clear):
            continue
        out.append([[x, y], [x + s, y], [x + s, y + s], [x, y + s]])
    return out


def write(source, name, header, table_key, squares, keep_first):
    text = (ROOT / "problems" / source).read_text()
    rows = "\n".join(
        "    [" + ", ".join(f"[{x:.4f}, {y:.4f}]" for x, y in sq) + "]," for sq in squares
    )
    start = text.index(table_key)
    m = re.search(r"keep_outs = \[\n(.*?)\n\]", text[start:], flags=re.S)
    kept = "\n".join(m.group(1).split("\n")[:keep_first])
    new = f"keep_outs = [\n{kept}\n{rows}\n]"
    body = text[: start + m.start()] + new + text[start + m.end() :]
    body = "\n".join(line for line in body.split("\n") if not line.startswith("# A fix to find"))
    (OUT / name).write_text(header + body)


def main():
    OUT.mkdir(exist_ok=True)
    write(
        "fix_placement_usb_side_socket.toml",
        "fixture_clutter_500.toml",
        "# Benchmark problem (benchmarks/make_clutter.py): fix_placement_usb_side_socket.toml\n"
        "# with 498 small keep-outs scattered over the desk besides its two, a patch round\n"
        "# (0.40, 0.00) left clear.\n",
        "[workpieces.hub.placement]",
        clutter(498, (0.0, 0.6, -0.45, 0.45), [(0.3191, -0.0348, 0.08), (0.40, 0.0, 0.10)]),
        2,
    )
    write(
        "fix_lekiwi_valve.toml",
        "base_clutter_500.toml",
        "# Benchmark problem (benchmarks/make_clutter.py): fix_lekiwi_valve.toml with 498\n"
        "# small keep-outs on the floor besides its two, a patch round (0.62, 0.62) left\n"
        "# clear.\n",
        "[scene.mobile_base]",
        clutter(498, (-0.5, 2.0, -1.0, 1.2), [(0.383, 0.28, 0.20), (0.62, 0.62, 0.25)], seed=1),
        2,
    )


if __name__ == "__main__":
    main()
