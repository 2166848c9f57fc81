"""Signals that stop a run: Ctrl-C (SIGINT), SIGTERM and SIGHUP, never lost.

- :class:`deferred_interrupt`: a SIGINT that arrives while a C extension initialises
  (MuJoCo's bindings, for one) turns into "ImportError: initialization failed" with a
  traceback and exit status 1, instead of an interruption. The package's imports (each
  public name on first use, :mod:`planner._lazy`, and a command's module in the CLI) run
  inside this block, which notes the signal and raises KeyboardInterrupt once they are
  done.
- :class:`deferred_signals`: the same for a few statements that must not be cut in two
  (a temporary file created and its name kept, so that it is removed whatever happens).
- :class:`stop_signals`: what the ``planner`` command runs inside: SIGTERM and SIGHUP raise
  :class:`Terminated` (so ``finally`` blocks run and temporary files go), exit status
  128 + the signal number (143, 129); every stop signal is recorded, so that a stop a
  library turns into its own error (CasADi's RuntimeError for a Ctrl-C inside IPOPT), or
  one Python swallows because it was raised inside a ``__del__`` method (llvmlite's and
  numba's finalisers dispose of compiled types there, "Exception ignored in ..."), still
  ends the run as stopped instead of with a traceback or exit status 0.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

try:  # the C functions under ``signal``: the module's wrappers turn every number and
    # handler into an enum and back, five times the cost (the held kernel calls of one
    # ``solve_ik`` swapped handlers 24 times, about 0.1 ms)
    from _signal import signal as _set_handler
except ImportError:  # pragma: no cover - CPython has it
    _set_handler = signal.signal

__all__ = [
    "Terminated",
    "deferred_interrupt",
    "deferred_signals",
    "exit_status",
    "stop_signals",
]

_STOP_SIGNALS = tuple(
    s
    for s in (signal.SIGINT, getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
    if s is not None
)


class Terminated(BaseException):
    """The process was asked to stop by SIGTERM or SIGHUP (a BaseException, like
    KeyboardInterrupt, so that ``except Exception`` does not catch it).

    Attributes:
        signum: the signal number.
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_status(self) -> int:
        """128 + the signal number: 143 for SIGTERM, 129 for SIGHUP."""
        return 128 + self.signum


def exit_status(exc: BaseException) -> int:
    """The exit status of a run stopped by ``exc`` (130 for KeyboardInterrupt)."""
    return exc.exit_status if isinstance(exc, Terminated) else 130


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class deferred_signals:  # noqa: N801 - used as a context manager, like a function
    """Within the block, SIGINT, SIGTERM and SIGHUP are noted instead of acted on (only in
    the main thread, where Python runs signal handlers); when the block ends, the first
    noted signal is handed to the handler that was installed before (KeyboardInterrupt for
    Python's own SIGINT handler, :class:`Terminated` under :class:`stop_signals`).

    Args:
        signals: the signals to hold back (default SIGINT, SIGTERM and SIGHUP).
    """

    def __init__(self, signals: tuple[int, ...] = _STOP_SIGNALS) -> None:
        self._signals = signals
        self._previous: dict[int, object] = {}
        self._noted: int | None = None

    def _note(self, signum, frame) -> None:  # noqa: ARG002 - the signal handler signature
        if self._noted is None:
            self._noted = signum

    def _holds(self, signum: int) -> bool:
        return True

    def __enter__(self):
        if _in_main_thread():
            for s in self._signals:
                if self._holds(s):
                    self._previous[s] = _set_handler(s, self._note)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for s, handler in self._previous.items():
            _set_handler(s, handler)  # type: ignore[arg-type]
        noted, self._noted = self._noted, None
        if noted is None or exc_type is not None:
            return
        handler = self._previous.get(noted)
        if handler is signal.default_int_handler:
            raise KeyboardInterrupt
        if callable(handler):
            handler(noted, None)  # raises (Terminated, or what the caller installed)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(noted)  # the default action: the process stops
        # SIG_IGN: ignored, as it would have been


class deferred_interrupt(deferred_signals):  # noqa: N801
    """Within the block, a SIGINT is noted instead of raised (only in the main thread and
    only while Python's own handler is installed); on a clean exit the noted interrupt is
    raised as KeyboardInterrupt."""

    def __init__(self) -> None:
        super().__init__((signal.SIGINT,))

    def _holds(self, signum: int) -> bool:
        return signal.getsignal(signum) is signal.default_int_handler


class stop_signals:  # noqa: N801 - used as a context manager, like a function
    """Within the block SIGINT raises KeyboardInterrupt and SIGTERM and SIGHUP raise
    :class:`Terminated`, and every such signal is recorded: a stop that a library turns
    into its own error (CasADi reports a Ctrl-C inside IPOPT as a RuntimeError), or that
    Python swallows inside a ``__del__`` method, still ends the run as stopped.

    Only handlers that are Python's defaults are replaced (a SIGHUP ignored under
    ``nohup`` stays ignored), and only in the main thread.

    Attributes:
        received: the stop signals received during the block, in order.
        swallowed: the KeyboardInterrupt or Terminated exceptions Python reported as
            "ignored" (raised in a finaliser) during the block; each is raised again in
            the main thread.
    """

    def __init__(self) -> None:
        self._previous: dict[int, object] = {}
        self._hook = None
        self.received: list[int] = []
        self.swallowed: list[BaseException] = []

    def _stop(self, signum, frame) -> None:  # noqa: ARG002 - the signal handler signature
        self.received.append(signum)
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise Terminated(signum)

    def stop(self) -> BaseException | None:
        """The stop that ended the run: the first signal received, as its exception."""
        if not self.received:
            return None
        s = self.received[0]
        return KeyboardInterrupt() if s == signal.SIGINT else Terminated(s)

    def _unraisable(self, info) -> None:
        exc = info.exc_value
        if isinstance(exc, (KeyboardInterrupt, Terminated)):
            self.swallowed.append(exc)
            signum = exc.signum if isinstance(exc, Terminated) else signal.SIGINT
            if not sys.is_finalizing():
                # again, once this hook has returned (a stop raised inside it is reported
                # and dropped too); a timer thread sends it a moment later
                again = threading.Timer(0.01, os.kill, (os.getpid(), signum))
                again.daemon = True
                again.start()
            return
        assert self._hook is not None
        self._hook(info)

    def __enter__(self) -> stop_signals:
        if _in_main_thread():
            for s in _STOP_SIGNALS:
                default = signal.default_int_handler if s == signal.SIGINT else signal.SIG_DFL
                if signal.getsignal(s) is default:
                    self._previous[s] = signal.signal(s, self._stop)
        self._hook = sys.unraisablehook
        sys.unraisablehook = self._unraisable
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)  # type: ignore[arg-type]
        if self._hook is not None:
            sys.unraisablehook = self._hook
