"""Exceptions cross process boundaries (a campaign's workers send them to the parent): each one
with its own constructor pickles back to the same message. (A MissionError once came back with
one 'problem' per character of its message.)"""

from __future__ import annotations

import pickle

import pytest

from executive.errors import Diagnostic, MissionError
from perception.errors import NotFoundReason, TagNotFound
from perception.pointcloud.types import NotFoundCause, PartNotFound


@pytest.mark.parametrize("exc", [
    MissionError([Diagnostic("m.yaml", 3, 4, "expected a number, found 'x'"), Diagnostic("m.yaml", 9, 1, "b")]),
    TagNotFound(list(NotFoundReason)[0], "12 matches, expected 20"),
    PartNotFound(list(NotFoundCause)[0], "no cluster of the model's size"),
])
def test_round_trip_keeps_the_message_and_fields(exc: Exception) -> None:
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is type(exc) and str(back) == str(exc)
    assert vars(back) == vars(exc)
