"""Executive overhead per tick and transition latency, against py_trees in the same process.

A 52-state, 4-level mission (root -> 4 sequences -> 3 sequences each -> 3 no-op skills each)
runs at 500 Hz on a backend that does nothing, so every microsecond measured is the
executive's. The same tree is built in py_trees (memory sequences, no-op leaves) and ticked
the same number of times. Printed as ratios (these machines are noisy); targets: median tick
ratio <= 1, p99 <= 1 ms, transition latency (skill done -> next skill started) <= 0.5 ms.
A transition that ends three nested sequences at once (three ``done.state`` events) costs
~0.5 ms; single transitions ~0.15 ms; p99 shows the machine's scheduling noise.

Run: ``python tests/benchmarks/bench_executive.py [--quick]`` (or ``make bench``); ``--quick``
(the test suite's mode): one warm-up and one measured run of each instead of 2 and 5.
"""

from __future__ import annotations

import gc
import statistics
import sys
import time
from typing import Any

import py_trees

from executive.load import load_mission_text
from executive.params import param
from executive.registry import Registry
from executive.runner import Runner
from executive.skill import RUNNING, Done, Skill, SkillContext, SkillParams, Status

TICKS_PER_LEAF = 20
REPEATS = 5
LATENCIES_NS: list[int] = []
_DONE_AT = [0]


class NoopParams(SkillParams):
    n: int = param(TICKS_PER_LEAF, ge=1, doc="ticks before finishing")


class Noop(Skill[NoopParams]):
    """Do nothing for n ticks."""

    name = "noop"
    Params = NoopParams

    def start(self, ctx: SkillContext) -> None:
        if _DONE_AT[0]:
            LATENCIES_NS.append(time.perf_counter_ns() - _DONE_AT[0])
            _DONE_AT[0] = 0
        self.i = 0

    def tick(self, ctx: SkillContext) -> Status:
        self.i += 1
        if self.i >= self.params.n:
            _DONE_AT[0] = time.perf_counter_ns()
            return Done("succeeded")
        return RUNNING


class NullBackend:
    robot = None
    realtime = False

    def step(self, dt_s: float) -> None: ...
    def fault(self) -> None: return None
    def safe_stop(self) -> None: ...
    def telemetry(self, tick: int) -> tuple[()]: return ()
    def static_telemetry(self) -> tuple[()]: return ()
    def summary(self) -> dict[str, Any]: return {}
    def close(self) -> None: ...


def mission_yaml(a: int = 4, b: int = 3, c: int = 3) -> str:
    lines = ["name: bench", "version: 1", "robot: {backend: mock, rate_hz: 500}", "root:",
             "  outcomes: [succeeded, failed]", "  states:"]
    for i in range(a):
        nxt = f"a{i + 1}" if i + 1 < a else "succeeded"
        lines += [f"    a{i}:", f"      on: {{succeeded: {nxt}}}", "      outcomes: [succeeded, failed]", "      states:"]
        for j in range(b):
            nxt_b = f"b{j + 1}" if j + 1 < b else "succeeded"
            lines += [f"        b{j}:", f"          on: {{succeeded: {nxt_b}}}", "          outcomes: [succeeded, failed]",
                      "          states:"]
            for k in range(c):
                nxt_c = f"c{k + 1}" if k + 1 < c else "succeeded"
                lines.append(f"            c{k}: {{skill: noop, on: {{succeeded: {nxt_c}}}}}")
    return "\n".join(lines) + "\n"


def chargehand_ticks() -> tuple[list[int], int]:
    reg: Registry[Any] = Registry("chargehand.skills")
    reg.add("noop", Noop)
    mission = load_mission_text(mission_yaml(), "bench.yaml", reg)
    states = sum(1 for _ in mission.root.walk()) - 1
    runner = Runner(mission, NullBackend(), rate_hz=500)
    runner.start()
    LATENCIES_NS.clear()
    _DONE_AT[0] = 0
    samples = []
    gc.disable()
    try:
        while not runner.finished:
            t0 = time.perf_counter_ns()
            runner.step()
            samples.append(time.perf_counter_ns() - t0)
    finally:
        gc.enable()
    assert runner.result is not None and runner.result.outcome == "succeeded"
    return samples, states


class PtNoop(py_trees.behaviour.Behaviour):
    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.i = 0

    def initialise(self) -> None:
        self.i = 0

    def update(self) -> py_trees.common.Status:
        self.i += 1
        return py_trees.common.Status.SUCCESS if self.i >= TICKS_PER_LEAF else py_trees.common.Status.RUNNING


def py_trees_ticks(a: int = 4, b: int = 3, c: int = 3) -> tuple[list[int], int]:
    root = py_trees.composites.Sequence("root", memory=True)
    nodes = 1
    for i in range(a):
        sa = py_trees.composites.Sequence(f"a{i}", memory=True)
        root.add_child(sa)
        nodes += 1
        for j in range(b):
            sb = py_trees.composites.Sequence(f"b{j}", memory=True)
            sa.add_child(sb)
            nodes += 1
            for k in range(c):
                sb.add_child(PtNoop(f"c{k}"))
                nodes += 1
    samples = []
    gc.disable()
    try:
        while root.status != py_trees.common.Status.SUCCESS:
            t0 = time.perf_counter_ns()
            root.tick_once()
            samples.append(time.perf_counter_ns() - t0)
    finally:
        gc.enable()
    return samples, nodes


def _p(samples: list[int], q: float) -> float:
    s = sorted(samples)
    return s[min(len(s) - 1, int(q * len(s)))] / 1000.0


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    """Run the benchmark (``quick``: 1 warm-up and 1 measured run), print a table, return rows
    (name, value, target)."""
    repeats = 1 if quick else REPEATS
    for _ in range(1 if quick else 2):  # warm up both
        chargehand_ticks()
        py_trees_ticks()
    ours, theirs, latencies = [], [], []
    for _ in range(repeats):  # interleaved, so both see the same machine load
        samples, states = chargehand_ticks()
        ours += samples
        latencies += LATENCIES_NS
        samples, nodes = py_trees_ticks()
        theirs += samples
    med_ours, med_theirs = statistics.median(ours) / 1000, statistics.median(theirs) / 1000
    rows = [
        ("executive tick median / py_trees tick median",
         f"{med_ours / med_theirs:.2f} ({med_ours:.1f} us / {med_theirs:.1f} us)", "<= 1"),
        ("executive tick p99", f"{_p(ours, 0.99):.1f} us", "<= 1000 us"),
        ("transition latency median / p90 / p99 (done -> next start)",
         f"{_p(latencies, 0.5):.0f} / {_p(latencies, 0.9):.0f} / {_p(latencies, 0.99):.0f} us", "<= 500 us"),
        ("mission size", f"{states} states, {len(ours)} ticks in {repeats} runs; py_trees {nodes} nodes", ""),
    ]
    print(f"{'executive benchmark':60s} {'value':40s} target")
    for name, value, target in rows:
        print(f"{name:60s} {value:40s} {target}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
