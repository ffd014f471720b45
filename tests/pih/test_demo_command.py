"""``chargehand demo``: check and model through the real command line; freedrive recording with
a hand-guidable robot (and its refusal without one); the shipped demonstration regenerates."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.interface import SafetyLimits
from hardware.mock import MockRobot
from hardware.transforms import translation
from skills.pih.demo_file import load_demonstration
from skills.pih.recorder import RecordingError, record_freedrive
from tests.executive.helpers import REPO, chargehand

ASSETS = REPO / "missions" / "assets"


def test_check_summarises_a_demonstration():
    proc = chargehand("demo", "check", "missions/assets/pih_round_demo.csv")
    assert proc.returncode == 0, proc.stderr
    assert "samples over" in proc.stdout and "round peg into hole 'round'" in proc.stdout


def test_check_names_the_line_of_a_bad_value(tmp_path):
    bad = tmp_path / "bad.csv"
    lines = (ASSETS / "pih_round_demo.csv").read_text().splitlines()
    lines[40] = lines[40].replace(lines[40].split(",")[3], "inf", 1)
    bad.write_text("\n".join(lines) + "\n")
    proc = chargehand("demo", "check", str(bad))
    assert proc.returncode == 2
    assert f"{bad}:41: column 'z_m': expected a finite number" in proc.stderr


def test_model_writes_the_part_model_the_missions_use(tmp_path):
    out = tmp_path / "plate.obj"
    proc = chargehand("demo", "model", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.read_text() == (ASSETS / "cranfield_faceplate.obj").read_text()


def test_freedrive_needs_a_robot_that_has_it(tmp_path):
    hole = tmp_path / "hole.yaml"
    hole.write_text("hole2base: [[1, 0, 0, 0.5], [0, -1, 0, 0.1], [0, 0, -1, 0.02], [0, 0, 0, 1]]\n")
    proc = chargehand("demo", "record", "--backend", "mock", "--hole-pose", str(hole), "--duration-s", "1",
                      "-o", str(tmp_path / "d.csv"))
    assert proc.returncode == 1 and "has no freedrive" in proc.stderr
    proc = chargehand("demo", "record", "--backend", "nosuch", "--hole-pose", str(hole), "-o", str(tmp_path / "d.csv"))
    assert proc.returncode == 2 and "unknown backend 'nosuch'" in proc.stderr


class HandGuided(MockRobot):
    """A mock arm that a 'person' moves while freedrive is on (records what the recorder sees)."""

    def __init__(self) -> None:
        super().__init__(SafetyLimits(), tcp2flange=translation(z_m=0.2))
        self.freedrive_calls: list[bool] = []

    def freedrive(self, on: bool) -> None:
        self.freedrive_calls.append(on)


def test_freedrive_recording_samples_and_always_leaves_freedrive():
    robot = HandGuided()
    ticks = {"n": 0}

    def step(dt: float) -> None:
        robot.step(dt)
        ticks["n"] += 1

    hole = robot.state().tcp2base @ translation(z_m=0.05)
    rec = record_freedrive(robot, step, hole, 200.0, 0.3, lambda: ticks["n"] > 60, settle_s=0.02)
    assert robot.freedrive_calls == [True, False]
    demo = rec.demonstration("t", "round", "round", 200.0)
    assert 10 <= len(demo.t_s) <= 62 and np.allclose(demo.position_m[0], [0, 0, -0.05], atol=1e-6)

    def broken(dt: float) -> None:
        raise RuntimeError("link down")

    robot2 = HandGuided()
    with pytest.raises(RuntimeError):
        record_freedrive(robot2, broken, hole, 200.0, 1.0, lambda: False, settle_s=0.0)
    assert robot2.freedrive_calls == [True, False] or robot2.freedrive_calls == []
    with pytest.raises(RecordingError, match="no freedrive"):
        record_freedrive(MockRobot(SafetyLimits()), step, hole, 100.0, 1.0, lambda: True)


@pytest.mark.sim
@pytest.mark.slow
def test_the_shipped_demonstration_regenerates(tmp_path):
    out = tmp_path / "round.csv"
    proc = chargehand("demo", "record", "--sim", "--peg", "round", "--seed", "100", "-o", str(out), timeout=1200)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "steps: pause -> touch -> pause -> rotate_align -> pause -> insert -> hold" in proc.stdout
    new, shipped = load_demonstration(out), load_demonstration(ASSETS / "pih_round_demo.csv")
    assert np.array_equal(new.t_s, shipped.t_s) and np.array_equal(new.position_m, shipped.position_m)
    # the wrench to the file's last printed digit: on another CPU (numpy's SIMD paths) a few of
    # its 13 680 values round the other way (seen: 6 values by 1e-8 N on an AMD EPYC)
    assert np.allclose(new.wrench, shipped.wrench, rtol=0, atol=2e-8)
