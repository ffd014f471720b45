"""``chargehand`` subcommands provided by perception (entry-point group ``chargehand.commands``).

- ``locate-tag``: :class:`LocateTagCommand`
- ``calibrate`` (``camera`` | ``hand-eye``): :class:`CalibrateCommand`
- ``train-contact``: :class:`TrainContactCommand`

Each is a class with ``name``, ``help``, ``description``, ``configure(parser)`` and
``run(args) -> int`` (0 ok, 1 operation failed, 2 invalid input). Image/pose and training-data
sources are methods (``collect``) that a subclass can override, e.g. to take them from the
simulated cell.
"""

from perception.cli.calibrate import CalibrateCommand, CollectedViews
from perception.cli.common import EXIT_FAILED, EXIT_INVALID, EXIT_OK
from perception.cli.locate_tag import LocateTagCommand
from perception.cli.train_contact import TrainContactCommand

__all__ = [
    "EXIT_FAILED",
    "EXIT_INVALID",
    "EXIT_OK",
    "CalibrateCommand",
    "CollectedViews",
    "LocateTagCommand",
    "TrainContactCommand",
]
