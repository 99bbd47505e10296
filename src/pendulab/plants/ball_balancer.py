"""Quanser 2D ball balancer, one axis and both axes (paper `001`: dos Santos & de Oliveira,
*Projeto de controladores para sistemas lineares em tempo contínuo*, eqs 3–6, Table 1).

::

          ball (mb, rb, Jb = 2/5 mb rb²), position d along the plate (+ right)
              ●
     ═════════════════════════  plate, length L_plate, pivoted at its centre, tilt β
          ▲ pivot        │ link at L_plate/2 from the pivot
                         ○── servo arm r_arm, angle θ (+ raises the right edge)
                     servo (τ θ̈ + θ̇ = Km Vm)

State per axis [d, ḋ, θ, θ̇] (paper eq. 3); input the servo voltage Vm. The plate tilt follows
the servo through the link geometry sin β = (2 r_arm / L_plate) sin θ, so for small angles
β ≈ (2 r_arm/L_plate) θ and the paper's eq. (4) d̈ = K_bb θ with
K_bb = 2 mb g r_arm rb² / (L_plate (mb rb² + Jb)) follows.

The ball rolls without slipping on the plate: T = ½ mb (ḋ² + d² β̇²) + ½ Jb (ḋ/rb)² (spin relative
to the plate, as in the Quanser model), V = −mb g d sin β. The servo is a driven coordinate: its
equation is the identified first-order law τ θ̈ + θ̇ = Km Vm (paper eq. 5), so the ball does not
load it. The ball leaves the plate at |d| = L_plate/2.

Table 1 prints τ = 0.00285 s, but the paper's own A(4,4) = −35.08 and B(4) = 61.75 need
τ = 0.0285 s (1/0.0285 = 35.09, 1.76/0.0285 = 61.75): the table misprints τ. The paper also
rounds K_bb = 1.2944 to 1.3 and uses 1.3 in A; pendulab derives K_bb and reports the 0.4 %
difference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .base import LagrangianPlant, Signal
from .params import Parameters, Preset, RelationError, first_bad, param, value_at

if TYPE_CHECKING:
    import sympy as sp

    from ..mechanics.system import MechanicalSystem

_TABLE1 = "paper 001, Table 1 (τ corrected to 0.0285 s, see the module docstring)"


@dataclass(frozen=True)
class BallBalancerParams(Parameters):
    """Ball, plate and servo constants of one axis (SI units)."""

    mb: float = param(0.003, unit="kg", description="ball mass", source=_TABLE1)
    rb: float = param(0.0196, unit="m", description="ball radius", source=_TABLE1)
    r_arm: float = param(0.0254, unit="m", description="servo arm length", source=_TABLE1)
    L_plate: float = param(0.275, unit="m", description="plate length", source=_TABLE1)
    Km: float = param(1.76, unit="rad/(s·V)", description="servo velocity gain", source=_TABLE1)
    tau: float = param(0.0285, unit="s", description="servo time constant", source=_TABLE1)
    g: float = param(9.81, unit="m/s²", description="gravitational acceleration")
    V_max: float = param(10.0, unit="V", description="servo amplifier limit")
    frame_rate: float = param(30.0, unit="Hz", description="overhead camera frame rate")

    presets: ClassVar[dict[str, Preset]] = {"paper": Preset({}, _TABLE1)}

    def _check_relations(self) -> None:
        r_arm, rb, L = (np.asarray(v, dtype=np.float64) for v in (self.r_arm, self.rb, self.L_plate))
        i = first_bad(~(2.0 * r_arm < L))
        if i is not None:
            a, b = value_at(r_arm, i), value_at(L, i)
            raise RelationError(
                f"parameters r_arm = {a!r} m and L_plate = {b!r} m are not allowed "
                "together: the link geometry sin β = (2 r_arm / L_plate) sin θ gives a plate angle β for "
                f"every servo angle θ only when 2 r_arm < L_plate, i.e. r_arm < {b / 2:g} m", i
            )
        i = first_bad(~(2.0 * rb < L))
        if i is not None:
            a, b = value_at(rb, i), value_at(L, i)
            raise RelationError(
                f"parameters rb = {a!r} m and L_plate = {b!r} m are not allowed together: "
                f"the ball must fit on the plate, 2 rb < L_plate (rb < {b / 2:g} m)", i
            )

    @property
    def Jb(self) -> float:
        """Ball moment of inertia, solid sphere 2/5 mb rb² (kg·m²)."""
        return 0.4 * self.mb * self.rb**2

    @property
    def K_bb(self) -> float:
        """Paper eq. (4) gain 2 mb g r_arm rb² / (L_plate (mb rb² + Jb)) (m/(s²·rad))."""
        return 2 * self.mb * self.g * self.r_arm * self.rb**2 / (
            self.L_plate * (self.mb * self.rb**2 + self.Jb)
        )

    @property
    def d_max(self) -> float:
        """Ball position at which it leaves the plate, L_plate/2 (m)."""
        return self.L_plate / 2


def _axis(P: dict[str, sp.Symbol], suffix: str) -> tuple[Any, ...]:
    """Coordinates, T, V, driven law and output of one axis."""
    import sympy as sp
    import sympy.physics.mechanics as me

    from ..mechanics.system import coordinate

    dc = coordinate(f"d{suffix}", "m", "ball position on the plate")
    tc = coordinate(f"theta{suffix}", "rad", "servo angle")
    d, th = dc.symbol, tc.symbol
    t = me.dynamicsymbols._t
    Jb = sp.Rational(2, 5) * P["mb"] * P["rb"] ** 2
    beta = sp.asin(2 * P["r_arm"] / P["L_plate"] * sp.sin(th))
    beta_dot = sp.diff(beta, t)
    T = sp.Rational(1, 2) * P["mb"] * (d.diff(t) ** 2 + d**2 * beta_dot**2)
    T += sp.Rational(1, 2) * Jb * (d.diff(t) / P["rb"]) ** 2
    V = -P["mb"] * P["g"] * d * sp.sin(beta)
    Vm = sp.Symbol(f"Vm{suffix}")
    driven = {tc.name: (P["tau"], P["Km"] * Vm - th.diff(t))}
    return dc, tc, T, V, Vm, driven


class BallBalancer(LagrangianPlant):
    """One axis of the 2D ball balancer. State [d, ḋ, θ, θ̇], input Vm (V), output d (m)."""

    name = "ball-balancer"
    description = "Quanser 2D ball balancer, one axis (paper 001, eqs 3–6)"
    Params = BallBalancerParams
    default_preset = "paper"
    inputs = (Signal("Vm", "V", "servo voltage"),)
    outputs = (Signal("d", "m", "ball position"),)
    coordinates = ("d", "theta")
    state_layout = ("d", "d_dot", "theta", "theta_dot")
    state_units_map = {"d": "m", "d_dot": "m/s", "theta": "rad", "theta_dot": "rad/s"}
    operating_point = "level"

    @staticmethod
    def system() -> MechanicalSystem:
        import sympy as sp

        from ..mechanics.system import MechanicalSystem

        P = {n: sp.Symbol(n, positive=True) for n in BallBalancerParams.names()}
        dc, tc, T, V, Vm, driven = _axis(P, "")
        return MechanicalSystem(
            name="ball-balancer",
            coordinates=(dc, tc),
            kinetic=T,
            potential=V,
            inputs=(Vm,),
            parameters=tuple(P.values()),
            driven=driven,
            outputs={"d": dc.symbol},
        )

    @property
    def input_limit(self) -> float | None:
        return self.params.V_max  # type: ignore[attr-defined,no-any-return]

    def equilibria(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {"level": (np.zeros(4), np.zeros(1))}

    def plate_angle(self, theta: Any) -> np.ndarray:
        """Plate tilt β = asin((2 r_arm / L_plate) sin θ) (rad)."""
        p = self.params
        return np.arcsin(2 * p.r_arm / p.L_plate * np.sin(theta))  # type: ignore[attr-defined,no-any-return]

    def geometry(self, x: Any) -> dict[str, np.ndarray]:
        """Plate ends, ball centre and servo arm tip in the vertical plane (m)."""
        X = self._as_state(x)
        p = self.params
        d, th = X[..., 0], X[..., 2]
        beta = self.plate_angle(th)
        along = np.stack([np.cos(beta), np.sin(beta)], axis=-1)
        normal = np.stack([-np.sin(beta), np.cos(beta)], axis=-1)
        half = p.L_plate / 2  # type: ignore[attr-defined]
        servo = np.array([half, -2 * p.r_arm])  # type: ignore[attr-defined]
        arm = servo + p.r_arm * np.stack([np.cos(th), np.sin(th)], axis=-1)  # type: ignore[attr-defined]
        return {
            "plate_left": -half * along,
            "plate_right": half * along,
            "ball": d[..., None] * along + p.rb * normal,  # type: ignore[attr-defined]
            "servo": np.broadcast_to(servo, arm.shape).copy(),
            "arm_tip": arm,
        }


class BallBalancer2D(LagrangianPlant):
    """Both axes of the 2D ball balancer as two decoupled axes (paper: "per axis").

    State [d_x, ḋ_x, θ_x, θ̇_x, d_y, ḋ_y, θ_y, θ̇_y]; inputs Vm_x, Vm_y; outputs d_x, d_y.
    The coupling of the two tilts through the plate's orientation is neglected, as in the
    Quanser model the paper uses.
    """

    name = "ball-balancer-2d"
    description = "Quanser 2D ball balancer, both axes (paper 001)"
    Params = BallBalancerParams
    default_preset = "paper"
    inputs = (Signal("Vm_x", "V", "x servo voltage"), Signal("Vm_y", "V", "y servo voltage"))
    outputs = (Signal("d_x", "m", "ball x position"), Signal("d_y", "m", "ball y position"))
    coordinates = ("d_x", "theta_x", "d_y", "theta_y")
    state_layout = (
        "d_x", "d_x_dot", "theta_x", "theta_x_dot", "d_y", "d_y_dot", "theta_y", "theta_y_dot",
    )
    state_units_map = {
        "d_x": "m", "d_x_dot": "m/s", "theta_x": "rad", "theta_x_dot": "rad/s",
        "d_y": "m", "d_y_dot": "m/s", "theta_y": "rad", "theta_y_dot": "rad/s",
    }
    operating_point = "level"

    @staticmethod
    def system() -> MechanicalSystem:
        import sympy as sp

        from ..mechanics.system import MechanicalSystem

        P = {n: sp.Symbol(n, positive=True) for n in BallBalancerParams.names()}
        dx, tx, Tx, Vx, Vmx, drx = _axis(P, "_x")
        dy, ty, Ty, Vy, Vmy, dry = _axis(P, "_y")
        return MechanicalSystem(
            name="ball-balancer-2d",
            coordinates=(dx, tx, dy, ty),
            kinetic=Tx + Ty,
            potential=Vx + Vy,
            inputs=(Vmx, Vmy),
            parameters=tuple(P.values()),
            driven={**drx, **dry},
            outputs={"d_x": dx.symbol, "d_y": dy.symbol},
        )

    @property
    def input_limit(self) -> float | None:
        return self.params.V_max  # type: ignore[attr-defined,no-any-return]

    def equilibria(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {"level": (np.zeros(8), np.zeros(2))}

    def geometry(self, x: Any) -> dict[str, np.ndarray]:
        """Ball position on the plate (m) in plate coordinates, and the two tilts (rad)."""
        X = self._as_state(x)
        p = self.params
        k = 2 * p.r_arm / p.L_plate  # type: ignore[attr-defined]
        return {
            "ball": np.stack([X[..., 0], X[..., 4]], axis=-1),
            "tilt": np.stack(
                [np.arcsin(k * np.sin(X[..., 2])), np.arcsin(k * np.sin(X[..., 6]))], axis=-1
            ),
        }
