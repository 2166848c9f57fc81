"""The page's port: whether it is free, and which one is when it is not.

:func:`check_port` raises :class:`PortInUse` (naming a free port) before anything listens;
:func:`free_port` finds one. A port counts as free when a socket with the listening
server's options can bind it.
"""

from __future__ import annotations

import errno
import socket

from planner.errors import InputError

__all__ = ["DEFAULT_PORT", "PortInUse", "check_port", "free_port"]

DEFAULT_PORT = 8080


class PortInUse(InputError):
    """The port asked for is taken; the message names a free one."""

    def __init__(self, host: str, port: int, free: int) -> None:
        self.host, self.port, self.free = host, port, free
        super().__init__(f"port {port} on {host} is already in use; port {free} is free")


def _can_bind(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        # the same option the server's listening socket uses, so a port left in TIME_WAIT
        # by an earlier run counts as free, as it is for the server
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                return False
            raise InputError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
    return True


def free_port(host: str = "127.0.0.1", near: int | None = None) -> int:
    """A port that is free on ``host`` now: the first free one after ``near`` (up to 100
    further), else one the system picks."""
    if near is not None:
        for p in range(near + 1, min(near + 101, 65536)):
            if _can_bind(host, p):
                return p
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def check_port(host: str, port: int) -> None:
    """Raise :class:`PortInUse` (naming a free port) if ``port`` is taken on ``host``."""
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise InputError(f"the port must be an integer from 0 to 65535, got {port!r}")
    if not isinstance(host, str) or not host.strip():
        # an empty host binds every interface (0.0.0.0 and ::), the page open to the
        # network, while the URL printed (http://:8080) said nothing of it
        raise InputError(
            f"the address to listen on is empty ({host!r}), which would listen on every "
            "interface; give 127.0.0.1 (this machine only) or 0.0.0.0 (every interface)"
        )
    free = _can_bind(host, port)  # port 0 too: that checks the host (else the server hung)
    if port != 0 and not free:
        raise PortInUse(host, port, free_port(host, port))
