"""Ctrl-C while the package loads its compiled dependencies.

A SIGINT that arrives while a C extension initialises (MuJoCo's bindings, for one) turns
into "ImportError: initialization failed" with a traceback and exit status 1, instead of
an interruption. :class:`deferred_interrupt` holds the signal back while the package is
imported and raises KeyboardInterrupt once the imports are done.
"""

from __future__ import annotations

import signal
import threading

__all__ = ["deferred_interrupt"]


class deferred_interrupt:  # noqa: N801 - used as a context manager, like a function
    """Within the block, a SIGINT is noted instead of raised (only in the main thread and
    only while Python's own handler is installed); on a clean exit the noted interrupt is
    raised as KeyboardInterrupt."""

    def __init__(self) -> None:
        self._previous = None
        self._noted = False

    def _note(self, signum, frame) -> None:  # noqa: ARG002 - the signal handler signature
        self._noted = True

    def __enter__(self) -> deferred_interrupt:
        if threading.current_thread() is threading.main_thread() and (
            signal.getsignal(signal.SIGINT) is signal.default_int_handler
        ):
            self._previous = signal.signal(signal.SIGINT, self._note)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if self._noted and exc_type is None:
            raise KeyboardInterrupt
