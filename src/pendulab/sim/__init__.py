"""Simulation: signals, non-idealities, the engine, Trajectory, batch runs.

>>> from pendulab.sim import simulate, Simulator, signals, nonideal
"""

from pendulab.sim import nonideal, signals
from pendulab.sim.engine import OpenLoop, Simulator, simulate
from pendulab.sim.events import Event, Limit
from pendulab.sim.nonideal import NonIdealities
from pendulab.sim.trajectory import Trajectory

__all__ = [
    "Event",
    "Limit",
    "NonIdealities",
    "OpenLoop",
    "Simulator",
    "Trajectory",
    "nonideal",
    "signals",
    "simulate",
]
