"""A bounded drop-oldest buffer between the network threads and the work thread."""

from __future__ import annotations

import threading
from collections import deque


class Ring:
    """``put`` never blocks: when full the oldest item is dropped (counted in ``dropped``); ``get`` waits."""

    def __init__(self, size: int):
        self._q: deque = deque()
        self.size = size
        self.dropped = 0
        self._cond = threading.Condition()

    def put(self, item) -> None:
        with self._cond:
            if len(self._q) >= self.size:
                self._q.popleft()
                self.dropped += 1
            self._q.append(item)
            self._cond.notify()

    def get(self, timeout: float):
        """The oldest item, or None after ``timeout`` seconds."""
        with self._cond:
            if not self._q and not self._cond.wait(timeout):
                return None
            return self._q.popleft() if self._q else None

    def drain(self, max_items: int) -> list:
        """Up to ``max_items`` of the oldest items, without waiting (a burst for the work thread)."""
        with self._cond:
            n = min(max_items, len(self._q))
            return [self._q.popleft() for _ in range(n)]

    def __len__(self) -> int:
        return len(self._q)
