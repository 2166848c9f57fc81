"""Response time of `planner viz`: from a target update to the new configuration on the page.

Starts the page server for the SO-101 on a free local port, opens it in headless Debian
chromium (playwright, /usr/bin/chromium), and moves the target along a drag-like path (the
tool point stepping through the workspace with a radial approach, then the approach
turning at a fixed point), one update at a time through viser's Python API. For each
update it measures:

- page: from setting the target to the moment the page has applied the answer (a
  MutationObserver in the page sees the answer counter change; the server sends that
  counter after the new body poses in the same message window, so the arm has moved by
  then). Page and Python clocks are compared through a calibrated offset.
- server: the solve and the push of the new poses, inside the server.
- the same IK alone (``solve_ik`` on the same inputs, in this process), so that the
  overhead of the page over the solver shows as a ratio (absolute times on these shared
  machines are noise; the ratio is not).

Target: median page time under 50 ms. Prints a table and, last, one JSON line.

Run: python benchmarks/viz.py [--updates N]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from planner import load_robot
from planner.ik import solve_ik

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
TARGET_MS = 50.0

_OBSERVER = """() => {
  window.__arrivals = {};
  window.__last = 0;
  const read = () => {
    const el = document.querySelector('[data-planner-update]');
    if (!el) return;
    const n = parseInt(el.dataset.plannerUpdate, 10);
    if (n > window.__last) {
      window.__last = n;
      window.__arrivals[n] = performance.timeOrigin + performance.now();
    }
  };
  new MutationObserver(read).observe(document.body,
    {subtree: true, childList: true, characterData: true, attributes: true});
  read();
}"""


_IDLE = """() => new Promise(done =>
  requestAnimationFrame(() => requestAnimationFrame(() => done())))"""


def drag_path(n: int) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """n updates: the tool point stepping along a loop in the x-z plane (radial approach),
    then the approach turning about the vertical at a fixed point."""
    half = n // 2
    out = []
    for k in range(half):
        s = 2 * math.pi * k / half
        out.append(((0.27 + 0.06 * math.cos(s), 0.0, 0.12 + 0.05 * math.sin(s)), (1.0, 0.0, 0.0)))
    for k in range(n - half):
        s = math.radians(-40 + 80 * k / max(1, n - half - 1))
        out.append(((0.3, 0.0, 0.12), (math.cos(s), math.sin(s), 0.0)))
    return out


def clock_offset_ms(page) -> float:
    """page clock - Python clock [ms], from the round trip with the smallest delay."""
    best = (math.inf, 0.0)
    for _ in range(15):
        t0 = time.time() * 1000
        tp = page.evaluate("() => performance.timeOrigin + performance.now()")
        t1 = time.time() * 1000
        best = min(best, (t1 - t0, tp - (t0 + t1) / 2))
    return best[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=60, help="target updates (default 60)")
    ap.add_argument(
        "--viewport",
        nargs=2,
        type=int,
        default=(1280, 800),
        metavar=("W", "H"),
        help="browser viewport in pixels (default 1280 800)",
    )
    args = ap.parse_args(argv)
    if not CHROMIUM.exists():
        sys.exit("benchmarks/viz.py: needs Debian's chromium: apt-get install -y chromium")
    from playwright.sync_api import sync_playwright

    from planner.viz import VizApp

    robot = load_robot("so101")
    path = drag_path(args.updates)
    page_ms, server_ms, ik_ms = [], [], []
    with VizApp(robot, port=0) as app, sync_playwright() as pw:
        app.wait_idle(timeout=120)
        ctx = pw.chromium.launch_persistent_context(
            tempfile.mkdtemp(prefix="planner-viz-bench-"),
            executable_path=str(CHROMIUM),
            args=CHROMIUM_ARGS,
            headless=True,
            viewport={"width": args.viewport[0], "height": args.viewport[1]},
        )
        try:
            page = ctx.pages[0] if ctx.pages else ctx.new_page()
            page.goto(app.url)
            page.wait_for_selector("[data-planner-update]", timeout=120_000)
            page.evaluate(_OBSERVER)
            app.set_target(*path[-1])  # warm up: solvers built, page drawn once
            app.wait_idle(timeout=120)
            page.wait_for_function(f"() => window.__last >= {app.submitted}", timeout=120_000)
            offset = clock_offset_ms(page)
            for target, approach in path:
                app.gui_approach.value = approach  # no change on most steps: no update
                app.wait_idle(timeout=120)
                page.evaluate(_IDLE)  # start from a page that has drawn what it has
                t0 = time.time() * 1000
                app.gui_target.value = target
                seq = app.submitted
                page.wait_for_function(f"() => window.__last >= {seq}", timeout=120_000)
                arrived = page.evaluate(
                    f"() => Math.min(...Object.entries(window.__arrivals)"
                    f".filter(([k]) => +k >= {seq}).map(([, v]) => v))"
                )
                page_ms.append(arrived - offset - t0)
                app.wait_idle(timeout=120)  # the verdict too, before the next update
                server_ms.append(1000 * app.update_times_s[-1])
                t1 = time.perf_counter()
                solve_ik(robot, target, approach)
                ik_ms.append(1000 * (time.perf_counter() - t1))
        finally:
            ctx.close()

    med_page = statistics.median(page_ms)
    med_server = statistics.median(server_ms)
    med_ik = statistics.median(ik_ms)
    p90 = float(np.percentile(page_ms, 90))
    print(f"{'':28s}{'median':>10s}{'p90':>10s}")
    print(f"{'target update -> page':28s}{med_page:9.1f}ms{p90:9.1f}ms")
    print(
        f"{'  of which solve + push':28s}{med_server:9.1f}ms{np.percentile(server_ms, 90):9.1f}ms"
    )
    print(f"{'solve_ik alone':28s}{med_ik:9.1f}ms{np.percentile(ik_ms, 90):9.1f}ms")
    print(
        f"page / IK alone: {med_page / med_ik:.2f}x; target median < {TARGET_MS:g} ms: "
        f"{'met' if med_page < TARGET_MS else 'NOT met'}"
    )
    print(
        json.dumps(
            {
                "benchmark": "viz",
                "updates": len(page_ms),
                "viewport": list(args.viewport),
                "median_page_ms": round(med_page, 2),
                "p90_page_ms": round(p90, 2),
                "median_server_ms": round(med_server, 2),
                "median_solve_ik_ms": round(med_ik, 2),
                "ratio_page_to_ik": round(med_page / med_ik, 3),
                "target_median_ms": TARGET_MS,
                "met": med_page < TARGET_MS,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
