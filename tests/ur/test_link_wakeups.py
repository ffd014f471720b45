"""Which RTDE packages wake the driver's thread: those with news (status, safety, the script's
registers), a wrench near the limits, and at least one per tick (8 ms during a motion, the
heartbeat at rest); ``state()`` still reads the newest package. Unit tests of the link process's
decision on packed packages, and one over real sockets."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest

from hardware.interface import SafetyLimits
from hardware.ur import link_process as lp
from hardware.ur import rtde_types as rt
from hardware.ur.link import CHECKED_SLOT, HEARTBEAT_S, META_SLOTS, MOTION_TICK_S, NEWS, Decoder, LinkSpec, recipe
from hardware.ur.robot import UrRobot
from tests.ur.conftest import driver_config, start_emulator


class _Rtde:
    def __init__(self, types: list[str]) -> None:
        self.types = types


def _loop(raw_wrench: bool = False) -> tuple[Any, list[str], list[str]]:
    names = list(recipe(raw_wrench))
    types = [rt.OUTPUTS[n] if n in rt.OUTPUTS else ("DOUBLE" if "double" in n else "INT32") for n in names]
    spec = LinkSpec("127.0.0.1", 30004, 500.0, tuple(names), "127.0.0.1", 0, 3, 1.0, 20, 1.0, 0)
    meta = [0.0] * META_SLOTS
    loop = lp._Loop(None, _Ticks(), meta, None, spec, _Rtde(types), None, 0)  # type: ignore[arg-type]
    loop.tick_s = HEARTBEAT_S
    loop.watch_force_n, loop.watch_torque_nm = 100.0, 10.0
    return loop, names, types


class _Ticks:
    def fileno(self) -> int:
        return -1


def _package(names: list[str], types: list[str], **values: Any) -> bytes:
    vals = []
    for n, t in zip(names, types, strict=True):
        v = values.get(n, 0.0 if t in ("DOUBLE",) or t.startswith("VECTOR6D") else 0)
        if t == "VECTOR6D" and not isinstance(v, (list, tuple)):
            v = [float(v)] * 6
        vals.append(tuple(v) if t.startswith("VECTOR") else v)
    return rt.struct_of(types).pack(*rt.flatten(types, vals))


def test_news_fields_close_the_recipe_and_decode_back():
    names = list(recipe(raw_wrench=True))
    assert names[-len(NEWS):] == NEWS and "ft_raw_wrench" in names and names[0] == "timestamp"
    _, names, types = _loop(raw_wrench=True)
    data = _package(names, types, timestamp=2.5, actual_q=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], safety_mode=3,
                    output_int_register_24=7, output_double_register_24=12.5, ft_raw_wrench=[1, 2, 3, 4, 5, 6])
    s = Decoder(types, names)(data, 9.0)
    assert s.time_s == 2.5 and s.received_s == 9.0 and s.safety_mode == 3 and s.ack_seq == 7
    assert s.guard_force_n == 12.5 and np.allclose(s.q, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert s.raw_wrench is not None and np.allclose(s.raw_wrench, [1, 2, 3, 4, 5, 6])


def test_at_rest_only_news_a_high_wrench_or_the_heartbeat_wake_the_driver():
    loop, names, types = _loop()
    quiet = _package(names, types, actual_TCP_force=[1.0, 0, 0, 0, 0, 0])
    assert loop._wakes_driver(quiet, 10.0)  # first package: news (nothing seen yet)
    # the same status, a small wrench, 2 ms later: asleep
    assert not loop._wakes_driver(quiet, 10.002)
    assert not loop._wakes_driver(_package(names, types, actual_TCP_force=[60.0, 0, 0, 0, 0, 0]), 10.004)
    # a safety change (protective stop): at once
    assert loop._wakes_driver(_package(names, types, safety_mode=3), 10.006)
    assert loop._wakes_driver(quiet, 10.008)  # and its end
    # |F| over the watch level (100 N), in any direction; |M| over 10 N m
    assert loop._wakes_driver(_package(names, types, actual_TCP_force=[0, -80.0, 70.0, 0, 0, 0]), 10.010)
    assert loop._wakes_driver(_package(names, types, actual_TCP_force=[0, 0, 0, 8.0, 0, -8.0]), 10.012)
    assert not loop._wakes_driver(quiet, 10.014)
    # the script acknowledging a command (register 24)
    assert loop._wakes_driver(_package(names, types, output_int_register_24=5), 10.016)
    # nothing new for the heartbeat period: a heartbeat
    same = _package(names, types, output_int_register_24=5)
    assert not loop._wakes_driver(same, 10.018)
    assert loop._wakes_driver(same, 10.0161 + HEARTBEAT_S)
    loop.tick_s = MOTION_TICK_S  # a motion runs: one package in five at 500 Hz, and every high wrench
    t0 = 10.2
    woke = [loop._wakes_driver(same, t0 + 0.002 * i) for i in range(1, 41)]
    assert 8 <= sum(woke) <= 11, woke
    assert loop._wakes_driver(_package(names, types, output_int_register_24=5,
                                       actual_TCP_force=[95.0, 0, 45.0, 0, 0, 0]), t0 + 0.083)
    loop.tick_s = 0.0  # every package (an external F/T sensor)
    assert all(loop._wakes_driver(same, t0 + 0.1 + 0.002 * i) for i in range(5))


def test_no_timed_wake_up_while_a_reader_keeps_the_checks_fresh():
    """During a motion the checks must run at least every MOTION_TICK_S: a reader's state()
    (refresh, which runs the hook) counts, so the link thread is not woken for it as well."""
    loop, names, types = _loop()
    loop.tick_s = MOTION_TICK_S
    same = _package(names, types, output_int_register_24=5)
    assert loop._wakes_driver(same, 20.0)  # news
    woke = []
    for i in range(1, 41):  # 80 ms at 500 Hz; a reader at 125 Hz checks every 4th package
        now = 20.0 + 0.002 * i
        if i % 4 == 0:
            loop.meta[CHECKED_SLOT] = now  # the reader's state() took this package
        woke.append(loop._wakes_driver(same, now))
    assert sum(woke) == 0, woke
    # the reader stops: timed wake-ups again, the first one MOTION_TICK_S after its last check
    # (the 5th package at 500 Hz)
    later = [loop._wakes_driver(same, 20.08 + 0.002 * i) for i in range(1, 6)]
    assert later == [False, False, False, False, True], later
    # news still wakes at once, however fresh the reader keeps the checks
    loop.meta[CHECKED_SLOT] = 20.09
    assert loop._wakes_driver(_package(names, types, output_int_register_24=6), 20.091)


@pytest.mark.sim
@pytest.mark.realtime
def test_at_rest_the_driver_wakes_rarely_yet_reads_the_newest_state():
    emu = start_emulator("--frequency", "500")
    robot = UrRobot(driver_config(emu), SafetyLimits())
    try:
        robot.connect()
        time.sleep(0.3)
        calls: list[float] = []
        link = robot.session.link
        assert link is not None
        hook = link.hook

        def counting(s: Any) -> Any:
            calls.append(s.time_s)
            return hook(s)

        link.hook = counting
        times = []
        packets0 = link.health.packets
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.0:
            times.append(robot.state().time_s)
            time.sleep(0.008)
        window = time.monotonic() - t0
        woken = len(calls) - len(times)  # the hook also runs for the packages state() read
        # 500 packages a second; at rest the link thread sees the 10 Hz heartbeat, not all of them
        assert woken < 0.3 * 500 * window, (woken, window)
        # every state() read a package newer than the last (the controller clock advances 8 ms)
        steps = np.diff(times)
        assert (steps > 0).mean() > 0.9, steps
        assert calls == sorted(calls)  # the hook sees packages in order, each once
        assert len(set(calls)) == len(calls)
        # the link's health (the recording's plots/link series) stays current with a reader
        # alone keeping the checks fresh: ~500 packages counted in the second
        assert link.health.packets - packets0 > 0.8 * 500 * window, (link.health.packets - packets0, window)
    finally:
        robot.close()
        emu.stop()
