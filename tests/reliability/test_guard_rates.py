"""A force guard holds at every allowed control rate (issue 8, class 1).

Three layers: the load-time check (speed x period x stiffness must fit under the force limit,
else the mission is refused with the numbers), the hardware layer (guards and the force limit
checked at the physics rate whatever the control rate), and the same mission behaving the same
at 1, 5, 25, 125 and 500 Hz (it succeeds, or it is refused at load).
"""

from __future__ import annotations

import numpy as np
import pytest

from executive.errors import MissionError
from executive.load import load_mission, load_mission_text
from executive.registry import load_backends, load_skills
from executive.runner import Runner
from tests.executive.helpers import REPO, chargehand

RATES = (1, 5, 25, 125, 500)
WALL_X_M = 0.55
STIFFNESS_NPM = 20000.0


def _guarded_touch(rate_hz: float, speed_mps: float = 0.02, threshold_n: float = 5.0, limit_n: float = 60.0) -> str:
    return f"""
name: touch_wall
version: 1
robot:
  backend: mock
  rate_hz: {rate_hz}
  settings: {{mock: {{wall: {{point_m: [{WALL_X_M}, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], stiffness_npm: {STIFFNESS_NPM}}}}}}}
limits: {{max_force_n: {limit_n}}}
root:
  outcomes: [succeeded, failed]
  states:
    start: {{skill: move_to_pose, params: {{position_m: [0.50, 0.15, 0.50], speed_mps: 0.1}}, on: {{succeeded: touch}}}}
    touch:
      skill: move_relative
      params: {{offset_m: [0.1, 0, 0], frame: base, speed_mps: {speed_mps}, stop_on_force_n: {threshold_n}}}
      on: {{contact: succeeded, succeeded: failed}}
"""


@pytest.mark.parametrize("rate_hz", RATES)
def test_a_guarded_move_stops_at_its_threshold_at_every_rate(rate_hz: int):
    # at 1 Hz the whole approach and the contact happen inside a few control periods: the
    # guard is the hardware layer's, checked every physics step, so the force at the stop is
    # the threshold plus one physics step and the braking distance against the wall's spring
    mission = load_mission_text(_guarded_touch(rate_hz), "touch.yaml", load_skills(), load_backends())
    backend = load_backends().get("mock")().create(mission.backend_settings, mission.spec.limits, 0)
    result = Runner(mission, backend).run()
    assert result.exit_code == 0, result
    force = float(np.linalg.norm(backend.robot.state().wrench_tcp[:3]))
    v, decel = 0.02, mission.spec.limits.max_tcp_accel_mps2
    bound = 5.0 + STIFFNESS_NPM * (v * 0.001 + v * v / (2 * decel)) + 0.5
    assert 5.0 <= force <= bound, f"{force:.1f} N at {rate_hz} Hz (bound {bound:.1f} N)"
    assert not backend.robot.state().protective_stop


def test_a_guard_too_fast_for_the_contact_is_refused_with_the_numbers():
    with pytest.raises(MissionError) as info:
        load_mission_text(_guarded_touch(125, speed_mps=0.25, limit_n=20.0), "touch.yaml", load_skills(),
                          load_backends())
    message = str(info.value)
    assert "params.speed_mps: a guarded motion at 0.25 m/s stopping at 5 N" in message
    assert "against the contact stiffness of 20000 N/m" in message and "above limits.max_force_n = 20 N" in message
    assert "use at most 0.0" in message


def test_a_guard_the_skill_checks_in_tick_is_refused_at_a_low_rate_and_told_the_rate_that_fits():
    # svm_insert reads the force once per control period; its steps bound the push. With
    # long free steps and a tight force limit, 1 Hz is refused and the message names the rate
    ev = REPO / "missions" / "ev_charging.yaml"
    overrides = ["insert.plug_in.push.params.free_step_m=0.01", "limits.max_force_n=150",
                 "insert.plug_in.push.params.step_speed_mps=0.005", "robot.rate_hz=1"]
    with pytest.raises(MissionError) as info:
        load_mission(ev, load_skills(), load_backends(), overrides)
    message = str(info.value)
    assert "params.step_speed_mps: a guarded motion at 0.005 m/s stopping at 80 N travels 5.01 mm" in message
    assert "once per control period (1000 ms at 1 Hz)" in message and "or a control rate of at least 2 Hz" in message
    load_mission(ev, load_skills(), load_backends(), overrides[:-1] + ["robot.rate_hz=5"])  # fits at 5 Hz


@pytest.mark.parametrize("rate_hz", RATES)
def test_the_ev_mission_validates_at_every_allowed_rate(rate_hz: int):
    # every guard of the EV mission fits at every rate: hardware guards at 1 kHz, and the
    # insertion's steps bound its push (a refusal would name limits.max_force_n, see above)
    mission = load_mission(REPO / "missions" / "ev_charging.yaml", load_skills(), load_backends(),
                           [f"robot.rate_hz={rate_hz}"])
    assert mission.spec.robot.rate_hz == rate_hz


@pytest.mark.sim
@pytest.mark.slow
@pytest.mark.parametrize("rate_hz", [25, 500])
def test_the_ev_mission_succeeds_at_a_low_and_the_highest_rate(rate_hz: int):
    # 1 and 5 Hz also succeed (64 s and ~300 s of simulated time; run by hand: see
    # docs/reliability.md); the suite runs the two that cost least
    proc = chargehand("run", "missions/ev_charging.yaml", "--seed", "1", "--no-rrd", "--quiet",
                      "--rate-hz", str(rate_hz), timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "cover_angle_deg: 105" in proc.stdout
