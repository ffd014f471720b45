"""Suite-wide set-up.

The Ctrl-C tests send SIGINT to ``chargehand`` processes, which honour an inherited "ignore
SIGINT" (what ``nohup`` or a background job asks for, see :mod:`executive.cli.interrupts`). A
suite started in the background of a script (``.ci/run &``) inherits SIGINT ignored and would
hand that on to every process it starts: give this process Python's usual handler, so children
start with the default action, as from a terminal.
"""

from __future__ import annotations

import signal

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
