"""Who may drive the page, and what a client may send it.

A page on localhost is reachable by every other page the user's browser opens: a script on
any web site can open a websocket to ``ws://127.0.0.1:8080`` (browsers let it, and send
the site's ``Origin``), and a site whose name is made to resolve to 127.0.0.1 (DNS
rebinding) talks to it with its own ``Host``. viser accepts both, and applies what any
client sends: a value for a read-only answer field (then shown to every viewer), NaN in a
gizmo pose, a vector of the wrong length, a request to publish the page through viser's
share tunnel.

:class:`PageGuard` stands in front of viser, at the websocket layer:

- the opening handshake (HTTP requests too) must carry the page's own ``Host`` and, for a
  websocket, its own ``Origin`` (:class:`OriginPolicy`: the address the server listens
  on; for loopback also ``localhost``, ``127.0.0.1`` and ``[::1]``; plus every origin
  given with ``planner viz --allow-origin``); anything else gets HTTP 403;
- at most :data:`MAX_CONNECTIONS` (64) websockets are open at once (a page needs one
  per open tab; each costs the server about 240 kB, the whole scene sent again); a
  further one gets HTTP 503, and the log one line each time the page becomes full;
- every message a client sends is checked before viser sees it: a binary viser message
  of at most :data:`MAX_MESSAGE_BYTES`, of a type the page takes (GUI input, the target
  gizmo, the camera), for an input of this page (never an answer field), with a value of
  the right shape, finite and in range (:class:`InputSpec`; a quaternion's components
  within :data:`MAX_QUATERNION_COMPONENT`, its norm at least 1e-6). Anything else is
  dropped and the reason logged in one line (``planner.viz`` logger; at most
  :data:`MAX_LOGGED_PER_CLIENT` lines per client, then a count);
- an input (a GUI update, a gizmo move) is taken only from a connection that has sent its
  camera first, as the page does: viser counts a client as connected from its first
  camera message on, and for a connection it does not count yet it would store the new
  value and send it to every viewer without running the page's callbacks (a field
  changed that no answer is for).

viser has no hook for this, so :meth:`PageGuard.serving` wraps ``websockets``' ``serve``
while viser starts its server, adding the handshake check (``process_request``) and a
connection class whose ``recv`` returns only messages that pass (``create_connection``),
both public options of ``websockets.asyncio.server.serve``.
"""

from __future__ import annotations

import contextlib
import http
import ipaddress
import itertools
import logging
import math
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

from planner.errors import InputError

__all__ = [
    "InputSpec",
    "MAX_CONNECTIONS",
    "MAX_LOGGED_PER_CLIENT",
    "MAX_MESSAGE_BYTES",
    "MAX_QUATERNION_COMPONENT",
    "OriginPolicy",
    "PageGuard",
    "normalise_origin",
]

log = logging.getLogger("planner.viz")

MAX_MESSAGE_BYTES = 1 << 20
"""Largest message a client may send [bytes] (the page's are under a kilobyte)."""
MAX_LOGGED_PER_CLIENT = 20
"""Refused messages logged per client; later ones are counted, not logged."""
MAX_CONNECTIONS = 64
"""Most websockets open at once; more get HTTP 503. A page needs one per open tab; 64
leaves room for ``benchmarks/hostile.py``'s 50 flooding clients and its watcher, and
bounds the server's memory for them at about 15 MB (about 240 kB a connection)."""
MAX_QUATERNION_COMPONENT = 1e3
"""Largest component of an orientation quaternion a client sends (the page's are unit)."""
_MIN_QUATERNION_NORM = 1e-6
_MAX_COORDINATE = 100.0  # [m] gizmo positions and camera poses
_LOOPBACK_NAMES = ("localhost", "127.0.0.1", "[::1]")
_ANY_ADDRESS = ("0.0.0.0", "[::]", "")
_INPUTS = frozenset(
    (
        "GuiUpdateMessage",
        "TransformControlsUpdateMessage",
        "TransformControlsDragStartMessage",
        "TransformControlsDragEndMessage",
    )
)
"""The messages that change the page (those viser ignores before a client's camera)."""


# ----------------------------------------------------------------------- origins


def normalise_origin(origin: str) -> str:
    """``scheme://host:port``, lower case, with the scheme's default port made explicit.

    Raises:
        InputError: not an http(s) origin (a scheme, a host, an optional port; no path).
    """
    text = str(origin).strip()
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError:
        raise InputError(f"origin {text[:100]!r} is not scheme://host[:port]") from None
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise InputError(f"origin {text[:100]!r} is not http://host[:port] or https://host[:port]")
    if parts.path not in ("", "/") or parts.query or parts.fragment or parts.username:
        raise InputError(f"origin {text[:100]!r} has more than scheme://host[:port]")
    host = parts.hostname.lower()
    if ":" in host:  # an IPv6 address
        host = f"[{host}]"
    if port is None:
        port = 443 if parts.scheme == "https" else 80
    return f"{parts.scheme}://{host}:{port}"


def _is_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return host == "localhost"
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class OriginPolicy:
    """The ``Origin`` and ``Host`` headers a request must carry.

    Attributes:
        origins: accepted origins, normalised (:func:`normalise_origin`).
        hosts: accepted ``Host`` values, ``host:port``, lower case.
    """

    origins: frozenset[str]
    hosts: frozenset[str]

    @classmethod
    def for_page(cls, host: str, port: int, allow: Sequence[str] = ()) -> OriginPolicy:
        """The page's own origin for a server on ``host:port`` (for a loopback address, or
        all interfaces, also localhost, 127.0.0.1 and [::1]), plus the origins in ``allow``
        (the page opened under another name: the machine's, a proxy's).

        Raises:
            InputError: an origin in ``allow`` is malformed.
        """
        h = host.lower()
        if ":" in h and not h.startswith("["):
            h = f"[{h}]"
        names = {h}
        if _is_loopback(h) or h in _ANY_ADDRESS:  # all interfaces include loopback
            names.update(_LOOPBACK_NAMES)
        origins = {normalise_origin(f"http://{n}:{port}") for n in names if n not in _ANY_ADDRESS}
        origins.update(normalise_origin(o) for o in allow)
        hosts = {o.split("://", 1)[1] for o in origins}
        return cls(frozenset(origins), frozenset(hosts))

    def refusal(self, headers) -> str | None:
        """Why a request with these headers is refused, or None when it is accepted: a
        websocket upgrade needs an accepted Origin, every request an accepted Host."""
        hosts, origins = _all(headers, "Host"), _all(headers, "Origin")
        if len(hosts) != 1 or len(origins) > 1:
            return f"{len(hosts)} Host and {len(origins)} Origin headers (one each is the rule)"
        host = hosts[0].strip().lower()
        if host and ":" not in host.rsplit("]", 1)[-1]:
            host += ":80"
        if host not in self.hosts:
            return f"Host {host[:100]!r} is not this page's"
        origin = origins[0] if origins else None
        upgrade = any(v.lower() == "websocket" for v in _all(headers, "Upgrade"))
        if origin is None:
            return "a websocket without an Origin header" if upgrade else None
        try:
            o = normalise_origin(origin)
        except InputError:
            return f"Origin {origin[:100]!r} is not an origin"
        if o not in self.origins:
            return f"Origin {origin[:100]!r} is not this page's (see planner viz --allow-origin)"
        return None


def _all(headers, name: str) -> list[str]:
    """Every value of a header (websockets' Headers, or a plain mapping in tests)."""
    if hasattr(headers, "get_all"):
        return list(headers.get_all(name))
    v = headers.get(name)
    return [] if v is None else [v]


# ----------------------------------------------------------------------- messages

_FIELDS: dict[str, dict[str, bool]] = {
    "GuiUpdateMessage": {"uuid": True, "updates": True},
    "TransformControlsUpdateMessage": {
        "name": True,
        "wxyz": True,
        "position": True,
        "owner": False,
    },
    "TransformControlsDragStartMessage": {"name": True, "owner": False},
    "TransformControlsDragEndMessage": {"name": True, "owner": False},
    "ViewerCameraMessage": {
        k: True
        for k in (
            "wxyz",
            "position",
            "fov",
            "near",
            "far",
            "image_height",
            "image_width",
            "look_at",
            "up_direction",
        )
    },
}
"""The messages a client may send, with their fields (True: required)."""


class Refused(Exception):
    """A client message that is dropped; the text is the reason."""


def _finite(v: Any, what: str, bound: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise Refused(f"{what} must be a number, got {type(v).__name__}")
    x = float(v)
    if not math.isfinite(x):
        raise Refused(f"{what} must be finite, got {x!r}")
    if abs(x) > bound:
        raise Refused(f"{what} is {x:g}, beyond {bound:g}")
    return x


def _numbers(v: Any, n: int, what: str, bound: float = math.inf) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)):
        raise Refused(f"{what} must be {n} numbers, got {type(v).__name__}")
    if len(v) != n:
        raise Refused(f"{what} must be {n} numbers, got {len(v)}")
    return tuple(_finite(x, what, bound) for x in v)


def _quaternion(v: Any, what: str) -> tuple[float, ...]:
    """Four finite components, each within :data:`MAX_QUATERNION_COMPONENT`, of a norm
    of at least 1e-6 (a rotation once normalised)."""
    q = _numbers(v, 4, what, MAX_QUATERNION_COMPONENT)
    norm = math.sqrt(math.fsum(c * c for c in q))
    if not norm >= _MIN_QUATERNION_NORM:
        raise Refused(f"{what} is not a rotation (a quaternion of norm {norm:.3g})")
    return q


@dataclass(frozen=True)
class InputSpec:
    """What one GUI input accepts.

    Attributes:
        name: the input's label, for messages.
        check: raises :class:`Refused` (its text the reason) for a value the input does
            not take; None accepts nothing (an answer field or a disabled button).
        enabled: for a button, whether it may be clicked now.
    """

    name: str
    check: Callable[[Any], None] | None
    enabled: Callable[[], bool] | None = None

    @staticmethod
    def vector(name: str, n: int, lo: Sequence[float], hi: Sequence[float]) -> InputSpec:
        """n finite numbers, each in [lo[i], hi[i]]."""

        def check(v: Any) -> None:
            xs = _numbers(v, n, name)
            for i, x in enumerate(xs):
                if not lo[i] <= x <= hi[i]:
                    raise Refused(f"{name}[{i}] is {x:g}, outside [{lo[i]:g}, {hi[i]:g}]")

        return InputSpec(name, check)

    @staticmethod
    def boolean(name: str) -> InputSpec:
        def check(v: Any) -> None:
            if not isinstance(v, bool):
                raise Refused(f"{name} must be true or false, got {type(v).__name__}")

        return InputSpec(name, check)

    @staticmethod
    def choice(name: str, options: Callable[[], Sequence[str]]) -> InputSpec:
        def check(v: Any) -> None:
            if not isinstance(v, str) or v not in options():
                shown = repr(v)[:60]
                raise Refused(f"{name} must be one of its options, got {shown}")

        return InputSpec(name, check)

    @staticmethod
    def button(name: str, enabled: Callable[[], bool]) -> InputSpec:
        def check(v: Any) -> None:
            if v is not True:
                raise Refused(f"a click on {name} carries true, got {repr(v)[:60]}")
            if not enabled():
                raise Refused(f"{name} is disabled now")

        return InputSpec(name, check, enabled)

    @staticmethod
    def output(name: str) -> InputSpec:
        return InputSpec(name, None)


class PageGuard:
    """The checks in front of one page's server (see the module docstring).

    Args:
        policy: the accepted origins and hosts.
        gizmo_names: the transform controls a client may move.

    Attributes:
        refused: how many messages have been dropped, by reason kind (the message type).
        accepted: how many messages have been let through.
    """

    _lock = threading.Lock()  # one server starts at a time (serve is wrapped meanwhile)

    def __init__(self, policy: OriginPolicy, gizmo_names: Sequence[str] = ()) -> None:
        self.policy = policy
        self.gizmo_names = frozenset(gizmo_names)
        self.inputs: dict[str, InputSpec] = {}
        self.refused: dict[str, int] = {}
        self.accepted = 0
        self.handshakes_refused = 0
        self.max_connections = MAX_CONNECTIONS
        self.connections_refused = 0
        self._open = 0  # websockets past the handshake check and not yet closed
        self._full_logged = False  # the refusal line of the current full spell is out
        self._open_lock = threading.Lock()
        self._clients = itertools.count(1)
        self._messages = None

    def set_inputs(self, inputs: dict[str, InputSpec]) -> None:
        """The page's GUI elements by viser uuid: inputs with their checks, and answer
        fields (:meth:`InputSpec.output`) whose writes are refused."""
        self.inputs = dict(inputs)

    # ---------------------------------------------------------------- checks

    def _viser_messages(self):
        if self._messages is None:
            from viser import _messages  # the message classes the page speaks

            self._messages = _messages
        return self._messages

    def check(self, raw: Any, camera_seen: bool = True) -> Any:
        """The message if a client may send ``raw``, else raise :class:`Refused`.

        ``camera_seen``: whether the connection has sent its first camera message (viser's
        mark of a connected client); an input from one that has not is refused.

        The wire form (msgpack of a mapping with a ``type``) is checked first, field by
        field, so that viser's decoder (which warns on stderr about a field of the wrong
        type, and raises on a missing or an extra one) only ever sees messages it takes.
        """
        if not isinstance(raw, (bytes, bytearray)):
            raise Refused("a text frame; the page sends binary viser messages")
        if len(raw) > MAX_MESSAGE_BYTES:
            raise Refused(f"a message of {len(raw)} bytes (at most {MAX_MESSAGE_BYTES})")
        import msgspec

        try:
            d = msgspec.msgpack.decode(bytes(raw))
        except Exception as exc:  # noqa: BLE001 - any decoding failure is a refusal
            raise Refused(f"not a viser message ({type(exc).__name__})") from None
        if not isinstance(d, dict) or not isinstance(d.get("type"), str):
            raise Refused("not a viser message (no type)")
        kind = d["type"][:60]
        fields = _FIELDS.get(kind)
        if fields is None:
            raise Refused(f"a {kind}, which the page does not take")
        keys = set(d) - {"type"}
        required = {k for k, need in fields.items() if need}
        if not required <= keys <= set(fields):
            odd = sorted(str(k)[:30] for k in (keys ^ required) - (keys & set(fields)))
            raise Refused(f"a {kind} with the wrong fields ({', '.join(odd)})")
        if kind in _INPUTS and not camera_seen:
            raise Refused(
                f"a {kind} before the connection's first camera message "
                "(viser would show it to every viewer without answering it)"
            )
        if kind == "GuiUpdateMessage":
            self._gui_update(d)
        elif kind.startswith("TransformControls"):
            name = d["name"]
            if not isinstance(name, str) or name not in self.gizmo_names:
                raise Refused(f"{kind} for {str(name)[:60]!r}, which is not a gizmo of the page")
            if not isinstance(d.get("owner", ""), str):
                raise Refused(f"{kind} with an owner that is not a string")
            if kind == "TransformControlsUpdateMessage":
                _quaternion(d["wxyz"], "gizmo orientation")
                _numbers(d["position"], 3, "gizmo position", _MAX_COORDINATE)
        elif kind == "ViewerCameraMessage":
            _quaternion(d["wxyz"], "camera orientation")
            _numbers(d["position"], 3, "camera position", 1e4)
            _numbers(d["look_at"], 3, "camera look_at", 1e4)
            _numbers(d["up_direction"], 3, "camera up_direction")
            for name in ("fov", "near", "far"):
                if not 0 < _finite(d[name], f"camera {name}") <= 1e6:
                    raise Refused(f"camera {name} must be positive")
            for name in ("image_width", "image_height"):
                v = d[name]
                if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 100_000:
                    raise Refused(f"camera {name} must be a whole number of pixels")
        try:
            return self._viser_messages().Message.deserialize(bytes(raw))
        except Exception as exc:  # noqa: BLE001 - what viser cannot decode is refused too
            raise Refused(f"not a viser message ({type(exc).__name__})") from None

    def _gui_update(self, d: dict) -> None:
        spec = self.inputs.get(d["uuid"]) if isinstance(d["uuid"], str) else None
        if spec is None:
            raise Refused("a GUI update for an element that is not an input of the page")
        if spec.check is None:
            raise Refused(f"a write to {spec.name!r}, an answer field, not an input")
        updates = d["updates"]
        if not isinstance(updates, dict) or set(updates) != {"value"}:
            keys = (
                ", ".join(sorted(str(k)[:30] for k in updates))
                if isinstance(updates, dict)
                else "?"
            )
            raise Refused(f"a GUI update of {spec.name!r} may set its value only, got {keys}")
        spec.check(updates["value"])

    # ---------------------------------------------------------------- serving

    def _count(self, reason_kind: str) -> None:
        self.refused[reason_kind] = self.refused.get(reason_kind, 0) + 1

    @property
    def open_connections(self) -> int:
        """Websockets open now (counted against :attr:`max_connections`)."""
        return self._open

    def process_request(self, inner):
        """A ``process_request`` for websockets: refuse a request of another origin or
        host with HTTP 403, a websocket beyond :attr:`max_connections` open ones
        (:data:`MAX_CONNECTIONS`) with HTTP 503, then hand the others to ``inner``
        (viser's file server)."""

        def process(connection, request):
            try:
                reason = self.policy.refusal(request.headers)
                upgrade = any(v.lower() == "websocket" for v in _all(request.headers, "Upgrade"))
            except Exception as exc:  # noqa: BLE001 - a request we cannot read is refused
                reason, upgrade = f"unreadable headers ({type(exc).__name__})", False
            if reason is not None:
                self.handshakes_refused += 1
                log.warning("planner viz: refused a connection: %s", reason)
                return connection.respond(http.HTTPStatus.FORBIDDEN, f"refused: {reason}\n")
            if upgrade and not self._admit(connection):
                return connection.respond(
                    http.HTTPStatus.SERVICE_UNAVAILABLE,
                    f"refused: {self.max_connections} connections are open already\n",
                )
            return inner(connection, request) if inner is not None else None

        return process

    def _admit(self, connection) -> bool:
        """Count a websocket in, or refuse it (one logged line while the page stays full)."""
        with self._open_lock:
            if self._open < self.max_connections:
                self._open += 1
                connection._planner_counted = True
                return True
            self.connections_refused += 1
            self.handshakes_refused += 1
            first = not self._full_logged
            self._full_logged = True
        if first:
            log.warning(
                "planner viz: refused a connection: %d are open already (at most %d); "
                "further ones are refused without a line each while none closes",
                self.max_connections,
                self.max_connections,
            )
        return False

    def _release(self, connection) -> None:
        with self._open_lock:
            if getattr(connection, "_planner_counted", False):
                connection._planner_counted = False
                self._open -= 1
                self._full_logged = False

    def connection_class(self, base):
        """A subclass of websockets' ``ServerConnection`` whose ``recv`` returns only the
        messages that pass :meth:`check`."""
        guard = self

        class GuardedConnection(base):
            def __init__(self, protocol, *args, **kwargs) -> None:
                protocol.max_message_size = MAX_MESSAGE_BYTES
                super().__init__(protocol, *args, **kwargs)
                self._planner_client = next(guard._clients)
                self._planner_logged = 0
                self._planner_counted = False  # counted in guard.open_connections
                self._planner_camera = False  # its first camera message has come

            def connection_lost(self, exc) -> None:
                try:
                    super().connection_lost(exc)
                finally:
                    guard._release(self)

            async def recv(self, decode=None):  # type: ignore[override]
                while True:
                    raw = await super().recv(decode)
                    try:
                        message = guard.check(raw, camera_seen=self._planner_camera)
                    except Refused as why:
                        guard._refuse(self, str(why))
                        continue
                    if isinstance(message, guard._viser_messages().ViewerCameraMessage):
                        self._planner_camera = True
                    guard.accepted += 1
                    return raw

        return GuardedConnection

    def _refuse(self, conn, reason: str) -> None:
        self._count(reason.split(",")[0][:60])
        conn._planner_logged += 1
        if conn._planner_logged <= MAX_LOGGED_PER_CLIENT:
            log.warning(
                "planner viz: ignored a message from client %d: %s", conn._planner_client, reason
            )
        elif conn._planner_logged == MAX_LOGGED_PER_CLIENT + 1:
            log.warning(
                "planner viz: client %d keeps sending messages the page does not take; "
                "further ones are dropped without a line each",
                conn._planner_client,
            )

    @contextlib.contextmanager
    def serving(self) -> Iterator[None]:
        """Within the block, websockets servers started in this process (viser's, while
        the page's ``ViserServer`` is made) get this guard's handshake check and
        connection class."""
        import websockets.asyncio.server as ws

        with PageGuard._lock:
            original = ws.serve

            def serve(handler, *args, process_request=None, create_connection=None, **kw):
                return original(
                    handler,
                    *args,
                    process_request=self.process_request(process_request),
                    create_connection=self.connection_class(
                        create_connection or ws.ServerConnection
                    ),
                    **kw,
                )

            ws.serve = serve
            try:
                yield
            finally:
                ws.serve = original
