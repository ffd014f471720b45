"""The viewer's default layout for a recording, and the style of its time series.

Every time-series tab holds one unit (its name says which): force (N), torque (N·m),
insertion (mm), the gate (unitless), perception (mm), angles (deg), reprojection (px), the control
cycle (us). Entities that carry values of two units (an estimate's position mm and rotation deg;
the deadline's overrun us and miss count) are shown in each tab with only the series of that
tab's unit visible. The last tab, "other", has every other series (the peg-in-hole missions'
phase, admittance, learning cycle: mixed units). Series names carry their unit; colours are
distinct within a tab. The 3D view draws visual meshes only (the collision meshes are recorded
but hidden: drawn over the visual ones they stripe the arm).
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.blueprint.api import VisualizerLike
from rerun.encodings import EntityPathLike

FAILURE_PLOT = "plots/executive/failure"
#: Distinct series colours (RGBA; Tableau 10 without its grey), taken in order within a tab.
PALETTE = (0x1F77B4FF, 0xFF7F0EFF, 0x2CA02CFF, 0x9467BDFF, 0x8C564BFF, 0xE377C2FF, 0xBCBD22FF,
           0x17BECFFF, 0xD62728FF)
#: The first palette colour of each entity's series, so that entities sharing a tab differ.
SERIES_OFFSET = {"plots/insert/push_n": 3, "plots/truth/insertion_mm": 4, "plots/insert/correction": 6,
                 "plots/insert/features": 2, "plots/perception/tag_error": 1, "plots/perception/distance_mm": 2,
                 "plots/truth/cover_angle_deg": 5, "plots/perception/cover_tilt_deg": 4,
                 "plots/cycle/deadline": 7, "plots/insert/force_reference_n": 3,
                 "plots/insert/torque_reference_nm": 3}
#: Tabs of time series: (name, entities; an entity with a tuple shows only those series).
PLOT_TABS: tuple[tuple[str, tuple[str | tuple[str, tuple[bool, ...]], ...]], ...] = (
    ("force N", ("plots/force_n", "plots/insert/push_n", "plots/insert/force_n", "plots/insert/force_reference_n")),
    ("torque N·m", ("plots/torque_nm", "plots/insert/torque_nm", "plots/insert/torque_reference_nm")),
    ("insertion mm", ("plots/insert/depth_mm", "plots/truth/insertion_mm", "plots/insert/correction")),
    ("gate (unitless)", ("plots/insert/gate", "plots/insert/features")),
    ("perception mm", (("plots/perception/port_error", (True, False)), ("plots/perception/tag_error", (True, False)),
                       "plots/perception/distance_mm")),
    ("angles deg", (("plots/perception/port_error", (False, True)), ("plots/perception/tag_error", (False, True)),
                    "plots/perception/cover_tilt_deg", "plots/truth/cover_angle_deg")),
    ("reprojection px", ("plots/perception/detection",)),
    ("control cycle us", ("plots/cycle/time_us", ("plots/cycle/deadline", (True, False)))),
)
#: What the 3D view leaves out: the URDFs' collision meshes.
HIDDEN_3D = ("world/ur5/collision_geometries/**", "world/charging_port/collision_geometries/**",
             "world/robot/collision_geometries/**", "world/port/collision_geometries/**")


def series_lines(path: str, names: tuple[str, ...]) -> rr.SeriesLines:
    """The static style of a series entity: its names and distinct colours."""
    first = SERIES_OFFSET.get(path, 0)
    colors = np.array([PALETTE[(first + i) % len(PALETTE)] for i in range(len(names))], dtype=np.uint32)
    return rr.SeriesLines(names=list(names), colors=colors)


def _plot_tab(name: str, entities: tuple[str | tuple[str, tuple[bool, ...]], ...]) -> rrb.TimeSeriesView:
    contents = [e if isinstance(e, str) else e[0] for e in entities] + [FAILURE_PLOT]
    overrides: dict[EntityPathLike, VisualizerLike] = {e[0]: rr.SeriesLines.from_fields(visible_series=list(e[1]))
                 for e in entities if not isinstance(e, str)}
    return rrb.TimeSeriesView(origin="/", contents=[f"+ /{c}" for c in contents], name=name,
                              overrides=overrides or None)


def default_blueprint() -> rrb.Blueprint:
    """The 3D cell and the wrist camera on the left; the state lanes, time series (one unit per
    tab, each marks a failure) and the transition and failure log on the right. The time panel
    opens on ``sim_time``."""
    eye = rrb.EyeControls3D(position=(-0.45, -0.9, 0.95), look_target=(0.55, 0.12, 0.42), eye_up=(0.0, 0.0, 1.0))
    shown = sorted({e if isinstance(e, str) else e[0] for _, entities in PLOT_TABS for e in entities})
    rest = rrb.TimeSeriesView(origin="/", name="other", contents=["+ /plots/**", *(f"- /{e}" for e in shown)])
    plots = rrb.Tabs(*(_plot_tab(name, entities) for name, entities in PLOT_TABS), rest, name="time series")
    cell = rrb.Spatial3DView(origin="world", name="cell", eye_controls=eye,
                             contents=["+ $origin/**", *(f"- /{p}" for p in HIDDEN_3D)])
    # the socket seen from 12 cm in front of the nominal port, a little off its axis: the plug
    # tip, the socket axis and (in simulation) the tip's error to it (world/truth/tip_to_axis)
    close = rrb.Spatial3DView(origin="world", name="socket close-up",
                              eye_controls=rrb.EyeControls3D(position=(0.58, 0.19, 0.49),
                                                             look_target=(0.72, 0.14, 0.445), eye_up=(0.0, 0.0, 1.0)),
                              contents=["+ $origin/**", *(f"- /{p}" for p in HIDDEN_3D)])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Tabs(cell, close, name="3D"),
                rrb.Spatial2DView(origin="camera/image", name="wrist camera"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.StateTimelineView(origin="executive", name="states"),
                plots,
                rrb.TextLogView(origin="executive", name="transitions and log"),
                row_shares=[2, 3, 2],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed", timeline="sim_time"),
        collapse_panels=True,
    )
