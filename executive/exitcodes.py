"""Exit codes of every ``chargehand`` command, and how a run's ending maps to one.

The one definition in the project: the CLI, the runner's result and the campaign report use
:class:`ExitCode`. (``perception`` imports nothing of ours; its commands return the same
numbers, which a test checks.)
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """What a ``chargehand`` command's exit status means."""

    SUCCEEDED = 0  #: the mission (or command) succeeded
    FAILED = 1  #: the mission ended in failure; the failing state is named
    INVALID_INPUT = 2  #: invalid input; nothing moved
    PREEMPTED = 3  #: Ctrl-C or SIGTERM: the recovery path ran, then the run stopped
    HARDWARE_FAULT = 4  #: a hardware fault, or the robot could not be made safe


def run_exit_code(outcome: str, *, fault: bool, preempted: bool, failed_first: bool,
                  refused: bool = False, unsafe: bool = False) -> ExitCode:
    """The exit code of a run that ended with the root ``outcome``.

    Args:
        outcome: the root outcome reached (``succeeded``, ``failed``, ``preempted``, ...).
        fault: a hardware fault (or a backend exception) ended the run.
        preempted: a preemption (Ctrl-C, SIGTERM, hard stop) was requested.
        failed_first: a state failed before the preemption was requested: the failure came
            first, so the run counts as failed.
        refused: the robot refused a command during the run (a limit violation): the mission
            cannot step over it, whatever its routing.
        unsafe: the robot could not be made safe at the end.
    """
    if fault or unsafe:
        return ExitCode.HARDWARE_FAULT
    if preempted and not failed_first:
        return ExitCode.PREEMPTED
    if outcome == "succeeded" and not refused and not preempted:
        return ExitCode.SUCCEEDED
    return ExitCode.FAILED
