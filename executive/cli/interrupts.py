"""SIGINT (Ctrl-C) and SIGTERM for ``chargehand`` commands, from start-up to exit.

The console script installs the handlers before it imports anything else, and they stay
installed until the process exits, so no signal at any moment gives a traceback or a death by
signal. A handler only counts the signal (and writes one line with ``os.write``, which is safe
in a handler); what happens depends on where the command is:

- before a run exists (loading, checking, starting the backend), the command stops at its next
  safe point, before anything moves, with exit code 3;
- during a run, the first signal preempts it through the mission's recovery path and the second
  stops the robot hard (see :class:`executive.runner.Runner`);
- after the run (closing the recording), the exit code becomes 3 unless a failure (1) or a
  hardware fault (4) came first.

This module imports nothing heavy: it is loaded while the interpreter starts.
"""

from __future__ import annotations

import os
import signal
from types import FrameType
from typing import Any, Protocol


class _Preemptible(Protocol):
    def preempt(self) -> None: ...
    def hard_stop(self) -> None: ...


class Interrupted(Exception):
    """Raised at a safe point when a signal arrived before anything moved."""


class Interrupts:
    """Counts SIGINT/SIGTERM and forwards them to the attached run."""

    def __init__(self) -> None:
        self.count = 0
        self.last_signal = 0
        self._target: _Preemptible | None = None
        self._installed = False

    def install(self) -> None:
        """Install the handlers (idempotent). Only from the main thread. A signal the parent
        process set to be ignored (a background job's SIGINT, ``nohup``) stays ignored."""
        if self._installed:
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) is not signal.SIG_IGN:
                signal.signal(sig, self._handle)
        self._installed = True

    def finish(self) -> None:
        """The command is over: ignore SIGINT/SIGTERM from now to the process's exit (a signal
        that arrived before this still counts in :func:`final_exit_code`)."""
        if not self._installed:
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) == self._handle:
                signal.signal(sig, signal.SIG_IGN)

    @property
    def installed(self) -> bool:
        return self._installed

    @property
    def interrupted(self) -> bool:
        return self.count > 0

    def check(self, where: str) -> None:
        """Raise :class:`Interrupted` if a signal has arrived (``where``: what was going on)."""
        if self.count:
            raise Interrupted(f"interrupted by {signal.Signals(self.last_signal).name} {where}; nothing moved")

    def attach(self, target: _Preemptible | None) -> None:
        """Forward signals to ``target`` (a run) from now on; a signal that arrived while no
        run was attached preempts it at once."""
        self._target = target
        if target is not None and self.count:
            target.preempt()
            if self.count > 1:
                target.hard_stop()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        self.last_signal = signum
        target = self._target
        name = signal.Signals(signum).name
        if target is None:
            _say(f"\nchargehand: {name}: stopping\n")
        elif self.count == 1:
            _say(f"\nchargehand: {name}: preempting (recovery path); send it again to stop hard\n")
            target.preempt()
        else:
            _say(f"\nchargehand: {name}: hard stop\n")
            target.hard_stop()


def _say(text: str) -> None:
    try:
        os.write(2, text.encode())
    except OSError:
        pass


INTERRUPTS = Interrupts()
"""The process's one instance (installed by :mod:`executive.cli.entry`)."""


def final_exit_code(code: int, interrupts: Any = INTERRUPTS) -> int:
    """``code``, or 3 when a signal arrived and nothing worse (1 failed first, 2 invalid input,
    4 hardware fault) is to be reported."""
    if interrupts.interrupted and code == 0:
        return 3
    return code
