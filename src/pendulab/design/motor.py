"""The slides' integral speed controller for the DC motor with load (slides 003, "Motor de corrente
contínua"): C(s) = 0.25/s on the speed error, reference r = 50 rad/s.

The slides contrast it with open-loop control: a constant voltage V0 chosen for b = 1.0 N·m·s/rad
gives 50 rad/s only for that friction, while for b ∈ {0.5, 1.5} "a velocidade de regime se altera";
with C(s) = 0.25/s "a velocidade de regime não se altera" — the loop is type 1, so the steady speed
equals the reference for every stable plant, only the transient changes. :func:`integral_speed_control`
designs the loop for one plant (one friction value) and :func:`open_loop_voltage` gives V0; a friction
sweep is a loop over plants (see the tests).

The slides give no motor numbers; the plant is whatever speed transfer function ν/V (rad/(V·s)) is
passed, e.g. from ``get_plant("dc-motor", preset="slides")`` or from the slides' model
L di/dt + R i = V − K c ν, (Jc + Jm c²) ν̇ + b ν = c K i:  ν/V = cK / ((Ls + R)((Jc + Jm c²)s + b) + c²K²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DesignError, SpecificationError
from ._siso import closed_loop_error_feedback, positive, response, siso_tf, stable_or_raise
from .result import DesignResult, Quantity, SpecCheck, frozen_mapping

__all__ = ["SpeedControlDesign", "integral_speed_control", "open_loop_voltage"]


@dataclass(frozen=True)
class SpeedControlDesign(DesignResult):
    """u = ki ∫(r − ν) dt."""

    def controller(self, **kwargs: Any) -> Any:
        """The matching :class:`pendulab.control.PID` (kp = kd = 0, ki), passed keyword arguments
        (``measure`` = the speed state)."""
        from ..control import PID

        return PID(0.0, self.gains["ki"], 0.0, 0.0, **kwargs)


def _dc_gain(G: Any) -> float:
    p = np.asarray(G.poles(), dtype=complex)
    if np.any(np.abs(p) == 0.0) or np.any(p.real >= 0):
        raise DesignError(
            f"the motor speed plant must be stable with finite DC gain; poles {np.round(p, 6).tolist()}"
        )
    g0 = float(np.real(complex(G(0.0))))
    if not (math.isfinite(g0) and g0 > 0.0):
        raise DesignError(f"the motor speed plant must have DC gain > 0; got {g0!r}")
    return g0


def open_loop_voltage(*, plant: Any, reference: float = 50.0) -> float:
    """Constant voltage V0 = r/G(0) (V) that gives the speed ``reference`` (rad/s) in open loop."""
    G = siso_tf(plant)
    r = float(reference)
    if not (math.isfinite(r) and r != 0.0):
        raise SpecificationError(f"reference = {reference!r} rad/s must be finite and non-zero")
    return r / _dc_gain(G)


def integral_speed_control(
    *, plant: Any, ki: float = 0.25, reference: float = 50.0
) -> SpeedControlDesign:
    """The slides' integral controller C(s) = ki/s (ki = 0.25 V/rad) around a motor speed plant.

    Returns the closed loop r → [ν, V] (unit step scaled by ``reference`` in the metrics), with the
    check "steady-state speed = reference" and the transient metrics of the response.

    Raises SpecificationError (ki ≤ 0, bad reference), DesignError (plant not stable / DC gain ≤ 0,
    or the integral loop unstable for this ki — the message says so).
    """
    import control

    G = siso_tf(plant)
    k = positive("integral gain ki", ki, "V/rad")
    r = float(reference)
    if not (math.isfinite(r) and r > 0.0):
        raise SpecificationError(f"reference = {reference!r} rad/s must be positive and finite")
    g0 = _dc_gain(G)
    C = control.tf([k], [1.0, 0.0])
    cl = closed_loop_error_feedback(C, G, y="nu", u="V", r="r")
    stable_or_raise(cl, "integral speed")
    resp = response(cl)
    v_inf = r * float(np.real(control.dcgain(cl)[0, 0]))
    u_inf = r * float(np.real(control.dcgain(cl)[1, 0]))
    rows = (
        SpecCheck("steady-state speed", "==", r, v_inf, "rad/s", rtol=1e-9,
                  note="slides: ν_perm = 50 rad/s for every b"),
    )
    inter = [
        ("G0", Quantity(g0, "rad/(V·s)", "plant DC gain ν/V at s = 0")),
        ("plant_poles", Quantity(np.asarray(G.poles()), "1/s", "slides' motor model")),
        ("slowest_time_constant", Quantity(float(1.0 / np.min(-np.asarray(G.poles()).real)), "s",
                                           "slides: about 1 s")),
        ("V0_open_loop", Quantity(r / g0, "V", "open-loop voltage for ν = r (slides)")),
        ("V_steady", Quantity(u_inf, "V", "closed-loop steady voltage (= V0)")),
        ("closed_loop_poles", Quantity(np.asarray(cl.poles()), "1/s", "1 + C G = 0")),
    ]
    return SpeedControlDesign(
        method="integral-speed",
        source="slides 003, DC motor",
        gains=frozen_mapping({"ki": k}),
        intermediate=frozen_mapping(inter),
        law="V = ki·∫(r − ν) dt,  C(s) = ki/s  (slides: C(s) = 0.25/s)",
        closed_loop=cl,
        checks=rows,
        response=resp,
    )
