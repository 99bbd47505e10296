"""A double inverted pendulum on a cart — an example of a user-defined plant.

None of the source documents has this rig; it shows that a new plant needs only its parameters,
its Lagrangian (kinetic and potential energy, Rayleigh dissipation, generalized input forces) and
its state order, and then has the whole :class:`~pendulab.plants.Plant` interface: rhs, implicit
form, exact linearization, equilibria, energy, geometry and compiled code for the engine.

::

                 o  m2 (point mass)
                / l2        θ1, θ2: absolute angles from upright, CCW positive
               o  m1 (point mass)
              / l1
        ─────o─────
        |  cart M  |  ──► x     input: force F (N)
    ════O══════════O════

State [x, θ1, θ2, ẋ, θ̇1, θ̇2].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .base import LagrangianPlant, Signal
from .params import Parameters, Preset, param

if TYPE_CHECKING:
    from ..mechanics.system import MechanicalSystem


@dataclass(frozen=True)
class DoublePendulumCartParams(Parameters):
    """Cart and two point-mass links (SI units); values of a small lab-scale rig (chosen)."""

    M: float = param(1.0, unit="kg", description="cart mass")
    m1: float = param(0.2, unit="kg", description="first link end mass")
    m2: float = param(0.2, unit="kg", description="second link end mass")
    l1: float = param(0.3, unit="m", description="first link length")
    l2: float = param(0.3, unit="m", description="second link length")
    b_x: float = param(0.0, unit="N·s/m", description="cart viscous friction", low_inclusive=True)
    b_j: float = param(
        0.0, unit="N·m·s/rad", description="viscous friction of each joint", low_inclusive=True
    )
    g: float = param(9.81, unit="m/s²", description="gravitational acceleration")

    presets: ClassVar[dict[str, Preset]] = {
        "example": Preset({}, "an example rig (chosen values, not from a document)")
    }


class DoublePendulumCart(LagrangianPlant):
    """Double inverted pendulum on a cart (example of a user-defined plant)."""

    name = "double-pendulum-cart"
    description = "Double inverted pendulum on a cart (example user-defined plant)"
    Params = DoublePendulumCartParams
    default_preset = "example"
    inputs = (Signal("F", "N", "force on the cart"),)
    outputs = (
        Signal("x", "m", "cart position"),
        Signal("theta1", "rad", "first link angle"),
        Signal("theta2", "rad", "second link angle"),
    )
    coordinates = ("x", "theta1", "theta2")
    state_layout = ("x", "theta1", "theta2", "x_dot", "theta1_dot", "theta2_dot")
    state_units_map = {
        "x": "m", "theta1": "rad", "theta2": "rad",
        "x_dot": "m/s", "theta1_dot": "rad/s", "theta2_dot": "rad/s",
    }
    operating_point = "upright"

    @staticmethod
    def system() -> MechanicalSystem:
        import sympy as sp
        import sympy.physics.mechanics as me

        from ..mechanics.system import MechanicalSystem, coordinate

        P = {n: sp.Symbol(n, positive=True) for n in DoublePendulumCartParams.names()}
        cx = coordinate("x", "m", "cart position")
        c1 = coordinate("theta1", "rad", "first link angle from upright")
        c2 = coordinate("theta2", "rad", "second link angle from upright")
        x, a1, a2 = cx.symbol, c1.symbol, c2.symbol
        t = me.dynamicsymbols._t
        N = me.ReferenceFrame("N")
        O = me.Point("O")
        cart = O.locatenew("cart", x * N.x)
        p1 = cart.locatenew("p1", P["l1"] * (-sp.sin(a1) * N.x + sp.cos(a1) * N.y))
        p2 = p1.locatenew("p2", P["l2"] * (-sp.sin(a2) * N.x + sp.cos(a2) * N.y))
        bodies = [(cart, P["M"]), (p1, P["m1"]), (p2, P["m2"])]
        T = sum(
            (sp.Rational(1, 2) * m * pt.pos_from(O).dt(N).dot(pt.pos_from(O).dt(N))
             for pt, m in bodies),
            sp.Integer(0),
        )
        V = P["g"] * (P["m1"] * p1.pos_from(O).dot(N.y) + P["m2"] * p2.pos_from(O).dot(N.y))
        D = sp.Rational(1, 2) * (
            P["b_x"] * x.diff(t) ** 2
            + P["b_j"] * a1.diff(t) ** 2
            + P["b_j"] * (a2.diff(t) - a1.diff(t)) ** 2
        )
        F = sp.Symbol("F")
        return MechanicalSystem(
            name="double-pendulum-cart",
            coordinates=(cx, c1, c2),
            kinetic=T,
            potential=V,
            dissipation=D,
            forces=(F, sp.Integer(0), sp.Integer(0)),
            inputs=(F,),
            parameters=tuple(P.values()),
            outputs={"x": x, "theta1": a1, "theta2": a2},
        )

    def equilibria(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        z = np.zeros(1)
        return {
            "upright": (np.zeros(6), z),
            "hanging": (np.array([0.0, np.pi, np.pi, 0, 0, 0]), z),
            "first-down": (np.array([0.0, np.pi, 0.0, 0, 0, 0]), z),
        }

    def geometry(self, x: Any) -> dict[str, np.ndarray]:
        X = self._as_state(x)
        p = self.params
        xc, a1, a2 = X[..., 0], X[..., 1], X[..., 2]
        cart = np.stack([xc, np.zeros_like(xc)], axis=-1)
        j1 = cart + p.l1 * np.stack([-np.sin(a1), np.cos(a1)], axis=-1)  # type: ignore[attr-defined]
        j2 = j1 + p.l2 * np.stack([-np.sin(a2), np.cos(a2)], axis=-1)  # type: ignore[attr-defined]
        return {"cart": cart, "pivot": cart.copy(), "joint": j1, "tip": j2}
