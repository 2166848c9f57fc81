"""Bounded work on hostile input: every rejection and check in well under a second, and
the 3D page responsive under a flood of clients.

Measured in one run, each against its alternative on the same machine:

- polygons: ``validate_polygon`` (a sweep line, O(n log n)) against the direct test of
  every pair of edges (the planner's check before, O(n^2)) on star outlines of 300 to
  1,000 vertices, then the sweep alone up to the 10,000-vertex budget on the hardest
  shapes (spiral, comb, spikes), and whole problem files: the largest the vertex budget
  allows and a 1 MB one over it (target: each in < 1 s);
- documents: hostile JSON and TOML (100,000 levels of nesting, 5,000-digit integers, a
  20,000-part dotted key) against parsing a benign document of the same size;
- the hostile files of ``tests/hostile_inputs.py``, each through ``planner`` in this
  process: the slowest per class, against a normal ``planner check`` of the same task;
- the page: 50 websocket clients sending 200 gizmo updates each, as fast as they can,
  while the target is also moved through the API; the time to answer that move under the
  flood against idle, and the guard's cost per message against viser's own decoding.

    python benchmarks/hostile.py [--clients 50] [--updates 200]

Prints a table, then one JSON line with every figure.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from hostile_inputs import hostile_cases, star_polygon, write_polygon_problem  # noqa: E402

# the planner is imported inside each part: --page-only runs against an older tree too

TARGET_S = 1.0


def _time(fn, repeats: int = 3) -> float:
    """Median wall time [s] of ``repeats`` calls (exceptions are outcomes, not failures)."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        with contextlib.suppress(Exception):
            fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


# ----------------------------------------------------------------------- polygons


def pairwise_simple(points) -> bool:
    """The direct check of every pair of edges (what validate_polygon did before)."""
    v = np.asarray(points, float)
    n = len(v)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    for i in range(n):
        a, b = v[i], v[(i + 1) % n]
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            c, d = v[j], v[(j + 1) % n]
            scale = max(1.0, float(np.max(np.abs(np.stack([a, b, c, d])))))
            tol = 1e-12 * scale * scale
            d1, d2, d3, d4 = cross(c, d, a), cross(c, d, b), cross(a, b, c), cross(a, b, d)
            if ((d1 > tol and d2 < -tol) or (d1 < -tol and d2 > tol)) and (
                (d3 > tol and d4 < -tol) or (d3 < -tol and d4 > tol)
            ):
                return False
    return True


def spiral(n: int) -> list:
    m = n // 2
    t = np.linspace(0, m * 0.05, m)
    out = np.column_stack([(1 + 0.5 * t) * np.cos(t), (1 + 0.5 * t) * np.sin(t)])
    inn = np.column_stack([(1.2 + 0.5 * t) * np.cos(t), (1.2 + 0.5 * t) * np.sin(t)])
    return [tuple(p) for p in np.vstack([out, inn[::-1]]) * 0.01]


def comb(n: int) -> list:
    pts = [(0.0, 0.0)]
    for k in range((n - 2) // 4):
        y = k * 0.01
        pts += [(1.0, y), (1.0, y + 0.005), (0.05, y + 0.005), (0.05, y + 0.01)]
    pts.append((0.0, pts[-1][1]))
    return pts


def polygons() -> dict:
    from planner.problem import load_problem
    from planner.problem.polygon import validate_polygon

    rows = []
    for n in (300, 600, 1000):
        p = star_polygon(n)
        sweep = _time(lambda p=p: validate_polygon(p))
        pairs = _time(lambda p=p: pairwise_simple(p), repeats=1)
        rows.append({"shape": "star", "vertices": n, "sweep_s": sweep, "pairwise_s": pairs})
    for name, make in (
        ("star", star_polygon),
        ("spikes", lambda n: star_polygon(n, 0.6, 0.006)),
        ("spiral", spiral),
        ("comb", comb),
    ):
        for n in (3000, 10_000):
            p = make(n)
            rows.append(
                {
                    "shape": name,
                    "vertices": len(p),
                    "sweep_s": _time(lambda p=p: validate_polygon(p)),
                }
            )
    files = {}
    with tempfile.TemporaryDirectory() as tmp:
        big = write_polygon_problem(Path(tmp) / "budget.toml", star_polygon(10_000))
        files["10,000 vertices (the budget)"] = (
            big.stat().st_size,
            _time(lambda: load_problem(big)),
        )
        over = write_polygon_problem(Path(tmp) / "over.toml", star_polygon(40_000))
        files["40,000 vertices, 0.9 MB (refused)"] = (
            over.stat().st_size,
            _time(lambda: load_problem(over)),
        )
    return {"rows": rows, "files": files}


# ----------------------------------------------------------------------- documents


def documents() -> list[dict]:
    from planner.io import DocumentError, parse_json, parse_toml

    cases = {
        "JSON: 100,000 levels of [": ("json", "[" * 100_000 + "]" * 100_000),
        "JSON: a 5,000-digit integer": ("json", '{"a": ' + "9" * 5000 + "}"),
        "TOML: 100,000 levels of [": ("toml", "a = " + "[" * 100_000 + "]" * 100_000),
        "TOML: a 5,000-digit integer": ("toml", "a = " + "9" * 5000),
        "TOML: a 20,000-part dotted key": ("toml", "a." * 20_000 + "b = 1"),
        "TOML: 1 MB of nested inline tables": (
            "toml",
            "x = " + "{a = " * 150_000 + "1" + "}" * 150_000,
        ),
    }
    out = []
    for name, (kind, text) in cases.items():
        parse = parse_json if kind == "json" else parse_toml
        hostile = _time(lambda t=text, f=parse: f(t))
        benign = (
            json.dumps({"a": list(range(len(text) // 8))})
            if kind == "json"
            else "a = [" + ", ".join("1" for _ in range(len(text) // 3)) + "]"
        )
        normal = _time(lambda t=benign, f=parse: f(t))
        try:
            parse(text)
            outcome = "accepted"
        except DocumentError:
            outcome = "refused"
        out.append(
            {
                "document": name,
                "bytes": len(text),
                "hostile_s": hostile,
                "benign_same_size_s": normal,
                "outcome": outcome,
            }
        )
    return out


# ----------------------------------------------------------------------- CLI cases


def cli_cases() -> dict:
    from conftest import REFERENCE
    from readme_data import write_mug_side_demo

    from planner.cli import main as planner_main

    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        demo, task = write_mug_side_demo(folder / "demo")
        cases = hostile_cases(folder, demo, task, REFERENCE)
        old = os.getcwd()
        os.chdir(folder)
        try:

            def run(argv):
                with (
                    contextlib.redirect_stderr(io.StringIO()),
                    contextlib.redirect_stdout(io.StringIO()),
                ):
                    t0 = time.perf_counter()
                    rc = planner_main(list(argv))
                    return rc, time.perf_counter() - t0

            run(["check", str(task)])  # warm-up: imports, compiled kernels
            normal = statistics.median(run(["check", str(task)])[1] for _ in range(3))
            for c in cases:
                rc, seconds = run(c.argv)
                row = out.setdefault(
                    c.klass, {"cases": 0, "slowest_s": 0.0, "slowest": "", "status_ok": 0}
                )
                row["cases"] += 1
                row["status_ok"] += int(rc == c.status)
                if seconds > row["slowest_s"]:
                    row["slowest_s"], row["slowest"] = seconds, c.name
        finally:
            os.chdir(old)
    return {"classes": out, "normal_check_s": normal}


# ----------------------------------------------------------------------- the page


def page(clients: int, updates: int) -> dict:
    import msgspec
    import viser
    import websockets

    from planner import load_robot
    from planner.viz import VizApp

    robot = load_robot("so101")
    rng = np.random.default_rng(0)
    camera = {
        "type": "ViewerCameraMessage",
        "wxyz": [1.0, 0.0, 0.0, 0.0],
        "position": [1.0, -1.0, 0.8],
        "fov": 1.0,
        "near": 0.01,
        "far": 100.0,
        "image_height": 600,
        "image_width": 800,
        "look_at": [0.2, 0.0, 0.1],
        "up_direction": [0.0, 0.0, 1.0],
    }

    def gizmo():
        p = [
            float(rng.uniform(0.15, 0.35)),
            float(rng.uniform(-0.1, 0.1)),
            float(rng.uniform(0.05, 0.2)),
        ]
        return msgspec.msgpack.encode(
            {
                "type": "TransformControlsUpdateMessage",
                "name": "/target",
                "wxyz": [1.0, 0.0, 0.0, 0.0],
                "position": p,
            }
        )

    def answered(app, target, t0: float, timeout: float = 120.0) -> float:
        """Seconds from t0 until the page shows the answer for ``target``."""
        while time.perf_counter() - t0 < timeout:
            st = app.state
            if st is not None and np.allclose(st.request.target, target, atol=1e-9):
                return time.perf_counter() - t0
            time.sleep(0.002)
        return math.inf

    def probe(app, k: int) -> float:
        """Seconds from moving the target through the API to the page's answer for it."""
        target = (0.30, 0.0, 0.10 + 0.002 * (k % 10))
        t0 = time.perf_counter()
        app.set_target(target, (1.0, 0.0, 0.0))
        return answered(app, target, t0)

    url = None
    with VizApp(robot, port=0) as app:
        app.wait_idle()
        url = f"ws://127.0.0.1:{app.port}"
        origin = f"http://127.0.0.1:{app.port}"
        idle = [probe(app, k) for k in range(5)]
        connect = {
            "origin": origin,
            "subprotocols": [f"viser-v{viser.__version__}"],
            "max_size": None,
        }

        async def client():
            async with websockets.connect(url, **connect) as ws:

                async def drain():  # a page reads what the server sends
                    with contextlib.suppress(websockets.exceptions.ConnectionClosed):
                        async for _ in ws:
                            pass

                reader = asyncio.create_task(drain())
                await ws.send(msgspec.msgpack.encode(camera))
                for _ in range(updates):
                    await ws.send(gizmo())
                    await asyncio.sleep(0)
                await asyncio.sleep(0.5)
                reader.cancel()

        pings: list[float] = []

        async def watcher(done):
            """Round trips of a websocket ping from one more client, while the others flood."""
            async with websockets.connect(url, **connect) as ws:
                while not done.is_set():
                    t0 = time.perf_counter()
                    await (await ws.ping())
                    pings.append(time.perf_counter() - t0)
                    await asyncio.sleep(0.05)

        async def flood():
            done = asyncio.Event()
            watch = asyncio.create_task(watcher(done))
            t0 = time.perf_counter()
            await asyncio.gather(*(client() for _ in range(clients)))
            elapsed = time.perf_counter() - t0
            done.set()
            await watch
            return elapsed

        guard = getattr(app, "guard", None)  # the page before the guard had none
        accepted0 = guard.accepted if guard is not None else 0
        flood_s = asyncio.run(flood())
        total = clients * (updates + 1)
        t1 = time.perf_counter()
        if guard is not None:
            while guard.accepted - accepted0 < total and time.perf_counter() - t1 < 120:
                time.sleep(0.01)
        app.wait_idle(timeout=300)
        drain_s = time.perf_counter() - t1

        final = (0.28, 0.03, 0.11)  # one more drag after the flood: answered at once

        async def last_drag():
            async with websockets.connect(url, **connect) as ws:
                await ws.send(msgspec.msgpack.encode(camera))
                t0 = time.perf_counter()
                await ws.send(
                    msgspec.msgpack.encode(
                        {
                            "type": "TransformControlsUpdateMessage",
                            "name": "/target",
                            "wxyz": [1.0, 0.0, 0.0, 0.0],
                            "position": list(final),
                        }
                    )
                )
                got = await asyncio.get_running_loop().run_in_executor(
                    None, answered, app, final, t0
                )
                return got

        after_drag = asyncio.run(last_drag())
        after = [probe(app, 200 + k) for k in range(5)]

        guard_us = math.nan
        from viser import _messages

        msgs = [gizmo() for _ in range(5000)]
        if guard is not None:  # the guard's cost per message, against viser's decoding
            t0 = time.perf_counter()
            for m in msgs:
                guard.check(m)
            guard_us = (time.perf_counter() - t0) / len(msgs) * 1e6
        t0 = time.perf_counter()
        for m in msgs:
            _messages.Message.deserialize(m)
        viser_us = (time.perf_counter() - t0) / len(msgs) * 1e6
    return {
        "clients": clients,
        "updates_per_client": updates,
        "messages": total,
        "guarded": guard is not None,
        "flood_s": flood_s,
        "drain_after_flood_s": drain_s,
        "ping_during_flood_median_s": statistics.median(pings) if pings else math.nan,
        "ping_during_flood_max_s": max(pings) if pings else math.nan,
        "drag_after_flood_answered_s": after_drag,
        "probe_idle_median_s": statistics.median(idle),
        "probe_after_median_s": statistics.median(after),
        "guard_us_per_message": guard_us,
        "viser_decode_us_per_message": viser_us,
    }


# ----------------------------------------------------------------------- main


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--skip-page", action="store_true", help="leave out the page's flood")
    ap.add_argument("--page-only", action="store_true", help="only the page's flood")
    args = ap.parse_args(argv)
    if args.page_only:
        print(json.dumps({"benchmark": "hostile", "page": page(args.clients, args.updates)}))
        return 0

    poly = polygons()
    print(f"{'polygon':10} {'vertices':>8} {'sweep ms':>10} {'pairwise ms':>12} {'ratio':>8}")
    for r in poly["rows"]:
        pw = r.get("pairwise_s")
        ratio = f"{pw / r['sweep_s']:8.1f}" if pw else ""
        pws = f"{1000 * pw:12.1f}" if pw else f"{'':12}"
        print(f"{r['shape']:10} {r['vertices']:>8} {1000 * r['sweep_s']:10.1f} {pws} {ratio}")
    for name, (size, t) in poly["files"].items():
        print(f"problem file, {name}: {size:,} bytes, load_problem {1000 * t:.0f} ms")

    docs = documents()
    print(f"\n{'document':40} {'bytes':>9} {'hostile ms':>11} {'benign ms':>10}  outcome")
    for d in docs:
        print(
            f"{d['document']:40} {d['bytes']:>9,} {1000 * d['hostile_s']:11.1f} {1000 * d['benign_same_size_s']:10.1f}  {d['outcome']}"
        )

    cli = cli_cases()
    print(f"\n{'class':12} {'cases':>5} {'status ok':>9} {'slowest s':>10}  slowest case")
    for k, r in cli["classes"].items():
        print(f"{k:12} {r['cases']:>5} {r['status_ok']:>9} {r['slowest_s']:10.2f}  {r['slowest']}")
    print(f"a normal planner check of the same task: {cli['normal_check_s']:.2f} s")

    pg = None if args.skip_page else page(args.clients, args.updates)
    if pg is not None:
        print(
            f"\npage ({'guarded' if pg['guarded'] else 'no guard'}): {pg['clients']} clients x "
            f"{pg['updates_per_client']} updates = {pg['messages']} messages in {pg['flood_s']:.1f} s "
            f"(+{pg['drain_after_flood_s']:.2f} s until idle); websocket ping during the flood "
            f"{1000 * pg['ping_during_flood_median_s']:.0f} ms median, "
            f"{1000 * pg['ping_during_flood_max_s']:.0f} ms max; a drag after it answered in "
            f"{1000 * pg['drag_after_flood_answered_s']:.0f} ms; a move through the API "
            f"{1000 * pg['probe_idle_median_s']:.0f} ms before, "
            f"{1000 * pg['probe_after_median_s']:.0f} ms after; guard "
            f"{pg['guard_us_per_message']:.0f} us per message, viser's decoding "
            f"{pg['viser_decode_us_per_message']:.0f} us"
        )

    poly_max = max(r["sweep_s"] for r in poly["rows"])
    file_max = max(t for _, t in poly["files"].values())
    doc_max = max(d["hostile_s"] for d in docs)
    meets = poly_max < TARGET_S and file_max < TARGET_S and doc_max < TARGET_S
    print(
        f"\nslowest polygon check {1000 * poly_max:.0f} ms, slowest problem file {1000 * file_max:.0f} ms, "
        f"slowest hostile document {1000 * doc_max:.0f} ms (target < {TARGET_S:g} s: "
        f"{'met' if meets else 'NOT met'})"
    )
    print(
        json.dumps(
            {
                "benchmark": "hostile",
                "polygons": poly["rows"],
                "problem_files": {
                    k: {"bytes": b, "load_s": t} for k, (b, t) in poly["files"].items()
                },
                "documents": docs,
                "cli_classes": cli["classes"],
                "normal_check_s": cli["normal_check_s"],
                "page": pg,
                "target_s": TARGET_S,
                "met": meets,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
