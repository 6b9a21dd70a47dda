"""Every exit path of a run: a fall ends it; termination signals become a clean stop that keeps
the partial log.

A run falls (:func:`has_fallen`, the one fall test of every loop backend: ``scalf run``, the
MPC recorder, ``scalf cosim``) when, after a tick, the trunk centre is below
:data:`FALL_HEIGHT_M`, its roll or pitch beyond :data:`FALL_TILT_RAD`, or the trunk box touches
the floor; it reads the plant's ground truth (layout ``signals.TRUTH``), never the controller's.

Python turns Ctrl-C (SIGINT) into ``KeyboardInterrupt``, which the loop already catches (it
stops, keeps the partial log, sets ``reason``); SIGTERM (``kill``, a job scheduler, a CI timeout)
and SIGHUP (the terminal closed) would kill the process on the spot and lose everything.
:class:`TerminationSignals` makes all three raise ``KeyboardInterrupt`` (:class:`Stopped`) and
remembers which one came, so the caller can write ``log.npz`` and ``metrics.json`` with ``"completed": false`` and the
reason, and exit with ``128 + signal number`` (130 for SIGINT, 143 for SIGTERM).
:func:`signals_deferred` holds further signals off while those files are written (so a second
Ctrl-C cannot cut the flush short); they take effect once it is done.

A signal that was ignored when the process started (``nohup`` ignores SIGHUP, a shell's
background job ignores SIGINT) stays ignored. Outside the main thread nothing is installed.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np

from scalf_casadi.signals import TRUTH

FALL_HEIGHT_M = 0.35
"""A trunk centre below this height counts as a fall, m (Scalf-III: half its 0.70 m nominal
height; :func:`fall_height` scales it to another robot's ``controller.height``)."""
FALL_HEIGHT_FRACTION = 0.5
"""A trunk centre below this fraction of the nominal height counts as a fall."""
FALL_TILT_RAD = float(np.deg2rad(45.0))
"""A roll or pitch beyond this counts as a fall, rad."""

_HEIGHT, _ROLL = TRUTH.index("height"), TRUTH.slice("rpy").start
_CONTACT = TRUTH.index("trunk_contact")


def fall_height(nominal_height: float) -> float:
    """Fall height of a robot of nominal trunk height ``nominal_height`` (m), m."""
    return FALL_HEIGHT_FRACTION * nominal_height


def has_fallen(truth, height: float = FALL_HEIGHT_M) -> bool:
    """Whether the robot has fallen, from the ground truth ``truth`` (TRUTH.size,; an array or
    a list of floats in that layout): trunk centre
    below ``height`` (default FALL_HEIGHT_M, Scalf-III's; see :func:`fall_height`), |roll| or
    |pitch| beyond FALL_TILT_RAD, or the trunk on the floor."""
    h, roll, pitch, contact = (truth[_HEIGHT], truth[_ROLL], truth[_ROLL + 1], truth[_CONTACT])
    return bool(h < height or abs(roll) > FALL_TILT_RAD or abs(pitch) > FALL_TILT_RAD
                or contact > 0.5)

SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))
"""The signals handled."""

_REASONS = {"SIGINT": "interrupted (SIGINT)", "SIGTERM": "terminated (SIGTERM)",
            "SIGHUP": "hung up (SIGHUP)"}


class Stopped(KeyboardInterrupt):
    """The ``KeyboardInterrupt`` a handled signal raises; ``signum`` says which (str: the reason)."""

    def __init__(self, signum: int, reason: str) -> None:
        super().__init__(reason)
        self.signum = signum


class TerminationSignals:
    """Context manager: SIGINT, SIGTERM and SIGHUP raise ``KeyboardInterrupt`` inside it.

    Attributes:
        received: the first signal that came (a ``signal.Signals``), or None.
    """

    def __init__(self) -> None:
        self.received: signal.Signals | None = None
        self._previous: dict[int, Any] = {}

    @property
    def reason(self) -> str | None:
        """``interrupted (SIGINT)``, ``terminated (SIGTERM)``, ``hung up (SIGHUP)`` or None."""
        return None if self.received is None else _REASONS[self.received.name]

    @property
    def exit_code(self) -> int:
        """``128 + signal number`` (130 without a signal: a plain ``KeyboardInterrupt``)."""
        return 128 + int(self.received if self.received is not None else signal.SIGINT)

    def _handle(self, signum: int, frame: Any) -> None:
        if self.received is None:
            self.received = signal.Signals(signum)
        raise Stopped(signum, _REASONS[signal.Signals(signum).name])

    def __enter__(self) -> TerminationSignals:
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                previous = signal.getsignal(s)
                if previous is signal.SIG_IGN:
                    continue
                self._previous[s] = previous
                signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, previous in self._previous.items():
            signal.signal(s, previous)
        self._previous.clear()


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP off inside the block; one that came is re-raised after.

    Outside the main thread the block runs unprotected.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    for s, handler in previous.items():
        if handler is not signal.SIG_IGN:
            signal.signal(s, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if pending:
            signal.raise_signal(pending[0])
