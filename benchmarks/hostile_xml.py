"""How fast the model loader rejects hostile robot files (target: under 1 s each).

The hostile documents are the fuzz tests' own (``tests/test_fuzz_robot.py``:
``hostile_documents``): entity expansion (billion laughs, quadratic blow-up), external and
parameter entities, external DTDs, XInclude and MJCF includes pointing outside the file,
mesh/texture paths outside it, deep nesting, thousands of bodies, links or attributes,
non-finite numbers. Each is written to a temporary folder and loaded with
``planner.load_robot``, which must raise a ``PlannerError``; the wall time from the call to
the error is recorded (the best and the median of the repeats). In the same run the valid
built-in ``so101`` model and the SO-101 reference URDF, when it is present, are loaded the
same way, and the ratio of the slowest rejection to a normal load is printed.

    python benchmarks/hostile_xml.py [--repeats 5]

Prints a table, then one JSON line with every figure. Needs the test extra (the documents
come from the tests).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_fuzz_robot import hostile_documents  # noqa: E402

from planner import load_robot  # noqa: E402
from planner.errors import PlannerError  # noqa: E402

TARGET_S = 1.0


def _times(fn, repeats: int) -> tuple[float, float, object]:
    """(best, median) wall time [s] of repeats calls, and the last outcome (result or the
    exception raised)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        try:
            out = fn()
        except Exception as exc:  # noqa: BLE001 - the outcome is what is measured
            out = exc
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times), out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="loads per document")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        secret = Path(tmp) / "outside"
        secret.mkdir()
        for name in ("secret.txt", "secret.dtd", "secret.xml", "secret.stl", "secret.png"):
            (secret / name).write_text("<mujoco/>" if name.endswith(".xml") else "x")
        work = Path(tmp) / "files"
        work.mkdir()
        for name, (suffix, text, _phrase) in sorted(hostile_documents(secret).items()):
            path = work / f"{name}{suffix}"
            path.write_text(text)
            best, median, out = _times(lambda p=path: load_robot(p), args.repeats)
            rows.append(
                {
                    "document": name,
                    "size_bytes": len(text.encode()),
                    "best_s": best,
                    "median_s": median,
                    "rejected": isinstance(out, PlannerError),
                    "outcome": type(out).__name__,
                }
            )

    normal = {}
    load_robot("so101")  # warm-up: imports, MuJoCo
    normal["so101 (built-in)"] = _times(lambda: load_robot("so101"), args.repeats)[1]
    for base in (ROOT.parent / "shared", Path("/work/shared")):
        urdf = base / "reference" / "so101" / "so101_new_calib.urdf"
        if not urdf.is_file():
            urdf = base / "reference" / "so101_new_calib.urdf"
        if urdf.is_file():
            normal["SO-101 reference URDF"] = _times(lambda u=urdf: load_robot(u), args.repeats)[1]
            break

    slowest = max(rows, key=lambda r: r["median_s"])
    every_rejected = all(r["rejected"] for r in rows)
    meets = slowest["median_s"] < TARGET_S and every_rejected
    print(f"{'document':32} {'bytes':>10} {'best ms':>9} {'median ms':>10}  outcome")
    for r in rows:
        print(
            f"{r['document']:32} {r['size_bytes']:>10,} {1000 * r['best_s']:>9.2f} "
            f"{1000 * r['median_s']:>10.2f}  {r['outcome']}"
        )
    for what, t in normal.items():
        print(f"valid model, {what}: {1000 * t:.2f} ms median")
    ref = normal["so101 (built-in)"]
    print(
        f"slowest rejection: {slowest['document']} {1000 * slowest['median_s']:.2f} ms "
        f"(target < {TARGET_S:g} s: {'meets' if meets else 'MISSES'}; "
        f"{slowest['median_s'] / ref:.1f}x a normal load of the built-in so101); "
        f"every document rejected with a PlannerError: {'yes' if every_rejected else 'NO'}"
    )
    print(
        json.dumps(
            {
                "benchmark": "hostile_xml",
                "repeats": args.repeats,
                "documents": rows,
                "normal_load_median_s": normal,
                "slowest_document": slowest["document"],
                "slowest_median_s": slowest["median_s"],
                "ratio_slowest_to_normal_load": slowest["median_s"] / ref,
                "target_s": TARGET_S,
                "every_rejected": every_rejected,
                "meets_target": meets,
            }
        )
    )
    return 0 if meets else 1


if __name__ == "__main__":
    raise SystemExit(main())
