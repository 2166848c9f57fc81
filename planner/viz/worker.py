"""The page's background work: answering the newest request, and the reachability map.

:class:`Solver` is one thread that keeps only the newest request: it runs
:func:`planner.viz.state.solve_view` and hands the state over to be drawn, then, if no
newer request is waiting, :func:`planner.viz.state.judge_view` and hands the verdict over.
:class:`MapWorker` computes :func:`planner.viz.reach.reach_section` on a thread per request,
each new request cancelling the one before. Neither touches the page: they call back.

The units warnings a solve raises (:class:`planner.model.UnitsWarning`: a target 5 m or
more from the base, millimetres most likely) are collected, not printed (Python prints
each as two lines, with a source line): the solver hands them over with the outcome, for
the page to show and log in one line each.
"""

from __future__ import annotations

import contextlib
import threading
import time
import warnings
from collections.abc import Callable, Iterator

from planner.errors import PlannerError
from planner.model import Robot
from planner.viz.reach import ReachSection, reach_section
from planner.viz.state import ViewRequest, ViewState, judge_view, solve_view

__all__ = ["MapWorker", "Solver", "units_warnings"]

_WARNINGS_LOCK = threading.Lock()
"""``warnings.catch_warnings`` swaps process-wide state: one collector at a time."""


@contextlib.contextmanager
def units_warnings(notes: list[str]) -> Iterator[list[str]]:
    """Within the block, append the text of every :class:`~planner.model.UnitsWarning`
    to ``notes`` (on one line, once each) instead of printing it; other warnings are
    issued again as they came, after the block."""
    from planner.model import UnitsWarning

    with _WARNINGS_LOCK:
        caught: list[warnings.WarningMessage] = []
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", UnitsWarning)
                yield notes
        finally:
            for w in caught:
                if issubclass(w.category, UnitsWarning):
                    text = " ".join(str(w.message).split())
                    if text not in notes:
                        notes.append(text)
                else:
                    warnings.warn_explicit(
                        w.message, w.category, w.filename, w.lineno, source=w.source
                    )


class Solver:
    """One worker thread answering the newest request (older waiting ones are dropped).

    Args:
        on_solved: called with the IK's state and the request's number, to draw it.
        on_judged: called with the state and its verdict, when no newer request waits.
        on_outcome: called with None when a request was answered, with the message when
            it failed (a planner error's message; another exception's type and message),
            and the request's units warnings (a tuple of one-line texts, maybe empty).

    Attributes:
        submitted: how many requests have been made.
        update_times_s: per answer, the time [s] to solve it and draw it.
    """

    def __init__(
        self,
        on_solved: Callable[[ViewState, int], None],
        on_judged: Callable[[ViewState], None],
        on_outcome: Callable[[str | None, tuple[str, ...]], None],
    ) -> None:
        self._on_solved, self._on_judged, self._on_outcome = on_solved, on_judged, on_outcome
        self._cv = threading.Condition()
        self._pending: tuple[int, Robot, ViewRequest] | None = None
        self._busy = False
        self._stopping = False
        self.submitted = 0
        self.update_times_s: list[float] = []
        self._thread = threading.Thread(target=self._work, name="planner-viz", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def submit(self, robot: Robot, request: ViewRequest) -> None:
        """Queue ``request`` for ``robot`` in place of any request still waiting."""
        with self._cv:
            self.submitted += 1
            self._pending = (self.submitted, robot, request)
            self._cv.notify_all()

    def wait_idle(self, timeout: float = 120.0) -> None:
        """Wait until every request has been answered."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while self._pending is not None or self._busy:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"planner viz: no answer within {timeout:g} s")
                self._cv.wait(left)

    def stop(self, timeout: float = 10.0) -> None:
        """Let the thread end (after the answer it is working on) and wait for it."""
        with self._cv:
            self._stopping = True
            self._cv.notify_all()
        self._thread.join(timeout=timeout)

    def _newer(self) -> bool:
        with self._cv:
            return self._pending is not None

    def _work(self) -> None:
        while True:
            with self._cv:
                while self._pending is None and not self._stopping:
                    self._cv.wait()
                if self._stopping:
                    return
                item = self._pending
                self._pending = None
                if item is None:
                    continue
                seq, robot, req = item
                self._busy = True
            notes: list[str] = []
            try:
                t0 = time.perf_counter()
                with units_warnings(notes):
                    state = solve_view(robot, req)
                self._on_solved(state, seq)
                self.update_times_s.append(time.perf_counter() - t0)
                if not self._newer():
                    with units_warnings(notes):
                        state = judge_view(robot, state)
                    if not self._newer():
                        self._on_judged(state)
                self._on_outcome(None, tuple(notes))
            except PlannerError as exc:
                self._on_outcome(str(exc), tuple(notes))
            except Exception as exc:  # keep the page alive; say what failed
                self._on_outcome(f"{type(exc).__name__}: {exc}", tuple(notes))
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()


class MapWorker:
    """The reachability map of the state shown, one request at a time.

    A request is numbered by :meth:`begin` (which cancels the one before), then either
    computed (:meth:`compute`) or answered with no map (:meth:`clear`).

    Args:
        on_map: called with the section and the tolerance [deg] to draw it (not when the
            request was cancelled meanwhile).
        on_failure: called with a one-line message when the section failed.
    """

    def __init__(
        self,
        on_map: Callable[[ReachSection, float], None],
        on_failure: Callable[[str], None],
    ) -> None:
        self._on_map, self._on_failure = on_map, on_failure
        self._lock = threading.Lock()
        self._gen = 0
        self._gen_done = 0
        self._section: ReachSection | None = None

    def begin(self) -> int:
        """A new request's number; the request computing now stops."""
        with self._lock:
            self._gen += 1
            return self._gen

    def cancel(self) -> None:
        """Stop the request computing now."""
        with self._lock:
            self._gen += 1

    def clear(self, gen: int) -> None:
        """Answer request ``gen`` with no map."""
        with self._lock:
            self._section, self._gen_done = None, gen

    def compute(self, gen: int, robot: Robot, approach, T_base_plane, tol_deg: float) -> None:
        """Compute request ``gen`` on a thread of its own: the section of ``approach`` over
        the arm plane ``T_base_plane`` (see :func:`planner.viz.reach.reach_section`)."""
        threading.Thread(
            target=self._compute,
            args=(gen, robot, approach, T_base_plane, tol_deg),
            daemon=True,
        ).start()

    def _compute(self, gen: int, robot: Robot, approach, T_base_plane, tol_deg: float) -> None:
        def cancelled() -> bool:
            return self._gen != gen

        try:
            sec = reach_section(robot, approach, T_base_plane, cancelled=cancelled)
        except PlannerError as exc:
            self._on_failure(f"map failed: {exc}")
            return
        if sec is None or cancelled():
            return
        self._on_map(sec, tol_deg)
        with self._lock:
            if gen == self._gen:
                self._section, self._gen_done = sec, gen

    def wait(self, timeout: float = 120.0) -> ReachSection | None:
        """Wait for the newest request's map (None: answered with no map)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if self._gen_done == self._gen:
                    return self._section
            time.sleep(0.01)
        raise TimeoutError(f"planner viz: no map within {timeout:g} s")
