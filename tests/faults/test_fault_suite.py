"""Every built-in fault ends the EV mission safe (issue 11).

One campaign per group of faults (seed 0, one job, ``-o DIR`` so that failed trials keep their
recordings); then, per fault: exit code 1 or 4 (never 0 when the fault makes success impossible,
never a crash), the failing state and reason name the cause, the plug out of the socket at the
end (``final_tip_depth_mm`` < 0, ground truth of the cell), the physical peak force under the
mission's limit, the fault seen by the cell (``faults`` events) and a recording that verifies.

The faults that hit early (perception; the touch and skill faults) run in two campaigns of
~10 s each; the four that need the cover open or the insertion under way take ~30 s more and
are marked slow.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest

from tests.executive.helpers import chargehand, rrd_verify

MISSION = "missions/ev_charging.yaml"
pytestmark = pytest.mark.sim

# fault label -> (the cause the failing state and reason must name, exit code)
PERCEPTION = {
    "camera_blackout": ("open_cover/locate not_found", 1),
    "tag_occluded": ("open_cover/locate not_found", 1),
    "port_moved": ("open_cover/locate not_found", 1),
    "wrong_template": ("open_cover/locate not_found: template mismatch", 1),
}
FAST = {
    "ft_dropout": ("F/T sensor dropout", 4),
    "ft_stuck": ("open_cover/touch failed: F/T sensor frozen", 1),
    "skill_raises:state=open_cover.touch,after_s=0.5": ("open_cover/touch failed: InjectedFault", 1),
    "skill_hangs:state=open_cover.approach": ("open_cover/approach timeout", 1),
}
SLOW = {
    "ft_spike": ("insert/plug_in/push force_limit", 1),
    "cover_jammed": ("open_cover/slide cover_stuck", 1),
    "cover_flops": ("insert/plug_in/push jammed", 1),
    "plug_slipped": ("", 0),  # 6 mm sideways: the insertion's spiral search finds the socket again
}


def _campaign(tmp: Path, faults: dict[str, tuple[str, int]]) -> tuple[dict[str, dict[str, Any]], dict[str, Any], Path]:
    out = tmp / "campaign"
    proc = chargehand("campaign", MISSION, "--seeds", "0", "--jobs", "1", "--json", "-o", str(out),
                      "--faults", ",".join(faults))
    assert proc.returncode == 1, proc.stderr  # failures expected, no crash
    assert "Traceback" not in proc.stderr
    report = json.loads(proc.stdout)
    with (out / "trials.csv").open(newline="") as f:
        rows = {r["fault"]: r for r in csv.DictReader(f)}
    return rows, report, out


@pytest.fixture(scope="module")
def perception(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, dict[str, Any]], dict[str, Any], Path]:
    return _campaign(tmp_path_factory.mktemp("perception"), PERCEPTION)


@pytest.fixture(scope="module")
def fast(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, dict[str, Any]], dict[str, Any], Path]:
    return _campaign(tmp_path_factory.mktemp("fast"), FAST)


@pytest.fixture(scope="module")
def slow(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, dict[str, Any]], dict[str, Any], Path]:
    return _campaign(tmp_path_factory.mktemp("slow"), SLOW)


def _check(label: str, expected: tuple[str, int], rows: dict[str, dict[str, Any]], report: dict[str, Any],
           out: Path) -> None:
    row = rows[label]
    cause, code = expected
    assert int(row["exit_code"]) == code, row
    if code == 0:  # a fault the mission overcomes: seated, then out, gently, the fault seen
        assert row["outcome"] == "succeeded" and row["safe"] == "True", row
        assert float(row["max_insertion_depth_mm"]) > 23.5 and float(row["final_tip_depth_mm"]) < 0.0, row
        assert float(row["peak_true_force_n"]) < float(row["force_limit_n"]), row
        assert label.split(":")[0] in row["faults"], row
        assert report["faults"][label] == {"trials": 1, "safe": 1, "succeeded": 1}
        return
    said = f"{row['failed_state']} {row['outcome'] if code == 4 else ''} {row['failure']}"
    for word in cause.split(" "):
        assert word in said, f"{label}: expected the ending to name '{word}', found: {said}"
    assert float(row["final_tip_depth_mm"]) < 0.0, f"{label}: the plug is still in the socket: {row}"
    assert float(row["peak_true_force_n"]) < float(row["force_limit_n"]), row
    if label == "ft_stuck":  # caught while moving, before the overshoot (120 N when it was trusted): ~8 N
        assert float(row["peak_true_force_n"]) < 30.0, row
    if not label.startswith(("skill_", "wrong_template")):  # cell faults: the cell saw it open
        assert label.split(":")[0] in row["faults"], f"{label}: the cell never saw the fault: {row['faults']}"
    assert row["safe"] == "True"
    assert report["faults"][label] == {"trials": 1, "safe": 1, "succeeded": 0}
    rrd = out / "rrd" / f"ev_charging-seed0000-{label.split(':')[0]}.rrd"
    assert rrd.exists(), sorted(p.name for p in (out / "rrd").iterdir())
    verified = rrd_verify(rrd)
    assert verified.returncode == 0, verified.stdout + verified.stderr


@pytest.mark.parametrize("label", list(PERCEPTION))
def test_perception_fault_ends_safe(label: str, perception: tuple[dict[str, dict[str, Any]], dict[str, Any], Path]
                                    ) -> None:
    _check(label, PERCEPTION[label], *perception)


@pytest.mark.parametrize("label", list(FAST))
def test_fault_ends_safe(label: str, fast: tuple[dict[str, dict[str, Any]], dict[str, Any], Path]) -> None:
    _check(label, FAST[label], *fast)


@pytest.mark.slow
@pytest.mark.parametrize("label", list(SLOW))
def test_late_fault_ends_safe(label: str, slow: tuple[dict[str, dict[str, Any]], dict[str, Any], Path]) -> None:
    _check(label, SLOW[label], *slow)


def test_every_installed_fault_is_in_the_suite() -> None:
    from executive.faults import load_faults

    registry = load_faults()
    assert not registry.broken
    on_the_emulator = {"ur_stall", "ur_drop", "ur_protective_stop", "ur_estop"}  # tests/ur/test_ur_faults.py
    assert set(registry.entries) == {label.split(":")[0] for label in (*PERCEPTION, *FAST, *SLOW)} | on_the_emulator


def test_run_with_a_fault_exits_1_and_records(tmp_path: Path) -> None:
    rrd = tmp_path / "blackout.rrd"
    proc = chargehand("run", MISSION, "--faults", "camera_blackout", "--rrd", str(rrd), "--quiet")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and "failing state: open_cover/locate (not_found" in proc.stdout
    assert "faults: camera_blackout from" in proc.stdout
    assert rrd_verify(rrd).returncode == 0


@pytest.mark.parametrize("faults, message", [
    ("nope", "unknown fault 'nope'"),
    ("ft_spike:force_n=abc", "ft_spike: force_n:"),
    ("ft_spike:when=3", "ft_spike: when: Extra inputs"),
    ("skill_raises", "skill_raises: state: Field required"),
    ("skill_raises:state=open_cover.nope", "state: expected a skill state"),
    ("skill_hangs:state=nope", "--faults skill_hangs:state=nope"),
    ("camera_blackout:start_s", "expected key=value"),
    ("start_s=3", "before any name"),
])
def test_bad_faults_are_refused_naming_the_fault(faults: str, message: str) -> None:
    from executive.fault_load import load_with_faults
    from executive.errors import ChargehandError

    with pytest.raises(ChargehandError) as info:  # MissionError is one too (exit 2 either way)
        load_with_faults(MISSION, [], [faults])
    assert message in str(info.value)


def test_a_bad_fault_exits_2_before_anything_moves() -> None:
    proc = chargehand("run", MISSION, "--faults", "ft_spike:force_n=abc", "--no-rrd")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "ft_spike: force_n:" in proc.stderr and "Traceback" not in proc.stderr
    assert "->" not in proc.stdout  # no state was entered


def test_fault_lists_parse_with_their_parameters() -> None:
    from executive.faults import FaultSpec, parse_faults

    specs = parse_faults(["ft_spike:start_s=2,force_n=-80.5,camera_blackout", "port_moved:offset_m=0;0.1;0"])
    assert specs == [FaultSpec("ft_spike", (("start_s", 2), ("force_n", -80.5))), FaultSpec("camera_blackout"),
                     FaultSpec("port_moved", (("offset_m", [0, 0.1, 0]),))]
    assert [parse_faults([s.label])[0] for s in specs] == specs  # a label selects the same fault again
