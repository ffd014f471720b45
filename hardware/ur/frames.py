"""The command channel: fixed-size frames of int32 the PC sends to the control script.

The control script (``control.urscript``) connects back to the PC (the "reverse socket", as
in UR's own client library) and reads one frame per control cycle with
``socket_read_binary_integer(30, ...)``. A frame is 30 big-endian int32 (URScript reads at most 30 at once):

====== ==========================================================================
index  meaning
====== ==========================================================================
0      read timeout for the *next* frame, ms (the robot brakes if none arrives)
1      sequence number of the command (the script acts once per new number)
2      mode (:class:`Mode`)
3-29   27 parameters, fixed point: value * 1 000 000 (:data:`SCALE`); unused ones 0
====== ==========================================================================

Each mode has one fixed form (:data:`FORMS`: how many parameters and their range). Frames are
built only by :func:`encode`, which refuses anything else (non-finite numbers, values out of
range, a wrong count), and :func:`decode` checks a frame against the same forms: the tests feed
arbitrary input through every driver call and decode what went on the wire.
"""

from __future__ import annotations

import enum
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

from hardware.errors import LimitViolation

N_INTS = 30
N_PARAMS = N_INTS - 3
SCALE = 1_000_000
FRAME = struct.Struct(f">{N_INTS}i")
_INT32_MAX = 2**31 - 1
#: largest magnitude a parameter may have (fits int32 after scaling, with margin)
MAX_PARAM = 2000.0


class Mode(enum.IntEnum):
    """What a frame asks the control script to do."""

    IDLE = 0  #: keepalive: nothing new
    MOVEJ = 1  #: q[6] rad, a rad/s^2, v rad/s
    MOVEL = 2  #: pose[6] (x, y, z m, rotation vector rad), a m/s^2, v m/s, guard N (0 = none)
    SPEEDL = 3  #: twist[6] m/s, rad/s in base, a m/s^2, guard N (0 = none)
    SERVOJ = 4  #: q[6] rad, lookahead_time s, gain
    STOP = 5  #: a m/s^2 (linear), a rad/s^2 (joint)
    FORCE_MODE = 6  #: task frame[6], selection[6], wrench[6], type, limits[6]
    END_FORCE_MODE = 7
    ZERO_FT = 8
    FREEDRIVE = 9  #: on (1) / off (0)
    SET_TCP = 10  #: pose[6] of the TCP in the flange
    SET_PAYLOAD = 11  #: mass kg, cog[3] m
    END = 12  #: end the control script (clean shutdown)


@dataclass(frozen=True)
class Form:
    """The fixed form of one mode: ``count`` parameters, each within ``bounds[i]``."""

    count: int
    bounds: tuple[tuple[float, float], ...]


def _b(*spans: tuple[float, float, int]) -> tuple[tuple[float, float], ...]:
    out: list[tuple[float, float]] = []
    for lo, hi, n in spans:
        out += [(lo, hi)] * n
    return tuple(out)


_POS = (-5.0, 5.0, 3)  # metres
_ROT = (-4 * math.pi, 4 * math.pi, 3)  # rotation vector / joint angles, rad
FORMS: dict[Mode, Form] = {
    Mode.IDLE: Form(0, ()),
    Mode.MOVEJ: Form(8, _b((-2 * math.pi, 2 * math.pi, 6), (1e-4, 40.0, 1), (1e-4, 6.3, 1))),
    Mode.MOVEL: Form(9, _b(_POS, _ROT, (1e-4, 10.0, 1), (1e-4, 3.0, 1), (0.0, 1000.0, 1))),
    Mode.SPEEDL: Form(8, _b((-3.0, 3.0, 3), (-6.3, 6.3, 3), (1e-4, 10.0, 1), (0.0, 1000.0, 1))),
    Mode.SERVOJ: Form(8, _b((-2 * math.pi, 2 * math.pi, 6), (0.03, 0.2, 1), (100.0, 2000.0, 1))),
    Mode.STOP: Form(2, _b((1e-3, 20.0, 1), (1e-3, 40.0, 1))),
    Mode.FORCE_MODE: Form(25, _b(_POS, _ROT, (0.0, 1.0, 6), (-500.0, 500.0, 3), (-50.0, 50.0, 3),
                                 (1.0, 3.0, 1), (0.0, 3.0, 6))),
    Mode.END_FORCE_MODE: Form(0, ()),
    Mode.ZERO_FT: Form(0, ()),
    Mode.FREEDRIVE: Form(1, ((0.0, 1.0),)),
    Mode.SET_TCP: Form(6, _b((-1.0, 1.0, 3), _ROT)),
    Mode.SET_PAYLOAD: Form(4, _b((0.0, 35.0, 1), (-1.0, 1.0, 3))),
    Mode.END: Form(0, ()),
}


@dataclass(frozen=True)
class Frame:
    """A decoded frame: read timeout (ms), sequence number, mode and parameters."""

    timeout_ms: int
    seq: int
    mode: Mode
    params: tuple[float, ...]


def encode(timeout_ms: int, seq: int, mode: Mode, params: Sequence[float] = ()) -> bytes:
    """Build a frame of the fixed form of ``mode``. Raises LimitViolation (nothing is sent)
    for a wrong parameter count, a non-finite value or one outside the form's range."""
    if not isinstance(mode, Mode):
        raise LimitViolation(f"expected a command mode, got {mode!r}")
    form = FORMS[mode]
    values = [float(v) for v in params]
    if len(values) != form.count:
        raise LimitViolation(f"{mode.name}: expected {form.count} numbers, got {len(values)}")
    for i, (v, (lo, hi)) in enumerate(zip(values, form.bounds, strict=True)):
        if not math.isfinite(v) or not lo <= v <= hi:
            raise LimitViolation(f"{mode.name}: parameter {i} must be a finite number in "
                                 f"[{lo:g}, {hi:g}], got {v!r}")
    if not 1 <= timeout_ms <= 60_000 or not 0 <= seq < _INT32_MAX:
        raise LimitViolation(f"frame header out of range: timeout {timeout_ms} ms, seq {seq}")
    ints = [int(timeout_ms), int(seq), int(mode)] + [round(v * SCALE) for v in values]
    ints += [0] * (N_INTS - len(ints))
    return FRAME.pack(*ints)


def decode(data: bytes) -> Frame:
    """Parse and check one frame (the inverse of :func:`encode`). Raises ValueError when it is
    not exactly one of the fixed forms."""
    if len(data) != FRAME.size:
        raise ValueError(f"expected a {FRAME.size}-byte frame, got {len(data)} bytes")
    ints = FRAME.unpack(data)
    timeout_ms, seq, raw_mode = ints[0], ints[1], ints[2]
    try:
        mode = Mode(raw_mode)
    except ValueError:
        raise ValueError(f"unknown mode {raw_mode}") from None
    form = FORMS[mode]
    params = tuple(v / SCALE for v in ints[3:3 + form.count])
    if any(ints[3 + form.count:]):
        raise ValueError(f"{mode.name}: parameters beyond the first {form.count} must be 0")
    for i, (v, (lo, hi)) in enumerate(zip(params, form.bounds, strict=True)):
        if not lo - 1e-6 <= v <= hi + 1e-6:
            raise ValueError(f"{mode.name}: parameter {i} = {v} outside [{lo:g}, {hi:g}]")
    if not 1 <= timeout_ms <= 60_000 or seq < 0:
        raise ValueError(f"bad header: timeout {timeout_ms} ms, seq {seq}")
    return Frame(timeout_ms, seq, mode, params)
