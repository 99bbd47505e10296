"""Controller laws that run in a loop (state feedback, PV, PID, any LTI compensator).

Each law is continuous or discrete (zero-order hold at its own sample time, discretized by zoh,
tustin or euler) and reduces to float64 state-space arrays (:class:`Realization`) that the compiled
simulation engine evaluates.  Sign convention: u = −K x.
"""

from pendulab.control.base import METHODS, ControlLaw, PlantSignature, Realization
from pendulab.control.lti import LTICompensator
from pendulab.control.pid import PID, PV
from pendulab.control.statefeedback import StateFeedback

__all__ = [
    "METHODS",
    "ControlLaw",
    "LTICompensator",
    "PID",
    "PV",
    "PlantSignature",
    "Realization",
    "StateFeedback",
]
