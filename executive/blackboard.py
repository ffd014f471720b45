"""The run's blackboard: named values shared between states, one per run (never global).

A skill sees it through a :class:`BlackboardView` limited to the keys it declared, so the
load-time data-flow check (:mod:`executive.checks`) holds at run time too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any

from executive.errors import BlackboardError


class Blackboard:
    """Key -> value store of one run. ``on_write(key, value)`` observes every write."""

    def __init__(self, initial: Mapping[str, Any] | None = None,
                 on_write: Callable[[str, Any], None] | None = None) -> None:
        self._data: dict[str, Any] = dict(initial or {})
        self._on_write = on_write

    def __contains__(self, key: object) -> bool:
        return key in self._data

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def get(self, key: str, default: Any = None) -> Any:
        return self._data.get(key, default)

    def set(self, key: str, value: Any) -> None:
        self._data[key] = value
        if self._on_write is not None:
            self._on_write(key, value)

    def snapshot(self) -> dict[str, Any]:
        """A shallow copy of every key and value."""
        return dict(self._data)

    def view(self, owner: str, reads: frozenset[str], writes: frozenset[str]) -> BlackboardView:
        """A view for ``owner`` (a state path) allowed to read ``reads | writes`` and write
        ``writes``."""
        return BlackboardView(self, owner, reads | writes, writes)


class BlackboardView:
    """What a skill sees of the blackboard. Undeclared access raises BlackboardError."""

    __slots__ = ("_bb", "_owner", "_reads", "_writes")

    def __init__(self, bb: Blackboard, owner: str, reads: frozenset[str], writes: frozenset[str]) -> None:
        self._bb = bb
        self._owner = owner
        self._reads = reads
        self._writes = writes

    def __getitem__(self, key: str) -> Any:
        if key not in self._reads:
            raise BlackboardError(f"state '{self._owner}' read blackboard key '{key}' that its skill "
                                  f"does not declare; declared: {', '.join(sorted(self._reads)) or 'none'}")
        if key not in self._bb:
            raise BlackboardError(f"state '{self._owner}' read blackboard key '{key}' before any "
                                  "state wrote it")
        return self._bb.get(key)

    def get(self, key: str, default: Any = None) -> Any:
        """Like ``[key]`` but returns ``default`` when no state has written it yet."""
        if key not in self._reads:
            return self[key]
        return self._bb.get(key, default)

    def __contains__(self, key: object) -> bool:
        return key in self._reads and key in self._bb

    def __setitem__(self, key: str, value: Any) -> None:
        if key not in self._writes:
            raise BlackboardError(f"state '{self._owner}' wrote blackboard key '{key}' that its skill "
                                  f"does not declare; declared writes: {', '.join(sorted(self._writes)) or 'none'}")
        self._bb.set(key, value)
