"""The default layout a person reads: one unit per time-series tab, units in the series names,
distinct colours within a tab, no collision meshes in 3D, and a camera panel that is cleared
once perception has ended (no browser needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from executive import telemetry as tm
from executive.observers.blueprint import HIDDEN_3D, PALETTE, PLOT_TABS, SERIES_OFFSET, series_lines
from executive.observers.rerun_recorder import RerunRecorder, read_rows

#: How many series each EV-mission entity carries (as the skills and backends publish them).
EV_SERIES = {"plots/force_n": 3, "plots/insert/push_n": 1, "plots/torque_nm": 3, "plots/insert/depth_mm": 4,
             "plots/truth/insertion_mm": 2, "plots/insert/correction": 2, "plots/insert/gate": 2,
             "plots/insert/features": 2, "plots/perception/port_error": 2, "plots/perception/tag_error": 2,
             "plots/perception/distance_mm": 1, "plots/perception/cover_tilt_deg": 1,
             "plots/truth/cover_angle_deg": 1, "plots/perception/detection": 1, "plots/cycle/time_us": 5,
             "plots/cycle/deadline": 2}


def test_each_tab_names_one_unit_and_the_ev_gate_no_longer_mixes_depths():
    names = [name for name, _ in PLOT_TABS]
    assert names[:2] == ["force N", "torque N·m"] and "insertion mm" in names and "gate (unitless)" in names
    tab = dict(PLOT_TABS)
    assert "plots/insert/gate" in tab["gate (unitless)"] and "plots/insert/depth_mm" not in tab["gate (unitless)"]
    assert "plots/insert/depth_mm" in tab["insertion mm"] and "plots/truth/insertion_mm" in tab["insertion mm"]


def test_series_colours_are_distinct_within_each_ev_tab():
    for name, entities in PLOT_TABS:
        used: list[int] = []
        for entity in entities:
            path = entity if isinstance(entity, str) else entity[0]
            n = EV_SERIES.get(path)
            if n is None:
                continue                       # a peg-in-hole entity
            first = SERIES_OFFSET.get(path, 0)
            shown = range(n) if isinstance(entity, str) else [i for i, v in enumerate(entity[1]) if v]
            used += [PALETTE[(first + i) % len(PALETTE)] for i in shown]
        assert len(used) == len(set(used)), name
    lines = series_lines("plots/force_n", ("Fx N", "Fy N", "Fz N"))
    assert lines.names is not None and len(set(np.asarray(lines.colors.as_arrow_array()).tolist())) == 3


def test_the_3d_view_leaves_out_the_collision_meshes():
    assert "world/ur5/collision_geometries/**" in HIDDEN_3D
    assert "world/charging_port/collision_geometries/**" in HIDDEN_3D


def test_a_clear_empties_the_camera_from_the_next_tick(tmp_path: Path):
    rrd = tmp_path / "clear.rrd"
    recorder = RerunRecorder(rrd)
    recorder.on_record(tm.Image("camera/image", np.zeros((4, 4, 3), dtype=np.uint8)), 5, 0.01)
    recorder.on_record(tm.Points2D("camera/image/corners", np.zeros((4, 2))), 5, 0.01)
    recorder.on_record(tm.Clear("camera/image"), 5, 0.01)
    recorder.on_record(tm.Scalars("plots/force_n", [0.0, 0.0, 1.0], ("Fx N", "Fy N", "Fz N")), 6, 0.012)
    recorder.close()
    rows = read_rows(rrd, "/camera/image")
    assert rows[0]["tick"] == 5 and ("EncodedImage:blob" in rows[0] or "Image:buffer" in rows[0])
    cleared = [r for r in rows if r["tick"] == 6]
    assert any("Clear:is_recursive" in r for r in cleared) and any("EncodedImage:blob" in r for r in cleared)
    assert read_rows(rrd, "/plots/force_n")[0]["tick"] == 6      # the run's own time goes on
