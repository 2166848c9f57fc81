"""The page in a real browser: headless Debian chromium connects, renders, and is kept as a
screenshot (the path is printed at the end of the test run, for CI's artefacts)."""

from __future__ import annotations

import io
import os
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
if not CHROMIUM.exists():
    pytest.skip("Debian's chromium is not installed (.ci/run installs it)", allow_module_level=True)
pytest.importorskip("viser", reason="the viz extra (viser) is not installed")
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
Image = pytest.importorskip("PIL.Image", reason="Pillow is not installed")

from planner.viz import VizApp  # noqa: E402

# the flags that work on these machines (no sandbox as root, no GPU, no background traffic
# to Google's hosts, which the closed network refuses)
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
ARTIFACTS = Path(
    os.environ.get("PLANNER_ARTIFACTS", Path(__file__).resolve().parents[1] / "artifacts")
)


def _saturated_pixels(png: bytes) -> tuple[int, float]:
    """(pixels whose channels differ by more than 100, i.e. the coloured links, and the
    standard deviation of the grey levels) of a screenshot."""
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    spread = img.max(axis=2) - img.min(axis=2)
    return int(np.sum(spread > 100)), float(img.mean(axis=2).std())


def open_page(pw, url: str, user_data_dir: Path):
    ctx = pw.chromium.launch_persistent_context(
        str(user_data_dir),
        executable_path=str(CHROMIUM),
        args=CHROMIUM_ARGS,
        headless=True,
        viewport={"width": 1280, "height": 800},
    )
    page = ctx.pages[0] if ctx.pages else ctx.new_page()
    page.goto(url)
    return ctx, page


def test_page_connects_and_renders(so101, tmp_path, record_property):
    with VizApp(so101, port=0) as app, sync_api.sync_playwright() as pw:
        app.wait_idle()
        ctx, page = open_page(pw, app.url, tmp_path / "chromium-profile")
        try:
            page.wait_for_selector("canvas", timeout=60_000)
            # connected: the server sees the client, and the panel shows the server's answer
            deadline = time.monotonic() + 60
            while not app.server.get_clients() and time.monotonic() < deadline:
                time.sleep(0.05)
            assert len(app.server.get_clients()) == 1
            page.wait_for_selector('[data-planner-update="1"]', timeout=60_000)
            assert page.get_by_text("verdict: works").count() == 1
            # rendered: wait until the coloured arm is on the 3D canvas, with the panel and
            # notifications hidden so that only what WebGL drew is counted
            hide = page.add_style_tag(
                content="* { visibility: hidden !important } canvas { visibility: visible !important }"
            )
            deadline = time.monotonic() + 60
            while True:
                coloured, spread = _saturated_pixels(page.screenshot())
                if coloured > 500 or time.monotonic() > deadline:
                    break
                time.sleep(0.25)
            assert coloured > 500, f"only {coloured} coloured pixels: the arm was not drawn"
            assert spread > 5.0, f"grey-level spread {spread:.1f}: a blank canvas"
            hide.evaluate("el => el.remove()")
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            path = ARTIFACTS / "viz_page.png"
            page.screenshot(path=str(path))
        finally:
            ctx.close()
    assert path.stat().st_size > 10_000
    record_property("artifact", str(path))
    print(f"screenshot of the page: {path}")
