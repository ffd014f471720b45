"""The learning store: round trip, a store for another demonstration starts over, malformed
files are refused with the line, writes are atomic under a lock."""

from __future__ import annotations

import numpy as np
import pytest

from skills.pih.control import OffsetTable
from skills.pih.learning import LearningFileError, LearningState, load_learning, save_learning


def state() -> LearningState:
    values = np.zeros((5, 6))
    values[2] = [0.001, -0.0005, 0.0002, 0.001, 0.0, -0.002]
    return LearningState("task", "abc", OffsetTable(0.04, values), 2,
                         [{"cycle": 1, "execution_time_s": 15.0}, {"cycle": 2, "execution_time_s": 14.5}])


def test_round_trip(tmp_path):
    path = tmp_path / "sub" / "learn.yaml"
    save_learning(path, state())
    back, note = load_learning(path, "task", "abc")
    assert back.cycles == 2 and back.offsets is not None and np.allclose(back.offsets.values, state().offsets.values)
    assert back.history[1]["execution_time_s"] == 14.5 and "2 learning cycle(s)" in note
    assert not list(path.parent.glob(".*.tmp")), "no temporary file left behind"


def test_another_demonstration_starts_over(tmp_path):
    path = tmp_path / "learn.yaml"
    save_learning(path, state())
    fresh, note = load_learning(path, "task", "another")
    assert fresh.offsets is None and fresh.cycles == 0 and "starts over" in note
    fresh, note = load_learning(tmp_path / "none.yaml", "task", "abc")
    assert fresh.cycles == 0 and "first cycle" in note


@pytest.mark.parametrize(("old", "new", "message"), [
    ("cycles: 2", "cycles: two", r":\d+:\d+: field 'cycles': expected a whole number"),
    ("version: 1", "version: 7", "field 'version': expected 1"),
    ("sample_dt_s: 0.04", "sample_dt_s: .nan", "field 'sample_dt_s': expected a number"),
    ("- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "- [0.0, 0.0, 0.0]", "offsets"),
    ("task: task", "task: task\ncolour: red", "field 'colour': unknown field"),
])
def test_malformed_files_are_refused(tmp_path, old, new, message):
    path = tmp_path / "learn.yaml"
    save_learning(path, state())
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(LearningFileError, match=message):
        load_learning(path, "task", "abc")


def test_a_held_lock_is_waited_for_then_refused(tmp_path, monkeypatch):
    import fcntl
    import os

    from skills.pih import learning

    path = tmp_path / "learn.yaml"
    fd = os.open(tmp_path / "learn.yaml.lock", os.O_CREAT | os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX)
    monkeypatch.setattr(learning, "LOCK_TIMEOUT_S", 0.2)
    try:
        with pytest.raises(LearningFileError, match="holds"):
            learning.save_learning(path, state())
    finally:
        os.close(fd)
    learning.save_learning(path, state())
    assert path.exists()
