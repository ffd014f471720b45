"""``skills.common.perceive``: perception work inside the tick as fast as possible (the future
is done at once: deterministic), on the perception worker on a wall-clock run."""

from __future__ import annotations

import threading
from types import SimpleNamespace
from typing import Any

import pytest

from skills.common import perceive


def _ctx(realtime: bool) -> Any:
    return SimpleNamespace(realtime=realtime)


def test_as_fast_as_possible_the_work_runs_in_the_call():
    future = perceive(_ctx(False), lambda a, b: (a + b, threading.get_ident()), 2, 3)
    assert future.done()
    assert future.result() == (5, threading.get_ident())


def test_as_fast_as_possible_an_error_is_raised_by_result_as_if_in_the_tick():
    def fails() -> None:
        raise ValueError("no tag")

    future = perceive(_ctx(False), fails)
    assert future.done()
    with pytest.raises(ValueError, match="no tag"):
        future.result()


def test_on_the_wall_clock_the_work_runs_on_the_worker_while_the_tick_returns():
    release = threading.Event()

    def slow() -> int:
        release.wait(10.0)
        return threading.get_ident()

    future = perceive(_ctx(True), slow)
    assert not future.done()                     # the tick returned; later ticks poll done()
    release.set()
    assert future.result(timeout=10.0) != threading.get_ident()
