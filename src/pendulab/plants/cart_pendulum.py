"""The textbook cart–pendulum of the slides (Geromel & Korogui, *Princípios de controle e
servomecanismo*, UNICAMP 2007, "Pêndulo invertido").

::

             m (point mass)
              o
               \\  l            φ measured from the horizontal (φ0 = +90° upright),
          θ >0  \\              θ = φ − π/2 (θ > 0: the mass moves toward −x)
        ─────────o─────────
        |    cart  M     |  ──► x     input: horizontal force F (N)
        |________________|
    ═══O════════════════O═══  frictionless

State [x, ẋ, θ, θ̇] (slides); equations (slides, after eliminating the rod tension T):

    (M + m) ẍ − m l sin φ φ̈ − m l cos φ φ̇² = F,     l φ̈ − sin φ ẍ + g cos φ = 0,

linearized at (x, φ) = (0, 90°) to (M + m) ẍ − m l θ̈ = F and l θ̈ − ẍ − g θ = 0.
pendulab derives them from the Lagrangian of the cart and the point mass at (x + l cos φ, l sin φ).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .base import LagrangianPlant, Signal
from .params import Parameters, Preset, param

if TYPE_CHECKING:
    from ..mechanics.system import MechanicalSystem

_SLIDES = "Geromel & Korogui, slides 'Pêndulo invertido' (M = 10 kg, m = 2 kg, l = 1 m, g = 9.8)"


@dataclass(frozen=True)
class CartPendulumParams(Parameters):
    """Cart mass, pendulum point mass and length; frictionless (damping zero by default)."""

    M: float = param(10.0, unit="kg", description="cart mass", source=_SLIDES)
    m: float = param(2.0, unit="kg", description="pendulum point mass", source=_SLIDES)
    l: float = param(1.0, unit="m", description="pendulum length", source=_SLIDES)
    g: float = param(9.8, unit="m/s²", description="gravitational acceleration", source=_SLIDES)
    b_x: float = param(0.0, unit="N·s/m", description="cart viscous friction", low_inclusive=True)
    b_theta: float = param(
        0.0, unit="N·m·s/rad", description="pivot viscous friction", low_inclusive=True
    )

    presets: ClassVar[dict[str, Preset]] = {"slides": Preset({}, _SLIDES)}


class CartPendulum(LagrangianPlant):
    """The slides' cart with a point-mass inverted pendulum; input F (N)."""

    name = "cart-pendulum"
    description = "Textbook cart with a point-mass inverted pendulum (slides)"
    Params = CartPendulumParams
    default_preset = "slides"
    inputs = (Signal("F", "N", "horizontal force on the cart"),)
    outputs = (
        Signal("x", "m", "cart position"),
        Signal("theta", "rad", "pendulum angle from upright, θ = φ − π/2"),
    )
    coordinates = ("x", "theta")
    state_layout = ("x", "x_dot", "theta", "theta_dot")
    state_units_map = {"x": "m", "x_dot": "m/s", "theta": "rad", "theta_dot": "rad/s"}
    operating_point = "upright"

    @staticmethod
    def system() -> MechanicalSystem:
        import sympy as sp
        import sympy.physics.mechanics as me

        from ..mechanics.system import MechanicalSystem, coordinate

        P = {n: sp.Symbol(n, positive=True) for n in CartPendulumParams.names()}
        xc = coordinate("x", "m", "cart position")
        th = coordinate("theta", "rad", "pendulum angle from upright")
        x, theta = xc.symbol, th.symbol
        t = me.dynamicsymbols._t
        phi = theta + sp.pi / 2
        N = me.ReferenceFrame("N")
        O = me.Point("O")
        cart = O.locatenew("cart", x * N.x)
        bob = cart.locatenew("bob", P["l"] * (sp.cos(phi) * N.x + sp.sin(phi) * N.y))
        v_cart = cart.pos_from(O).dt(N)
        v_bob = bob.pos_from(O).dt(N)
        T = sp.Rational(1, 2) * (P["M"] * v_cart.dot(v_cart) + P["m"] * v_bob.dot(v_bob))
        V = P["m"] * P["g"] * bob.pos_from(O).dot(N.y)
        D = sp.Rational(1, 2) * (P["b_x"] * x.diff(t) ** 2 + P["b_theta"] * theta.diff(t) ** 2)
        F = sp.Symbol("F")
        return MechanicalSystem(
            name="cart-pendulum",
            coordinates=(xc, th),
            kinetic=T,
            potential=V,
            dissipation=D,
            forces=(F, sp.Integer(0)),
            inputs=(F,),
            parameters=tuple(P.values()),
            outputs={"x": x, "theta": theta},
        )

    def equilibria(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {
            "upright": (np.zeros(4), np.zeros(1)),
            "hanging": (np.array([0.0, 0.0, np.pi, 0.0]), np.zeros(1)),
        }

    def geometry(self, x: Any) -> dict[str, np.ndarray]:
        """Cart centre and pendulum mass in the plane (m)."""
        X = self._as_state(x)
        xc, th = X[..., 0], X[..., 2]
        cart = np.stack([xc, np.zeros_like(xc)], axis=-1)
        bob = cart + self.params.l * np.stack([-np.sin(th), np.cos(th)], axis=-1)  # type: ignore[attr-defined]
        return {"cart": cart, "pivot": cart.copy(), "tip": bob}
