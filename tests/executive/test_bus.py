"""Nothing an observer does can stall the loop (issue 13): an observer that sleeps on every
record neither slows the ticks nor loses the events a reader needs; its per-tick data is
dropped and counted once its bounded queue is full; a run's end waits for it only as long as
the bus's close timeout."""

from __future__ import annotations

import threading
import time

from executive.bus import ObserverBus
from executive.observers.base import Observer
from executive.telemetry import Scalars


class Sleepy(Observer):
    """Sleeps ``delay_s`` in every per-tick hook; counts what it was given."""

    def __init__(self, delay_s: float) -> None:
        self.delay_s = delay_s
        self.records = 0
        self.logs: list[str] = []
        self.thread = ""

    def on_record(self, record, tick, time_s):  # type annotations as in Observer
        self.thread = threading.current_thread().name
        time.sleep(self.delay_s)
        self.records += 1

    def on_log(self, level, text, state, tick, time_s):
        self.logs.append(text)


def test_a_sleeping_observer_does_not_hold_up_the_caller_and_keeps_every_event():
    slow = Sleepy(delay_s=0.05)
    bus = ObserverBus([slow], queue_rows=100)
    record = Scalars("plots/x", [1.0])
    for tick in range(1000):  # 1000 records: 50 s of the observer's time if the caller waited
        bus.record(record, tick, tick * 0.002)
        if tick % 100 == 0:
            bus.log("info", f"tick {tick}", "", tick, tick * 0.002)
    handed_over = slow.records  # the caller is done; the observer has seen a few at most
    late = bus.close(timeout_s=0.5)
    assert handed_over < 20, handed_over
    assert bus.dropped >= 1000 - 100 - 20  # the queue held 100; the rest was dropped and counted
    assert late and "Sleepy" in late[0]  # the close did not wait for it beyond its timeout
    assert slow.thread.startswith("observer-")  # it ran on its own thread, never the caller's


def test_events_are_delivered_in_order_even_when_per_tick_data_is_dropped():
    slow = Sleepy(delay_s=0.01)
    bus = ObserverBus([slow], queue_rows=5)
    for tick in range(200):
        bus.record(Scalars("plots/x", [float(tick)]), tick, 0.0)
        if tick % 20 == 0:
            bus.log("info", f"event {tick}", "", tick, 0.0)
    assert bus.close(timeout_s=30) == []
    assert slow.logs == [f"event {t}" for t in range(0, 200, 20)]
    assert slow.records + bus.dropped == 200 and bus.dropped > 0
