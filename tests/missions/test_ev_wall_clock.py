"""The EV charging mission paced by the wall clock (``--realtime``): the camera renders in its
own process and the tag detection runs on the perception worker, so the control loop never
waits for either; the mission must still find the port as precisely and succeed. No timing is
asserted (shared machines); tests/benchmarks/bench_recording.py measures the cycle."""

from __future__ import annotations

import re

import pytest

from tests.executive.helpers import chargehand

pytestmark = [pytest.mark.sim, pytest.mark.realtime]


def test_wall_clock_run_finds_the_port_and_succeeds_with_perception_off_the_loop():
    proc = chargehand("run", "missions/ev_charging.yaml", "--seed", "3", "--realtime", "--rate-hz", "250",
                      "--no-rrd", "--quiet", "--time-budget-s", "120", timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    error_mm = float(re.search(r"port_estimate_error_mm: ([\d.]+)", out).group(1))
    assert error_mm < 1.0, out                   # the fast run's estimate is within 0.3 mm
    assert float(re.search(r"cover_angle_deg: ([\d.]+)", out).group(1)) > 80
    # the longest cycle is no camera frame (100-200 ms rendered in the loop before)
    max_us = int(re.search(r"max (\d+) us over", out).group(1))
    print(f"longest cycle {max_us} us")
