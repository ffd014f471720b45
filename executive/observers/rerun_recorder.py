"""Rerun observer: one recording per run (a ``.rrd`` file, a live viewer, or both).

Entity layout (the default blueprint arranges these):

- ``executive/state``: ``StateChange`` per transition (the first active leaf state's path), with
  a static ``StateConfiguration`` listing every state; ``executive/regions/<region>`` one lane
  per parallel region;
- ``executive/run`` (static): what made the run: mission, file and its SHA-256, chargehand
  version, backend and its settings, seed, rate, every ``--set`` override;
- ``executive/transitions``: ``TextLog`` per transition (WARN for a failure outcome, ERROR for
  a fault) plus ``AnyValues`` source, target, event, outcome, reason; ``executive/log``: skill
  and runner messages, blackboard writes; ``executive/result``: the final outcome and figures
  (ERROR when the run failed); ``executive/failure``: one ERROR line with ``AnyValues``
  failed_state, outcome, reason at the moment the run failed (``plots/executive/failure``: one
  point there, value 1, so time-series views mark it too);
- ``world/...``: 3D (robot model, poses, scene) in the robot base frame, metres;
- ``camera/...``: wrist camera images and 2D overlays; ``plots/...``: time series.

Every row carries the timelines ``sim_time`` (duration, s) and ``tick`` (sequence). High-rate
series (``Scalars``, joint angles) are buffered and written in columns (``send_columns``), which
costs a fraction of one ``log`` call per row. The recording is flushed and disconnected at the
end of the run whatever happened.
"""

from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from executive import telemetry as tm
from executive.observers.base import Observer, RunInfo, RunResult, TransitionInfo
from executive.observers.blueprint import FAILURE_PLOT, default_blueprint, series_lines
from executive.observers.rrd_file import RrdClaim, incomplete, start_sinks

log = logging.getLogger("chargehand.recording")

APP_ID = "chargehand"
BATCH_ROWS = 256
FLUSH_TIMEOUT_S = 10.0
"""Longest wait for the sinks at the end of a run (a viewer that is gone is given up on)."""
VIEW_HZ = 30.0
"""Most poses and joint angles per second (of sim time) per entity for the 3D view: nobody
reads a 500 Hz arm; the last one before the end is always written. Series (``Scalars``: the
wrench, the gate, the cycle) keep every sample."""
FAILURE_ENTITY = "executive/failure"
SHORT_STRIP_POINTS = 8
"""Line strips of at most this many points (segments such as the tip's error to the socket
axis, logged every few ticks) go in columns like the series; longer ones (paths) one by one."""
__all__ = ["FAILURE_ENTITY", "FAILURE_PLOT", "RerunRecorder", "default_blueprint", "read_rows"]
#: Outcomes that are failures whatever the skill declares (``timeout``: a state's timeout_s ran
#: out; ``time_budget``: the run's budget did).
ALWAYS_FAILURES = frozenset({"failed", "fault", "timeout", "preempted", "time_budget"})
#: Lane colours (RGBA) of the mission's outcomes; other states cycle through ``_LANE_COLORS``.
OUTCOME_COLORS = {"succeeded": 0x2E7D32FF, "failed": 0xC62828FF, "fault": 0x7F0000FF, "preempted": 0xEF6C00FF}
_LANE_COLORS = (0x5C6BC0FF, 0x26A69AFF, 0x8D6E63FF, 0x42A5F5FF, 0x78909CFF, 0xAB47BCFF)


def _any_values(fields: dict[str, Any]) -> rr.AnyValues:
    """Arbitrary named scalars/strings as one ``AnyValues`` batch (``AnyValues(**kw)`` types every kwarg as bool)."""
    return rr.AnyValues(**fields)  # mypy cannot see through a dict's value type here


def transition_level(outcome: str, source: str, failure_outcomes: dict[str, tuple[str, ...]]) -> str:
    """The TextLog level of a transition: ERROR for a fault, WARN for any other failure outcome
    (``ALWAYS_FAILURES`` or one the source skill lists in its ``failures``), else INFO."""
    if outcome == "fault":
        return "ERROR"
    if outcome in ALWAYS_FAILURES or outcome in failure_outcomes.get(source, ()):
        return "WARN"
    return "INFO"


def state_configuration(leaf_states: tuple[str, ...]) -> rr.StateConfiguration:
    """Every lane value with its colour: the mission's outcomes (and ``fault``) in fixed colours
    (green succeeded, red failed, dark red fault, orange preempted), states in a cycle of calm ones."""
    values = list(leaf_states) + [o for o in OUTCOME_COLORS if o not in leaf_states]
    colors, n = [], 0
    for value in values:
        if value in OUTCOME_COLORS:
            colors.append(OUTCOME_COLORS[value])
        else:
            colors.append(_LANE_COLORS[n % len(_LANE_COLORS)])
            n += 1
    return rr.StateConfiguration(values=values, colors=colors)


def provenance(info: RunInfo) -> dict[str, Any]:
    """What made the run, as plain data: mission, file, its SHA-256, chargehand version, backend
    and its settings (JSON text), seed, rate (Hz), overrides, pacing, time budget (s), start."""
    return {"mission": info.mission, "file": info.file, "mission_sha256": info.mission_sha256,
            "version": info.version, "backend": info.backend,
            "backend_settings": json.dumps(info.backend_settings, sort_keys=True, default=str),
            "seed": info.seed, "rate_hz": info.rate_hz, "overrides": list(info.overrides),
            "paced": info.paced, "time_budget_s": info.time_budget_s,
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(info.wall_start))}


def provenance_line(p: dict[str, Any]) -> str:
    """One line for the viewer's log: ``mission X (file, sha256 abcd...) on sim, seed 1, ...``."""
    sha = str(p.get("mission_sha256") or "")[:12] or "?"
    overrides = p.get("overrides") or []
    return (f"mission {p.get('mission')} ({p.get('file')}, sha256 {sha}) on {p.get('backend')}, "
            f"seed {p.get('seed')}, {float(p.get('rate_hz') or 0):g} Hz, chargehand {p.get('version') or '?'}; "
            f"overrides: {', '.join(overrides) if overrides else 'none'}")


def _transform_columns(rows: list[np.ndarray]) -> Any:
    """``Transform3D`` columns of (4, 4) poses (metres)."""
    m = np.asarray(rows, dtype=np.float64)
    return rr.Transform3D.columns(translation=m[:, :3, 3], mat3x3=m[:, :3, :3])


def _strip_columns(rows: list[tuple[np.ndarray, tuple[int, int, int]]]) -> Any:
    """``LineStrips3D`` columns, one strip (metres) and its colour per row."""
    return rr.LineStrips3D.columns(strips=[p for p, _ in rows], colors=np.array([c for _, c in rows], dtype=np.uint8))


def _log_clear(rec: rr.RecordingStream, path: str, tick: int, time_s: float) -> bool:
    """Clear ``path`` and below from the next tick on; an image there is also emptied explicitly
    (the 0.41 web viewer kept drawing a JPEG frame under a ``Clear``, while it hid the overlays).
    Returns False: the stream's time is no longer the run's."""
    rec.set_time("tick", sequence=tick + 1)
    rec.set_time("sim_time", duration=time_s + 1e-6)
    rec.log(path, rr.Clear(recursive=True))
    rec.log(path, rr.EncodedImage.cleared())
    return False


def _box(r: tm.Box3D) -> tuple[Any, Any]:
    """A box record as ``Boxes3D`` (centre, half sizes: m) and the rotation of its frame."""
    m = np.asarray(r.box2parent, dtype=np.float64)
    return (rr.Boxes3D(half_sizes=[r.half_sizes_m], centers=[m[:3, 3]], colors=_rgb(r.color_rgb),
                       fill_mode="solid" if r.solid else "majorwireframe"),
            rr.Transform3D(mat3x3=m[:3, :3]) if not np.allclose(m[:3, :3], np.eye(3)) else rr.Transform3D())


def _rgb(color: tuple[int, int, int] | None) -> Any:
    return None if color is None else [list(color)]


class RerunRecorder(Observer):
    """Writes the run to ``rrd_path`` and/or streams it to ``connect_url``; ``spawn`` opens a
    viewer (needs a display). Logging never blocks on I/O; ``on_run_end`` flushes (blocks
    until the data reached the sinks)."""

    def __init__(self, rrd_path: str | Path | None = None, connect_url: str | None = None,
                 spawn: bool = False, recording_id: str | None = None, owner_pid: int | None = None) -> None:
        """``owner_pid``: the process named as the file's writer in its lock (default this one)."""
        self.rrd_path = Path(rrd_path) if rrd_path is not None else None
        self.rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
        blueprint = default_blueprint()
        sinks: list[Any] = []
        self.error: str | None = None
        """Why the recording is not complete (set by :meth:`close`), or None."""
        self._claim: RrdClaim | None = None
        if self.rrd_path is not None:
            self.rrd_path.parent.mkdir(parents=True, exist_ok=True)
            self._claim = RrdClaim(self.rrd_path, owner_pid)  # before the sink truncates the file
            sinks.append(rr.FileSink(str(self.rrd_path)))
        if connect_url:
            sinks.append(rr.GrpcSink(connect_url))
        if sinks:
            start_sinks(self.rec, sinks, blueprint, self._claim)
        if spawn:
            self.rec.spawn(default_blueprint=blueprint)
        self._tick = -1
        self._time_s = 0.0
        self._columns: dict[str, tuple[list[int], list[float], list[Any], Any]] = {}
        self._series: set[str] = set()
        self._urdf: dict[str, Any] = {}
        self._regions: tuple[str, ...] = ()
        self._failure_outcomes: dict[str, tuple[str, ...]] = {}
        self._failures: list[TransitionInfo] = []
        self._active: tuple[str, ...] = ()
        self._closed = False
        self._view_last: dict[str, float] = {}
        self._axes: set[str] = set()
        self._stamped = False
        self._view_pending: dict[str, tuple[tm.Record, int, float]] = {}

    # -- time --------------------------------------------------------------------------------
    def _at(self, tick: int, time_s: float) -> None:
        """The time of what follows; set on the stream only when a row is logged (column
        series carry their own times), which saves two calls per tick."""
        if tick != self._tick:
            self._tick, self._time_s, self._stamped = tick, time_s, False

    def _log(self, path: str, *args: Any, static: bool = False) -> None:
        if not self._stamped and not static:
            self.rec.set_time("tick", sequence=self._tick)
            self.rec.set_time("sim_time", duration=self._time_s)
            self._stamped = True
        self.rec.log(path, *args, static=static)

    def _buffer(self, path: str, value: Any, make: Any) -> None:
        """Queue one row of a high-rate series; ``make(values)`` builds its columns."""
        ticks, times, values, _ = self._columns.setdefault(path, ([], [], [], make))
        ticks.append(self._tick)
        times.append(self._time_s)
        values.append(value)
        if len(ticks) >= BATCH_ROWS:
            self._flush_path(path)

    def _flush_path(self, path: str) -> None:
        ticks, times, values, make = self._columns.pop(path)
        if ticks:
            self.rec.send_columns(path, indexes=[rr.TimeColumn("tick", sequence=np.asarray(ticks, dtype=np.int64)),
                                                 rr.TimeColumn("sim_time", duration=np.asarray(times))],
                                  columns=make(values))

    def _flush_columns(self) -> None:
        for path in list(self._columns):
            self._flush_path(path)

    # -- hooks -------------------------------------------------------------------------------
    def on_run_start(self, info: RunInfo) -> None:
        self._regions = info.regions
        self._failure_outcomes = dict(info.failure_outcomes)
        self._at(0, 0.0)
        self._log("executive/state", state_configuration(info.leaf_states), static=True)
        made = provenance(info)
        self._log("executive/run", rr.TextLog(provenance_line(made)), _any_values(made), static=True)

    def on_transition(self, transition: TransitionInfo) -> None:
        self._at(transition.tick, transition.time_s)
        leaf = transition.active[0] if transition.active else transition.target
        self._log("executive/state", rr.StateChange(state=leaf))
        for region in self._regions:
            inside = [a for a in transition.active if a == region or a.startswith(region + "/")]
            self._log(f"executive/regions/{region}",
                         rr.StateChange(state=inside[0]) if inside else rr.StateChange.cleared())
        text = f"{transition.source} -> {transition.target}"
        if transition.outcome:
            text += f" [{transition.outcome}]"
        if transition.reason:
            text += f": {transition.reason}"
        level = transition_level(transition.outcome, transition.source, self._failure_outcomes)
        if level != "INFO":
            self._failures.append(transition)
        self._active = transition.active
        self._log("executive/transitions", rr.TextLog(text, level=level),
                     rr.AnyValues(source=transition.source, target=transition.target,
                                  event=transition.event, outcome=transition.outcome,
                                  reason=transition.reason, active="|".join(transition.active)))

    def on_tick(self, tick: int, time_s: float) -> None:
        self._at(tick, time_s)

    def on_log(self, level: str, text: str, state: str, tick: int, time_s: float) -> None:
        self._at(tick, time_s)
        self._log("executive/log", rr.TextLog(f"{state}: {text}" if state else text, level=level.upper()))

    def on_record(self, record: tm.Record, tick: int, time_s: float) -> None:
        if isinstance(record, (tm.Transform, tm.JointAngles)) and tick > 0:
            last = self._view_last.get(record.path)
            if last is not None and time_s - last < 1.0 / VIEW_HZ:
                self._view_pending[record.path] = (record, tick, time_s)
                return
            self._view_last[record.path] = time_s
            self._view_pending.pop(record.path, None)
        self._at(tick, time_s)
        self._log_record(record)

    def _flush_view(self) -> None:
        """Write the latest pose of each entity the rate limit held back (at its own time)."""
        pending, self._view_pending = self._view_pending, {}
        for record, tick, time_s in pending.values():
            self._at(tick, time_s)
            self._log_record(record)

    def on_run_end(self, result: RunResult) -> None:
        try:
            self._at(result.ticks, result.sim_time_s)
            self._log("executive/state", rr.StateChange(state=result.outcome))
            text = f"outcome {result.outcome} (exit code {result.exit_code})"
            if result.failed_state:
                text += f"; failing state {result.failed_state}: {result.failure}"
            fields = {k: v for k, v in result.summary.items() if isinstance(v, (int, float, str, bool))}
            failed = result.exit_code not in (0, 3)  # 3: preempted, as asked
            level = "INFO" if result.exit_code == 0 else "ERROR" if failed else "WARN"
            self._log("executive/result", rr.TextLog(text, level=level),
                         _any_values({"outcome": result.outcome, "exit_code": result.exit_code,
                                      "failed_state": result.failed_state or "", "failure": result.failure,
                                      "sim_time_s": result.sim_time_s, "wall_time_s": result.wall_time_s,
                                      "ticks": result.ticks, "preempted": result.preempted, **fields}))
            if failed:
                self._log_failure(result)
        finally:
            self.close()

    def _log_failure(self, result: RunResult) -> None:
        """The failure marker: for a fault (or a hard stop, which has no transition) where the
        run ended, in the state then active; otherwise at the transition that failed the run
        (the last failure outcome of ``result.failed_state``), else where the run ended."""
        at = None if result.fault else next(
            (t for t in reversed(self._failures) if t.source == result.failed_state), None)
        if at is not None:
            tick, time_s, state, outcome, reason = at.tick, at.time_s, at.source, at.outcome, at.reason
        else:
            tick, time_s, outcome = result.ticks, result.sim_time_s, "fault" if result.fault else result.outcome
            state = self._active[0] if result.fault and self._active else result.failed_state or ""
            reason = result.fault or result.failure
        self._tick = -1  # force set_time: this row may lie before the end
        self._at(tick, time_s)
        text = f"run failed in {state or '(no state)'}: {outcome}" + (f": {reason}" if reason else "")
        self._log(FAILURE_ENTITY, rr.TextLog(text, level="ERROR"),
                     _any_values({"failed_state": state, "outcome": outcome, "reason": reason,
                                  "exit_code": result.exit_code}))
        self._log(FAILURE_PLOT, rr.SeriesPoints(names=["failure"], colors=[OUTCOME_COLORS["failed"]],
                                                   markers=["cross"], marker_sizes=[8.0]), static=True)
        self._log(FAILURE_PLOT, rr.Scalars(1.0))

    def close(self) -> None:
        """Flush and disconnect (writes the file footer). Idempotent; blocks until flushed."""
        if self._closed:
            return
        self._closed = True
        try:
            self._flush_view()
            self._flush_columns()
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except Exception as exc:  # a dead viewer: the file sink still gets its footer below
            log.warning("recording: %s", exc)
        finally:
            self.rec.disconnect()
            if self._claim is not None:
                self._claim.release()
        if self.rrd_path is not None:
            self.error = incomplete(self.rrd_path)

    # -- records -----------------------------------------------------------------------------
    def _log_record(self, r: tm.Record) -> None:
        log = self._log
        if isinstance(r, tm.Scalars):
            if r.names and r.path not in self._series:
                self._series.add(r.path)
                log(r.path, series_lines(r.path, tuple(r.names)), static=True)
            self._buffer(r.path, np.asarray(r.values, dtype=np.float64),
                         lambda rows: rr.Scalars.columns(scalars=np.array(rows)))
        elif isinstance(r, tm.Transform):
            m = np.asarray(r.matrix, dtype=np.float64)
            if r.axis_length_m and r.path not in self._axes:
                self._axes.add(r.path)
                log(r.path, rr.TransformAxes3D(axis_length=r.axis_length_m), static=True)
            self._buffer(r.path, m, _transform_columns)
        elif isinstance(r, tm.Points3D):
            log(r.path, rr.Points3D(r.positions, radii=r.radii_m, colors=_rgb(r.color_rgb)))
        elif isinstance(r, tm.LineStrip3D):
            points = np.asarray(r.points, dtype=np.float64)
            if len(points) <= SHORT_STRIP_POINTS:  # a segment that moves every few ticks: in columns
                color = r.color_rgb or (255, 255, 255)
                self._buffer(r.path, (points, color), _strip_columns)
            else:
                log(r.path, rr.LineStrips3D([points], colors=_rgb(r.color_rgb)))
        elif isinstance(r, tm.Box3D):
            log(r.path, *_box(r))
        elif isinstance(r, tm.Image):
            image = rr.Image(r.rgb)
            log(r.path, image.compress(jpeg_quality=r.jpeg_quality) if r.jpeg_quality else image)
        elif isinstance(r, tm.Pinhole):
            log(r.path, rr.Pinhole(image_from_camera=r.camera_matrix, resolution=[r.width_px, r.height_px]))
        elif isinstance(r, tm.Points2D):
            log(r.path, rr.Points2D(r.positions_px, labels=list(r.labels) or None, colors=_rgb(r.color_rgb)))
        elif isinstance(r, tm.LineStrips2D):
            log(r.path, rr.LineStrips2D(list(r.strips_px), colors=_rgb(r.color_rgb)))
        elif isinstance(r, tm.Text):
            extra = [_any_values(dict(r.fields))] if r.fields else []
            log(r.path, rr.TextLog(r.text, level=r.level), *extra)
        elif isinstance(r, tm.RobotModel):
            self._log_urdf(r)
        elif isinstance(r, tm.JointAngles):
            self._log_joints(r)
        elif isinstance(r, tm.Clear):
            self._stamped = _log_clear(self.rec, r.path, self._tick, self._time_s)

    def _log_urdf(self, r: tm.RobotModel) -> None:
        """Log the model's meshes under the parent of ``r.path`` with frames prefixed by the
        last path part, and attach its root link to the parent entity's frame."""
        if r.package_root:
            os.environ["ROS_PACKAGE_PATH"] = r.package_root
        parent, _, name = r.path.rpartition("/")
        tree = rr.urdf.UrdfTree.from_file_path(r.urdf_file, entity_path_prefix=parent or None,
                                               frame_prefix=f"{name}/",
                                               static_transform_entity_path=f"{r.path}/tf_static")
        tree.log_urdf_to_recording(self.rec)
        m = np.eye(4) if r.root2parent is None else np.asarray(r.root2parent, dtype=np.float64)
        root_frame = f"{name}/{tree.root_link().name}"
        self._log(f"{r.path}/root", rr.Transform3D(translation=m[:3, 3], mat3x3=m[:3, :3],
                                                       parent_frame=f"tf#/{parent}" if parent else "tf#/",
                                                       child_frame=root_frame), static=True)
        self._urdf[r.path] = {j.name: j for j in tree.joints() if j.joint_type != "fixed"}

    def _log_joints(self, r: tm.JointAngles) -> None:
        joints = self._urdf.get(r.path)
        if joints is None:
            return
        for name, value in r.angles.items():
            joint = joints.get(name)
            if joint is not None:
                self._buffer(f"{r.path}/joints/{name}", float(value),
                             lambda rows, j=joint: j.compute_transform_columns(rows, clamp=False))


def read_rows(path: str | Path, entity: str, static: bool = False) -> list[dict[str, Any]]:
    """Rows logged on ``entity`` in a recording (read with ``RrdReader``), sorted by tick.

    Each row maps column names to values: ``tick`` (int), ``sim_time`` (s), ``log_time`` (s
    since the epoch), component columns by their name (``TextLog:text``; ``AnyValues`` fields
    by field name). Single-element lists are unwrapped. Works without a footer (streams).
    """
    import warnings

    import pyarrow as pa

    with warnings.catch_warnings():  # "no footer" is reported by RunSummary.complete instead
        warnings.simplefilter("ignore")
        reader = rr.chunk.RrdReader(str(path))
    rows: list[dict[str, Any]] = []
    for chunk in reader.stream().filter(content=entity, is_static=static).to_chunks():
        batch = chunk.to_record_batch()
        cols: dict[str, list[Any]] = {}
        for name, column in zip(batch.schema.names, batch.columns, strict=True):
            if name.startswith("rerun.controls"):
                continue
            if pa.types.is_timestamp(column.type) or pa.types.is_duration(column.type):
                cols[name] = [None if v is None else v / 1e9 for v in column.cast(pa.int64()).to_pylist()]
            else:
                cols[name] = column.to_pylist()
        for i in range(batch.num_rows):
            row = {}
            for name, values in cols.items():
                value = values[i]
                if isinstance(value, list) and len(value) == 1:
                    value = value[0]
                row[name] = value
            rows.append(row)
    rows.sort(key=lambda row: (row.get("tick") or 0, row.get("log_time") or 0))
    return rows
