"""What sessions compute once and share: a small cache keyed by the identity of the objects a
value is made from (a run's result, a planner flight).

A presenter's followers draw the very result objects the presenter's session delivered
(:mod:`.session.classroom`), so the plot's JSON and the scene's poses of one run are worth
computing once for the whole class, not once per browser. Keys are object identities (the
objects are kept alive by their entry, so an id is never reused while cached); values are
built outside the lock, so two sessions asking at once may both build one (harmless: the
same value).
"""

from __future__ import annotations

import collections
import threading
from typing import Any, Callable, Hashable, Sequence


class IdentityCache:
    """The newest ``capacity`` values, each keyed by the identities of the objects it was
    made from and an ordinary key."""

    def __init__(self, capacity: int = 16) -> None:
        self.capacity = capacity
        self._entries: collections.OrderedDict[tuple, tuple[Sequence[Any], Any]] = \
            collections.OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, sources: Sequence[Any], key: Hashable, build: Callable[[], Any]) -> Any:
        """The value made from ``sources`` (compared by identity) and ``key``; ``build()``
        makes it when it is not cached."""
        full = (tuple(id(s) for s in sources), key)
        with self._lock:
            entry = self._entries.get(full)
            if entry is not None:
                self._entries.move_to_end(full)
                self.hits += 1
                return entry[1]
            self.misses += 1
        value = build()
        with self._lock:
            self._entries[full] = (tuple(sources), value)  # keeps the sources alive
            self._entries.move_to_end(full)
            while len(self._entries) > self.capacity:
                self._entries.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._entries)
