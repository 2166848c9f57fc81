"""More of the page's guard (see test_viz_guard.py), against a running ``VizApp``:

- an input from a connection that has sent no camera message yet (viser has not
  registered it, so it would show the value to every viewer and answer nothing) is
  dropped with one logged line, and taken once the camera has come;
- at most ``MAX_CONNECTIONS`` websockets are open at once: more get HTTP 503, with one
  logged line for the spell, and a closed one frees its place;
- a quaternion with huge components (its norm overflows) or too small a norm is refused
  by the guard, in one line, with no numpy warning;
- a target typed in millimetres (99 m) is one logged line and a warning on the page, not
  Python's two-line UnitsWarning.
"""

from __future__ import annotations

import asyncio
import logging
import urllib.request
import warnings

import pytest
from test_viz_guard import CAMERA, _connect, _encode, _gizmo, _gui, _send, _wait

from planner.viz.guard import (
    MAX_CONNECTIONS,
    MAX_QUATERNION_COMPONENT,
    OriginPolicy,
    PageGuard,
    Refused,
)

viser = pytest.importorskip("viser", reason="the viz extra (viser) is not installed")
websockets = pytest.importorskip("websockets")

from planner.viz import VizApp  # noqa: E402


@pytest.fixture(scope="module")
def app(so101):
    with VizApp(so101, port=0) as a:
        a.wait_idle()
        yield a


def _own(app) -> str:
    return f"http://127.0.0.1:{app.port}"


def _lines(caplog, text: str) -> list[str]:
    return [r.getMessage() for r in caplog.records if text in r.getMessage()]


# ----------------------------------------------------------------------- no camera yet


def test_an_input_before_the_first_camera_message_is_dropped(app, caplog):
    app.set_target((0.3388, 0.0, 0.15), (1.0, 0.0, 0.0))
    before = app.wait_idle()
    submitted = app.submitted
    target = app.gui_target._impl.uuid

    async def go():
        viewer = await _connect(app, _own(app))  # a page that has its camera
        await viewer.send(_encode(CAMERA))
        ws = await _connect(app, _own(app))  # a connection viser has not registered
        try:
            n0 = sum(app.guard.refused.values())
            await ws.send(_gui(app.gui_target, [0.05, 0.30, 0.35]))
            await ws.send(_gizmo([0.25, 0.05, 0.05]))
            _wait(lambda: sum(app.guard.refused.values()) - n0 >= 2)
            await asyncio.sleep(0.3)
            # the field is as it was, for every viewer, and nothing was asked
            assert app.gui_target.value == (0.3388, 0.0, 0.15)
            assert app.gizmo.position == pytest.approx((0.3388, 0.0, 0.15))
            assert app.submitted == submitted
            assert app.state is before
            assert app.guard.inputs[target].name == "point (m)"
            # with its camera sent, the same connection drives the page as a page does
            await ws.send(_encode(CAMERA))
            await ws.send(_gui(app.gui_target, [0.25, 0.05, 0.05]))
            await asyncio.sleep(0.3)
        finally:
            await ws.close()
            await viewer.close()

    with caplog.at_level(logging.WARNING, logger="planner.viz"):
        asyncio.run(go())
        _wait(lambda: app.submitted > submitted)
        state = app.wait_idle()
    lines = _lines(caplog, "before the connection's first camera message")
    assert len(lines) == 2, lines
    assert "GuiUpdateMessage" in lines[0] and "TransformControlsUpdateMessage" in lines[1]
    assert all("\n" not in line for line in lines)
    assert tuple(state.request.target) == (0.25, 0.05, 0.05)
    assert app.gui_target.value == (0.25, 0.05, 0.05)


# ----------------------------------------------------------------------- connection cap


def test_connections_beyond_the_bound_are_refused_with_one_line(app, caplog):
    assert 4 <= MAX_CONNECTIONS <= 64 and app.guard.max_connections == MAX_CONNECTIONS
    _wait(lambda: app.guard.open_connections == 0)

    async def connect():
        return await websockets.connect(
            f"ws://127.0.0.1:{app.port}",
            origin=_own(app),
            subprotocols=[f"viser-v{viser.__version__}"],
            open_timeout=30,
            max_size=None,  # the scene's replay
        )

    async def status():
        try:
            ws = await connect()
        except websockets.exceptions.InvalidStatus as exc:
            return exc.response.status_code, None
        return 101, ws

    async def go():
        socks = [await connect() for _ in range(MAX_CONNECTIONS)]
        try:
            assert app.guard.open_connections == MAX_CONNECTIONS
            over = [await status() for _ in range(3)]
            assert [code for code, _ in over] == [503, 503, 503]
            with urllib.request.urlopen(app.url, timeout=10) as r:  # the page is still served
                assert r.status == 200
            await socks.pop().close()
            _wait(lambda: app.guard.open_connections < MAX_CONNECTIONS)
            code, ws = await status()  # a place was freed
            assert code == 101
            socks.append(ws)
            code, _ = await status()  # and taken: full again, a new spell
            assert code == 503
        finally:
            for s in socks:
                await s.close()

    with caplog.at_level(logging.WARNING, logger="planner.viz"):
        asyncio.run(go())
    lines = _lines(caplog, "are open already")
    assert len(lines) == 2, lines  # one per spell of being full, not one per refusal
    assert all(f"at most {MAX_CONNECTIONS}" in line and "\n" not in line for line in lines)
    assert app.guard.connections_refused >= 4
    _wait(lambda: app.guard.open_connections == 0)
    # the page answers as ever
    _send(app, [_gui(app.gui_target, [0.26, 0.0, 0.1])])
    _wait(lambda: app.state is not None and tuple(app.state.request.target) == (0.26, 0.0, 0.1))


# ----------------------------------------------------------------------- quaternions


@pytest.mark.parametrize(
    "wxyz",
    [
        (1e200, 1e200, 0.0, 0.0),  # finite, but the norm overflows
        (1e308, 1e308, 1e308, 1e308),
        (MAX_QUATERNION_COMPONENT * 2, 0.0, 0.0, 0.0),
        (-MAX_QUATERNION_COMPONENT * 1.01, 0.0, 0.0, 0.0),
        (1e-7, 0.0, 0.0, 0.0),  # too short to be a rotation
        (5e-324, 5e-324, 0.0, 0.0),
    ],
)
def test_the_guard_bounds_quaternion_components(wxyz):
    guard = PageGuard(OriginPolicy(frozenset(), frozenset()), gizmo_names=("/target",))
    with pytest.raises(Refused, match="gizmo orientation"):
        guard.check(_gizmo([0.3, 0.0, 0.1], wxyz))
    with pytest.raises(Refused, match="camera orientation"):
        guard.check(_encode({**CAMERA, "wxyz": list(wxyz)}))


def test_quaternions_in_bounds_pass():
    guard = PageGuard(OriginPolicy(frozenset(), frozenset()), gizmo_names=("/target",))
    for wxyz in ((1.0, 0.0, 0.0, 0.0), (0.5, -0.5, 0.5, 0.5), (MAX_QUATERNION_COMPONENT,) * 4):
        guard.check(_gizmo([0.3, 0.0, 0.1], wxyz))
        guard.check(_encode({**CAMERA, "wxyz": list(wxyz)}))


def test_a_huge_quaternion_from_the_page_is_one_line_and_changes_nothing(app, caplog, capfd):
    app.set_target((0.3388, 0.0, 0.15), (1.0, 0.0, 0.0))
    before = app.wait_idle()
    submitted = app.submitted
    capfd.readouterr()
    with caplog.at_level(logging.WARNING, logger="planner.viz"):
        n0 = sum(app.guard.refused.values())
        _send(app, [_gizmo([0.3, 0.0, 0.1], (1e200, 1e200, 0.0, 0.0))])
        _wait(lambda: sum(app.guard.refused.values()) > n0)
        app.wait_idle()
    lines = [r.getMessage() for r in caplog.records if r.name == "planner.viz"]
    assert len(lines) == 1 and "ignored a message" in lines[0] and "gizmo orientation" in lines[0]
    assert app.submitted == submitted and app.state is before
    assert app.gizmo.position == pytest.approx((0.3388, 0.0, 0.15))
    err = capfd.readouterr().err
    assert "RuntimeWarning" not in err and "failed" not in err


# ----------------------------------------------------------------------- units warnings


def test_a_target_in_millimetres_is_one_line_and_a_warning_on_the_page(app, caplog, capfd):
    from planner.model import UnitsWarning

    capfd.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with caplog.at_level(logging.WARNING, logger="planner.viz"):
            app.set_target((99.0, 0.0, 0.0), (1.0, 0.0, 0.0))
            state = app.wait_idle()
    assert tuple(state.request.target) == (99.0, 0.0, 0.0)
    assert not [w for w in caught if issubclass(w.category, UnitsWarning)]
    lines = [r.getMessage() for r in caplog.records if r.name == "planner.viz"]
    assert len(lines) == 1, lines
    assert "millimetres" in lines[0] and "99 0 0" in lines[0] and "\n" not in lines[0]
    assert "UnitsWarning" not in capfd.readouterr().err
    # on the page, under the verdict (where errors are shown)
    (note,) = app.notes
    assert lines[0] == f"planner viz: warning: {note}"
    shown = app.displayed()["verdict_text"]
    assert "warning: " in shown and "are these millimetres?" in shown
    assert "verdict: impossible" in shown
    # a target in metres again: the warning goes
    with caplog.at_level(logging.WARNING, logger="planner.viz"):
        app.set_target((0.3388, 0.0, 0.15), (1.0, 0.0, 0.0))
        app.wait_idle()
    assert app.notes == ()
    assert "warning: " not in app.displayed()["verdict_text"]
