"""One lab session per browser tab, over the lab's :class:`~pendulab.lab.SessionManager`.

The lab's manager owns the sessions of the server — the cap and admission control (a full lab, or
a machine already behind real time, refuses a new session with :class:`~pendulab.lab.LabFullError`
saying why), the end of idle sessions, each session's CPU budget.  :class:`TabSessions` adds what
the browser needs: the session of each tab (keyed by its NiceGUI client id; a new scenario in the
same tab replaces it, closing the tab closes it), user activity counted from the page, and "record
off" for the run on screen — marked to be deleted from the store as soon as it has ended (stopped,
reset, tab closed); :meth:`hidden_runs` lists those still going so the runs page does not show them.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

from pendulab.errors import LabError
from pendulab.lab import LabFullError, SessionManager
from pendulab.lab.manager import cores, default_capacity

#: the page's name for a refused session (the lab's error)
LabFull = LabFullError

#: browser tabs per core a lab server admits by default: below the lab's measured capacity of
#: bare sessions (:data:`pendulab.lab.manager.SESSIONS_PER_CORE`, 25) because each tab also costs
#: the web server its frames (about 0.015 core a tab, benchmarks/browser_lab.py; docs/lab.md)
TABS_PER_CORE = 10


def default_tabs() -> int:
    """The default cap of a lab server: :data:`TABS_PER_CORE` × the cores, at most the lab's own."""
    return min(TABS_PER_CORE * cores(), default_capacity())


@dataclass
class Slot:
    key: str
    session: Any | None = None  # LabSession once created
    discard: set[int] = field(default_factory=set)


class TabSessions:
    """The sessions of one lab server by tab (see the module docstring)."""

    def __init__(self, store: Any, *, max_sessions: int | None = None, idle_timeout: float = 900.0) -> None:
        self.store = store
        cap = default_tabs() if max_sessions is None else max_sessions
        self.manager = SessionManager(store, max_sessions=cap, idle_timeout=idle_timeout)
        self._slots: dict[str, Slot] = {}
        self._lock = threading.Lock()

    @property
    def max_sessions(self) -> int:
        return int(self.manager.max_sessions)

    @property
    def idle_timeout(self) -> float:
        return float(self.manager.idle_timeout or 0.0)

    @property
    def count(self) -> int:
        return len(self.manager.sessions)

    def open(self, key: str, scenario: Any, *, name: str = "", rate: float = 1.0) -> Any:
        """The new session of tab ``key`` (its old one closed first); LabFull when refused.
        Blocking (building a session loads its kernel): call it from a worker thread."""
        self.close(key)
        session = self.manager.open(scenario, name=name, rate=rate)
        with self._lock:
            self._slots[key] = Slot(key, session)
        return session

    def get(self, key: str) -> Any | None:
        """The tab's session, None when there is none or it has ended (idle, closed)."""
        with self._lock:
            slot = self._slots.get(key)
        if slot is None or slot.session is None or slot.session.state == "closed":
            return None
        return slot.session

    def touch(self, key: str) -> None:
        s = self.get(key)
        if s is not None:
            self.manager.touch(s)

    def discard(self, key: str, run_id: int | None, on: bool) -> None:
        """Mark (or unmark) run ``run_id`` of tab ``key`` to be deleted when it ends."""
        if run_id is None:
            return
        with self._lock:
            slot = self._slots.get(key)
            if slot is None:
                return
            (slot.discard.add if on else slot.discard.discard)(int(run_id))
        self.purge(key)

    def purge(self, key: str) -> None:
        """Delete the discarded runs of tab ``key`` that have ended."""
        with self._lock:
            slot = self._slots.get(key)
            if slot is None:
                return
            s = slot.session
            live = s is not None and s.state in ("running", "paused", "idle")
            current = None if s is None else s.run_id
            ended = [r for r in slot.discard if not (r == current and live)]
            slot.discard.difference_update(ended)
        for r in ended:
            self._delete(r)

    def _delete(self, run_id: int) -> None:
        try:
            self.store.delete(run_id)
        except (LabError, ValueError):
            pass  # already gone

    def hidden_runs(self) -> set[int]:
        with self._lock:
            return {r for s in self._slots.values() for r in s.discard}

    def close(self, key: str, reason: str = "the tab was closed") -> None:
        with self._lock:
            slot = self._slots.pop(key, None)
        if slot is None:
            return
        if slot.session is not None:
            self.manager.close(slot.session, reason)
        for r in list(slot.discard):
            self._delete(r)

    def close_all(self) -> None:
        with self._lock:
            keys = list(self._slots)
        for k in keys:
            self.close(k, "the lab server is shutting down")
        self.manager.shutdown()


__all__ = ["TABS_PER_CORE", "LabFull", "Slot", "TabSessions", "default_tabs"]
