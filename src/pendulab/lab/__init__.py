"""The real-time lab: paced sessions with live actions, the safety supervisor, the run store.

>>> from pendulab.lab import LabScenario, LabSession, RunStore          # doctest: +SKIP
>>> with LabSession(LabScenario(plant, law, x0=[0, 0.05, 0, 0]), store=RunStore(path)) as s:
...     s.start(); s.set_reference(0.1); s.poke("alpha", 0.5)           # doctest: +SKIP

:mod:`~pendulab.lab.session` (LabScenario, LabSession, LabRun), :mod:`~pendulab.lab.actions` (the
live actions and :func:`replay`), :mod:`~pendulab.lab.supervisor` (watchdogs, saturation count),
:mod:`~pendulab.lab.store` (SQLite run records).
"""

from pendulab.lab.actions import ACTIONS, DESIGNS, Action, AppliedAction, make_action, replay, replay_run
from pendulab.lab.session import Frame, LabRun, LabScenario, LabSession, Subscription, Ticket
from pendulab.lab.store import Layout, RunInfo, RunStore, RunWriter
from pendulab.lab.supervisor import InputLimit, SaturationCounter, Supervisor

__all__ = [
    "ACTIONS",
    "DESIGNS",
    "Action",
    "AppliedAction",
    "Frame",
    "InputLimit",
    "LabRun",
    "LabScenario",
    "LabSession",
    "Layout",
    "RunInfo",
    "RunStore",
    "RunWriter",
    "SaturationCounter",
    "Subscription",
    "Supervisor",
    "Ticket",
    "make_action",
    "replay",
    "replay_run",
]
