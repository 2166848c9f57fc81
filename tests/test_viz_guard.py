"""Only the page drives the page: a websocket client on loopback (the ``websockets``
library, as a hostile page's script would connect) against a running ``VizApp``.

- a foreign Origin, a foreign Host (DNS rebinding) or no Origin is refused at the
  handshake (HTTP 403), the page's own origin and an --allow-origin one are accepted;
- malformed messages (garbage, text frames, unknown types, wrong shapes, NaN, values out
  of range, writes to answer fields, a share-tunnel request) are ignored, each with one
  logged line and no traceback, and the page keeps answering valid edits;
- the answer fields cannot be written;
- a burst of clicks on 'fix' runs the fix once.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from planner.errors import InputError
from planner.problem import load_problem, robot_for
from planner.viz.fix import SceneMove
from planner.viz.guard import MAX_LOGGED_PER_CLIENT, OriginPolicy, normalise_origin

viser = pytest.importorskip("viser", reason="the viz extra (viser) is not installed")
websockets = pytest.importorskip("websockets")
msgspec = pytest.importorskip("msgspec")

from planner.viz import VizApp  # noqa: E402

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
ALLOWED = "http://planner.example:8443"


def _encode(message: dict) -> bytes:
    return msgspec.msgpack.encode(message)


def _gui(handle, value, **extra) -> bytes:
    return _encode(
        {
            "type": "GuiUpdateMessage",
            "uuid": handle._impl.uuid,
            "updates": {"value": value, **extra},
        }
    )


def _gizmo(position, wxyz=(1.0, 0.0, 0.0, 0.0), name="/target") -> bytes:
    return _encode(
        {
            "type": "TransformControlsUpdateMessage",
            "name": name,
            "wxyz": list(wxyz),
            "position": list(position),
        }
    )


async def _connect(app, origin):
    kw = {"origin": origin} if origin is not None else {}
    return await websockets.connect(
        f"ws://127.0.0.1:{app.port}",
        subprotocols=[f"viser-v{viser.__version__}"],
        open_timeout=10,
        **kw,
    )


def _raw_handshake(app, lines: list[str]) -> int:
    """The HTTP status of an upgrade request with exactly these header lines (a browser on
    a rebound name sends its own Host, which a websocket client library does not let one
    choose)."""
    import socket

    head = [
        "GET / HTTP/1.1",
        "Upgrade: websocket",
        "Connection: Upgrade",
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==",
        "Sec-WebSocket-Version: 13",
        f"Sec-WebSocket-Protocol: viser-v{viser.__version__}",
        *lines,
    ]
    with socket.create_connection(("127.0.0.1", app.port), timeout=10) as s:
        s.sendall(("\r\n".join(head) + "\r\n\r\n").encode())
        reply = s.recv(4096).decode("latin-1")
    return int(reply.split()[1])


CAMERA = {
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


def _send(app, messages, origin=None):
    """Open a connection with the page's own origin, send ``messages``, wait a moment.

    The first message is the camera's, as a page sends it: viser counts a client as
    connected (and runs the page's callbacks for it) from its first camera message on."""

    async def go():
        ws = await _connect(app, origin or f"http://127.0.0.1:{app.port}")
        try:
            await ws.send(_encode(CAMERA))
            for m in messages:
                await ws.send(m)
            await asyncio.sleep(0.3)
        finally:
            await ws.close()

    asyncio.run(go())


def _wait(cond, timeout=20.0):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


@pytest.fixture(scope="module")
def app(so101):
    with VizApp(so101, port=0, allow_origins=(ALLOWED,)) as a:
        a.wait_idle()
        yield a


# ----------------------------------------------------------------------- origins


def test_origins_are_normalised():
    assert normalise_origin("HTTP://LocalHost:8080/") == "http://localhost:8080"
    assert normalise_origin("http://example.org") == "http://example.org:80"
    assert normalise_origin("https://example.org") == "https://example.org:443"
    assert normalise_origin("http://[::1]:9") == "http://[::1]:9"
    for bad in ("ftp://x:1", "http://x:1/path", "x", "http://:1", "http://x:99999", "null"):
        with pytest.raises(InputError):
            normalise_origin(bad)


def test_policy_of_a_loopback_page():
    p = OriginPolicy.for_page("127.0.0.1", 8080, ("http://box.local:8080",))
    assert p.origins == {
        "http://127.0.0.1:8080",
        "http://localhost:8080",
        "http://[::1]:8080",
        "http://box.local:8080",
    }

    def refusal(**h):
        return p.refusal({k.replace("_", "-").title(): v for k, v in h.items()})

    ws = {"Upgrade": "websocket"}
    assert refusal(host="localhost:8080", origin="http://localhost:8080", **ws) is None
    assert refusal(host="127.0.0.1:8080") is None  # the page itself: no Origin on a GET
    assert "Host" in refusal(host="evil.example:8080", origin="http://evil.example:8080")
    assert "Origin" in refusal(host="127.0.0.1:8080", origin="http://evil.example", **ws)
    assert "without an Origin" in refusal(host="127.0.0.1:8080", **ws)
    assert "Origin" in refusal(host="127.0.0.1:8080", origin="null", **ws)
    assert refusal(host="box.local:8080", origin="http://box.local:8080", **ws) is None
    with pytest.raises(InputError, match="is not http"):
        OriginPolicy.for_page("127.0.0.1", 8080, ("javascript:alert(1)",))


def test_foreign_origins_and_hosts_are_refused_at_the_handshake(app, caplog):
    own = f"http://127.0.0.1:{app.port}"

    async def attempt(origin):
        try:
            ws = await _connect(app, origin)
        except websockets.exceptions.InvalidStatus as exc:
            return exc.response.status_code
        await ws.close()
        return 101

    async def by_origin():
        return [
            await attempt("http://evil.example"),
            await attempt(None),
            await attempt("null"),
            await attempt(own),
            await attempt(f"http://localhost:{app.port}"),
            await attempt(ALLOWED),
        ]

    port = app.port
    with caplog.at_level(logging.WARNING, logger="planner.viz"):
        got = asyncio.run(by_origin())
        rebound = _raw_handshake(
            app, [f"Host: evil.example:{port}", f"Origin: http://evil.example:{port}"]
        )
        foreign_host = _raw_handshake(app, [f"Host: evil.example:{port}", f"Origin: {own}"])
        two_hosts = _raw_handshake(
            app, [f"Host: 127.0.0.1:{port}", "Host: evil.example", f"Origin: {own}"]
        )
        two_origins = _raw_handshake(
            app, [f"Host: 127.0.0.1:{port}", f"Origin: {own}", "Origin: http://evil.example"]
        )
        accepted = _raw_handshake(app, [f"Host: 127.0.0.1:{port}", f"Origin: {own}"])
    assert got == [403, 403, 403, 101, 101, 101]
    assert (rebound, foreign_host, two_hosts, two_origins, accepted) == (403, 403, 403, 403, 101)
    refused = [r for r in caplog.records if "refused a connection" in r.getMessage()]
    assert len(refused) == 7
    assert all(r.exc_info is None for r in caplog.records)
    # a page fetched under a foreign Host (DNS rebinding reads it) is refused too
    req = urllib.request.Request(app.url, headers={"Host": f"evil.example:{app.port}"})
    with pytest.raises(urllib.error.HTTPError) as info:
        urllib.request.urlopen(req, timeout=10)
    assert info.value.code == 403
    with urllib.request.urlopen(app.url, timeout=10) as r:  # the page itself
        assert r.status == 200


# ----------------------------------------------------------------------- messages


def test_malformed_messages_are_ignored_with_one_line_each(app, caplog, capfd):
    app.gui_exact.value = False
    app.set_target((0.3388, 0.0, 0.15), (1.0, 0.0, 0.0))
    before = app.wait_idle()
    shown = app.displayed()
    bad = [
        b"\x00garbage",
        "a text frame",
        _encode({"type": "NoSuchMessage"}),
        _encode({"type": "ShareUrlRequest"}),
        _encode({"type": "GuiUpdateMessage", "uuid": "not-a-uuid", "updates": {"value": 1}}),
        _gui(app.gui_status, "SPOOFED: works"),
        _gui(app.gui_approach_error, 0.0),
        _gui(app.gui_joints["shoulder_pan"], 12.0),
        _gui(app.gui_target, [0.3, 0.1]),  # a 2-element point
        _gui(app.gui_target, [0.3, float("nan"), 0.1]),
        _gui(app.gui_target, [1e9, 0.0, 0.1]),
        _gui(app.gui_target, "0.3 0 0.1"),
        _gui(app.gui_tolerance, [5e-324, 2.0]),
        _gui(app.gui_weights, [-1.0, 1.0]),
        _gui(app.gui_exact, 1),
        _gui(app.gui_fix, True, disabled=False),  # a property besides the value
        _gizmo([float("nan"), 0.0, 0.1]),
        _gizmo([0.3, 0.0, 0.1], (0.0, 0.0, 0.0, 0.0)),
        _gizmo([0.3, 0.0, 0.1], name="/robot/b1"),
        _encode(
            {
                "type": "TransformControlsUpdateMessage",
                "name": "/target",
                "wxyz": [1, 0, 0],
                "position": [0, 0, 0],
            }
        ),
        _encode(
            {"type": "TransformControlsUpdateMessage", "name": "/target", "wxyz": [1, 0, 0, 0]}
        ),
        _encode(
            {
                "type": "GuiUpdateMessage",
                "uuid": app.gui_exact._impl.uuid,
                "updates": {"value": True},
                "extra": 1,
            }
        ),
        _encode([1, 2, 3]),
        _encode({**CAMERA, "position": [float("inf"), 0.0, 0.0]}),
    ]
    with caplog.at_level(logging.WARNING, logger="planner.viz"):
        n0 = sum(app.guard.refused.values())
        half = len(bad) // 2  # two clients: each gets MAX_LOGGED_PER_CLIENT lines at most
        _send(app, bad[:half])
        _send(app, bad[half:])
        _wait(lambda: sum(app.guard.refused.values()) - n0 >= len(bad))
    lines = [r.getMessage() for r in caplog.records if "ignored a message" in r.getMessage()]
    assert len(lines) == len(bad), lines
    assert all("\n" not in line for line in lines)
    assert all(r.exc_info is None for r in caplog.records)
    assert "Traceback" not in capfd.readouterr().err
    # nothing reached the page: the answer is the one shown before
    state = app.wait_idle()
    assert state is before
    assert app.displayed() == shown
    assert app.gui_status.value == shown["status"] != "SPOOFED: works"
    assert app.gui_target.value == (0.3388, 0.0, 0.15)
    # and the page still answers a valid edit from the page, the same as ever
    _send(app, [_gui(app.gui_target, [0.25, 0.05, 0.05]), _gui(app.gui_approach, [0.0, 0.0, -1.0])])
    _answered(app, [0.25, 0.05, 0.05], [0.0, 0.0, -1.0])


def _answered(app, target, axis):
    """Wait until the page shows the answer for this target and approach."""

    def shown():
        s = app.state
        return (
            s is not None
            and np.allclose(s.request.target, target, atol=1e-12)
            and np.allclose(s.request.approach.axis, axis, atol=1e-9)
        )

    _wait(shown)
    app.wait_idle()


def test_a_gizmo_drag_from_the_page_still_moves_the_target(app):
    wxyz = (0.7071067811865476, 0.0, 0.7071067811865476, 0.0)  # z axis turned to +x
    _send(app, [_gizmo([0.3, 0.02, 0.12], wxyz)])
    _answered(app, [0.3, 0.02, 0.12], [1.0, 0.0, 0.0])


def test_a_flood_of_bad_messages_is_logged_in_bounded_lines(app, caplog):
    flood = [_gui(app.gui_status, f"SPOOFED {k}") for k in range(3 * MAX_LOGGED_PER_CLIENT)]
    with caplog.at_level(logging.WARNING, logger="planner.viz"):
        n0 = sum(app.guard.refused.values())
        _send(app, flood)
        _wait(lambda: sum(app.guard.refused.values()) - n0 >= len(flood))
    lines = [r.getMessage() for r in caplog.records if r.name == "planner.viz"]
    assert len(lines) == MAX_LOGGED_PER_CLIENT + 1
    assert "further ones are dropped" in lines[-1]
    assert not app.gui_status.value.startswith("SPOOFED")


# ----------------------------------------------------------------------- the fix


def test_a_burst_of_fix_clicks_runs_the_fix_once(caplog):
    problem = load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml")
    calls = []
    lock = threading.Lock()

    def slow_fix(problem, robot, **now):
        with lock:
            calls.append(time.monotonic())
        time.sleep(0.5)
        return SceneMove("fixture", False, "no placement (a stand-in for the planner)")

    with VizApp(robot_for(problem), problem, port=0, fix=slow_fix) as a:
        a.wait_idle()
        assert not a.gui_fix.disabled
        click = _gui(a.gui_fix, True)
        with caplog.at_level(logging.WARNING, logger="planner.viz"):
            _send(a, [click] * 20)
            _wait(lambda: a.fix_runs + a.fix_clicks_coalesced >= 20)
            _wait(lambda: not a.gui_fix.disabled)
        assert len(calls) == 1
        assert (a.fix_runs, a.fix_clicks_coalesced) == (1, 19)
        assert not [r for r in caplog.records if r.name == "planner.viz"]  # clicks, not errors
        _send(a, [click])  # a later click is a new burst: it runs again
        _wait(lambda: len(calls) == 2)
        _wait(lambda: not a.gui_fix.disabled)
        assert a.fix_runs == 2
