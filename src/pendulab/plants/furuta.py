"""Furuta (rotary) pendulum: a motor turns a horizontal arm, a free pendulum swings at its tip.

Source: L. R. C. Moura, *Modelagem matemática e controle de um pêndulo de Furuta*, MSc
dissertation, UTFPR 2021 (the "dissertation"): frames and rotation matrices (section 4.1,
eqs 57–64), inertia tensors (4.2, eqs 66–67), Lagrange (4.3, eq. 116), Newton–Euler (4.4,
eq. 160), slender-rod simplification (4.5, eqs 162–163), linearization about upright (4.6,
eqs 170, 178–179), Table 2 parameters and A, B (eqs 182–183); the ADAMS "virtual prototype" with
the CAD inertia tensors (chapter 5, Table 4, eqs 186–188).

::

   top view (ẑ0 toward the reader)             view along the arm, from A toward B
                                                (x̂1 into the page)
          ŷ0                                            ẑ1 (up)
          ^      B  pendulum joint                      ^   θ2 (+ clockwise here: the tip
          |     /                                       |  /      leans toward −ŷ1)
          |    /  arm: m1, CoM at l1,                   | /  pendulum: m2, length L2,
          |   /   joint B at L1 along x̂1                |/   CoM at l2 along x̂2
          |  /                                ŷ1 <------B
          | /  θ1 (+ counter-clockwise,                 (the pendulum turns about
          |/      torque τ1 of the motor)                x̂1, the arm's axis)
   -------A-----------> x̂0

State x = [θ1, θ2, θ̇1, θ̇2] (dissertation eq. 164), input u = [τ1] (N·m, eq. 165), outputs θ1, θ2.
θ1 turns the arm about the vertical ẑ0 (counter-clockwise seen from above); θ2 turns the pendulum
about the arm axis x̂1, θ2 = 0 upright and θ2 = π hanging. Positive θ2 leans the pendulum toward
−ŷ1, against the motion of the arm tip for θ̇1 > 0, which is why B(3) and B(4) of eq. 183 have the
same sign. The frames are the dissertation's: {1} = {0} turned by θ1 about ẑ0 (eq. 59); {2} = {1}
moved by L1 along x̂1 and turned by −90° about ŷ, 180° about x̂ and θ2 about ẑ (eqs 60–62), so x̂2
runs along the pendulum and ẑ2 = x̂1.

Inertia. Each body has a diagonal inertia tensor about its centre of mass in its own frame
(eqs 66–67): the arm's ``I1xx, I1yy, I1zz`` in {1} (x̂1 along the arm, ẑ1 vertical) and the
pendulum's ``I2xx, I2yy, I2zz`` in {2} (x̂2 along the pendulum, ẑ2 its pivot axis). Only I1zz of the
arm enters the motion (the arm spins about ẑ1 alone); I1xx and I1yy are kept so the tensor is
complete and checked. The slender-rod simplification of section 4.5 is the parameter choice
Ixx = 0, Iyy = Izz = Υ for both bodies; the full equations reduce to eq. 170 exactly under it (a test
substitutes it symbolically). So one plant class with the full tensor serves both models — the
preset says which — rather than two classes that would duplicate the state layout, equilibria,
geometry and generated code; :meth:`FurutaParams.slender_rod` builds a slender-rod parameter set
from the dissertation's Υ1, Υ2, and :func:`furuta_system` with ``slender=True`` gives the
simplified equations in the symbols Υ1, Υ2 themselves.

Presets:

* ``table2`` (default): Table 2 in the slender-rod form. The dissertation says (text before
  Table 2) that Υ1 = I1zz and Υ2 = I2zz of the CAD model were used in the simplified equations
  (178–179) with b1 = b2 = 0; this reproduces eq. 182–183 to 0.001 %. The full-inertia model with
  the same numbers would give A(3,2) = 36.647, not 36.8369: eq. 182 is the slender-rod model.
* ``virtual-prototype``: the full tensors of Table 4 (the ADAMS model of chapter 5). Table 4's axes
  are SolidWorks's, not the dissertation's frames: the published eq. 186–187 fix the pendulum's
  inertia about its pivot axis at 0.0015945 kg·m², which is Table 4's I2yy (0.0015941, 0.03 %) and
  not its I2zz (0.0016186, 1.5 % off); likewise the arm's inertia about the vertical is Table 4's
  I1yy. The preset therefore maps Table 4's y values to our z (and z to y), and reproduces eqs
  186–187 within 0.11 %. The remaining 0.1 % is geometry, not inertia: solving eqs 186–187 for the
  model's four constants gives an arm length (joint A to the pendulum axis) of 0.21630 m from
  two independent entries (the coupling L1 l2 m2 and the arm's total inertia) that agree to 1e-6,
  against Table 2's 0.216 m — the CAD model's value, which the dissertation does not print. It is
  not adopted here (a test records it).

The published A(3,2) and A(4,2) of eq. 182 are positive; the appendix code (Apêndices C and D)
writes them with a minus sign, a misprint: an upright pendulum is unstable, so A(4,2) > 0.
The dissertation's printed equations have further misprints that the tests record where they
compare with them: eq. 116 writes θ̇1 for θ̈1 in the (I2yy + l2² m2) sin²θ2 term, eq. 160 also in the
I2xx cos²θ2 term and b2 θ̈2 for b2 θ̇2, eq. 134 writes θ̈2 for θ̇2 in its third component (eq. 138
has it right), Table 3 prints the arm and pendulum lengths ten times too small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..errors import ParameterError
from .base import LagrangianPlant, Signal
from .params import Parameters, Preset, RelationError, check_on_segment, first_bad, param, value_at

if TYPE_CHECKING:  # sympy is imported where the equations are built, not by ``import pendulab``
    import sympy as sp

    from ..mechanics.newton_euler import RevoluteJoint
    from ..mechanics.system import MechanicalSystem

_DISS = "Moura 2021, Table 2"
_CAD = "Moura 2021, Table 4 (SolidWorks)"

#: Table 4 as printed (kg·m², SolidWorks axes)
TABLE4 = {
    "I1xx": 1.470087e-4, "I1yy": 1.4052893e-3, "I1zz": 1.5035059e-3,
    "I2xx": 2.56293e-5, "I2yy": 1.5940991e-3, "I2zz": 1.61858e-3,
}
#: Table 2's Υ1, Υ2 (kg·m²): Table 4's I1zz and I2zz (dissertation, text before Table 2)
UPSILON1 = 0.0015035059
UPSILON2 = 0.0016185800


def _inertia(description: str, default: float, *, may_vanish: bool = False) -> Any:
    return param(
        default, unit="kg·m²", description=description, low_inclusive=may_vanish, source=_CAD
    )


@dataclass(frozen=True)
class FurutaParams(Parameters):
    """Arm, pendulum and motor limit of the Furuta pendulum (SI units, dissertation Table 2/4).

    Inertias are principal moments about each body's centre of mass in its own frame (see the
    module docstring); the moment along a rod (Ixx) may be zero, the slender-rod limit.
    """

    g: float = param(9.80665, unit="m/s²", description="gravitational acceleration", source=_DISS)
    L1: float = param(0.216, unit="m", description="arm length, joint A to the pendulum axis",
                      source=_DISS)
    m1: float = param(0.2570, unit="kg", description="arm mass", source=_DISS)
    l1: float = param(0.07735, unit="m", description="joint A to the arm's centre of mass",
                      source=_DISS)
    L2: float = param(0.33703, unit="m", description="pendulum length, pivot to tip", source=_DISS)
    m2: float = param(0.127, unit="kg", description="pendulum mass", source=_DISS)
    l2: float = param(0.16375, unit="m", description="pivot to the pendulum's centre of mass",
                      source=_DISS)
    I1xx: float = _inertia("arm inertia about its own axis x̂1", 0.0, may_vanish=True)
    I1yy: float = _inertia("arm inertia about the horizontal ŷ1", UPSILON1)
    I1zz: float = _inertia("arm inertia about the vertical ẑ1", UPSILON1)
    I2xx: float = _inertia("pendulum inertia about its own axis x̂2", 0.0, may_vanish=True)
    I2yy: float = _inertia("pendulum inertia about ŷ2", UPSILON2)
    I2zz: float = _inertia("pendulum inertia about its pivot axis ẑ2", UPSILON2)
    b1: float = param(0.0, unit="N·m·s/rad", description="viscous damping at the arm joint",
                      low_inclusive=True)
    b2: float = param(0.0, unit="N·m·s/rad", description="viscous damping at the pendulum joint",
                      low_inclusive=True)
    tau_max: float = param(0.642, unit="N·m", description="maximum arm torque (Quanser rig)",
                           source="Moura 2021, section 6.1")

    presets: ClassVar[dict[str, Preset]] = {
        "table2": Preset(
            {},
            "Moura 2021 Table 2, slender-rod form (Ixx = 0, Iyy = Izz = Υ), b1 = b2 = 0: "
            "eqs 182–183",
        ),
        "virtual-prototype": Preset(
            {
                "I1xx": TABLE4["I1xx"], "I1yy": TABLE4["I1zz"], "I1zz": TABLE4["I1yy"],
                "I2xx": TABLE4["I2xx"], "I2yy": TABLE4["I2zz"], "I2zz": TABLE4["I2yy"],
            },
            "Moura 2021 Table 4 full inertia tensors, SolidWorks y axis = our z (the rotation "
            "axes): ADAMS model, eqs 186–188 (within 0.11 %)",
        ),
    }

    def _check_relations(self) -> None:
        # the pendulum hangs from its pivot: its mass lies between pivot and tip (the arm's may not:
        # a counterweight behind joint A is allowed)
        check_on_segment(self, mass="m2", length="L2", centre="l2", inertias=("I2yy", "I2zz"),
                         body="pendulum")
        for body, (a, b, c) in (
            ("arm", ("I1xx", "I1yy", "I1zz")),
            ("pendulum", ("I2xx", "I2yy", "I2zz")),
        ):
            moments = {k: np.asarray(getattr(self, k), dtype=np.float64) for k in (a, b, c)}
            for k, v in moments.items():
                others = sum(moments.values()) - v
                i = first_bad(v > others * (1.0 + 1e-9))
                if i is not None:
                    raise RelationError(
                        f"parameter {k} = {value_at(v, i)!r} kg·m² is not allowed: principal moments of the "
                        f"{body} obey the triangle inequality, so {k} ≤ the sum of the other two "
                        f"({value_at(others, i):g} kg·m²)", i
                    )

    @classmethod
    def slender_rod(cls, Upsilon1: float, Upsilon2: float, **others: float) -> FurutaParams:
        """Parameters of the slender-rod model (section 4.5): Ixx = 0, Iyy = Izz = Υ for each body.

        ``Upsilon1``, ``Upsilon2`` are the arm's and the pendulum's transverse moments of inertia
        about their centres of mass (kg·m²); ``others`` sets any non-inertia field.
        """
        inertia = {"I1xx", "I1yy", "I1zz", "I2xx", "I2yy", "I2zz"}
        clash = inertia & set(others)
        if clash:
            raise ParameterError(
                f"slender_rod() sets the inertias from Upsilon1, Upsilon2; do not pass {sorted(clash)}"
            )
        base = cls()
        return base.replace(
            I1xx=0.0, I1yy=Upsilon1, I1zz=Upsilon1, I2xx=0.0, I2yy=Upsilon2, I2zz=Upsilon2,
            **others,
        )

    @property
    def is_slender_rod(self) -> bool:
        """True when both bodies have Ixx = 0 and Iyy = Izz (the model of section 4.5)."""
        return (
            self.I1xx == 0.0 and self.I2xx == 0.0
            and math.isclose(self.I1yy, self.I1zz, rel_tol=1e-12)
            and math.isclose(self.I2yy, self.I2zz, rel_tol=1e-12)
        )

    @property
    def II0(self) -> float:
        """Arm-axis inertia with the pendulum upright, slender form: Υ1 + m1 l1² + m2 L1² (eq. 163)."""
        return self.I1zz + self.m1 * self.l1**2 + self.m2 * self.L1**2

    @property
    def II2(self) -> float:
        """Pendulum inertia about its pivot: Υ2 + m2 l2² (eq. 162)."""
        return self.I2zz + self.m2 * self.l2**2


def _symbols(slender: bool) -> dict[str, sp.Symbol]:
    import sympy as sp

    names = list(FurutaParams.names())
    if slender:
        names = [n for n in names if not n.startswith("I")] + ["Upsilon1", "Upsilon2"]
    return {n: sp.Symbol(n, positive=True) for n in names}


def _inertias(P: dict[str, sp.Symbol], slender: bool) -> tuple[tuple[sp.Expr, ...], ...]:
    """(Ixx, Iyy, Izz) of the arm and of the pendulum; slender rod: (0, Υ, Υ) (section 4.5)."""
    import sympy as sp

    if slender:
        z = sp.Integer(0)
        return (z, P["Upsilon1"], P["Upsilon1"]), (z, P["Upsilon2"], P["Upsilon2"])
    return (P["I1xx"], P["I1yy"], P["I1zz"]), (P["I2xx"], P["I2yy"], P["I2zz"])


def furuta_system(slender: bool = False) -> MechanicalSystem:
    """The Furuta pendulum's Lagrangian (dissertation section 4.3) built from frames and bodies.

    ``slender=True`` uses the slender-rod inertias of section 4.5 in the symbols Υ1, Υ2
    (``Upsilon1``, ``Upsilon2``); the result is then not the plant's own system but the model whose
    linearization is eqs 178–179.
    """
    import sympy as sp
    import sympy.physics.mechanics as me

    from ..mechanics.system import MechanicalSystem, coordinate

    P = _symbols(slender)
    th1 = coordinate("theta1", "rad", "arm angle about the vertical")
    th2 = coordinate("theta2", "rad", "pendulum angle from upright about the arm axis")
    q1, q2 = th1.symbol, th2.symbol
    t = me.dynamicsymbols._t
    N = me.ReferenceFrame("N")  # {0}: ẑ up
    arm = N.orientnew("arm", "Axis", [q1, N.z])  # {1}, eq. 59
    # {2}: body-fixed Y(−90°), X(180°), Z(θ2) from {1} (eqs 60–62)
    pend = arm.orientnew("pend", "Body", [-sp.pi / 2, sp.pi, q2], "YXZ")
    O = me.Point("A")
    G1 = O.locatenew("G1", P["l1"] * arm.x)
    B = O.locatenew("B", P["L1"] * arm.x)
    G2 = B.locatenew("G2", P["l2"] * pend.x)
    for pt in (G1, G2):
        pt.set_vel(N, pt.pos_from(O).dt(N))
    (i1, i2) = _inertias(P, slender)
    arm_body = me.RigidBody("arm", G1, arm, P["m1"], (me.inertia(arm, *i1), G1))
    pend_body = me.RigidBody("pendulum", G2, pend, P["m2"], (me.inertia(pend, *i2), G2))
    T = arm_body.kinetic_energy(N) + pend_body.kinetic_energy(N)
    V = P["g"] * (P["m1"] * G1.pos_from(O).dot(N.z) + P["m2"] * G2.pos_from(O).dot(N.z))
    D = sp.Rational(1, 2) * (P["b1"] * q1.diff(t) ** 2 + P["b2"] * q2.diff(t) ** 2)
    tau1 = sp.Symbol("tau1")
    return MechanicalSystem(
        name="furuta-slender" if slender else "furuta",
        coordinates=(th1, th2),
        kinetic=T,
        potential=V,
        dissipation=D,
        forces=(tau1, sp.Integer(0)),
        inputs=(tau1,),
        parameters=tuple(P.values()),
        outputs={"theta1": q1, "theta2": q2},
    )


def furuta_chain(slender: bool = False) -> tuple[tuple[RevoluteJoint, ...], tuple[sp.Expr, ...]]:
    """The Furuta pendulum as a serial chain for Newton–Euler (dissertation section 4.4).

    Returns the two joints (arm, pendulum) and the gravity vector in {0}, in the same parameter
    symbols as :func:`furuta_system` (same ``slender`` choice). Joint 2 sits at L1 along x̂1 and is
    reached by the fixed rotations −90° about ŷ and 180° about x̂ (eq. 61).
    """
    import sympy as sp

    from ..mechanics.newton_euler import RevoluteJoint
    from ..mechanics.system import coordinate

    P = _symbols(slender)
    th1 = coordinate("theta1", "rad", "arm angle about the vertical")
    th2 = coordinate("theta2", "rad", "pendulum angle from upright about the arm axis")
    i1, i2 = _inertias(P, slender)
    z = sp.Integer(0)
    joints = (
        RevoluteJoint(
            th1, offset=(z, z, z), mass=P["m1"], com=(P["l1"], z, z), inertia=i1,
            damping=P["b1"], torque=sp.Symbol("tau1"),
        ),
        RevoluteJoint(
            th2, offset=(P["L1"], z, z), rotations=(("y", -sp.pi / 2), ("x", sp.pi)),
            mass=P["m2"], com=(P["l2"], z, z), inertia=i2, damping=P["b2"],
        ),
    )
    return joints, (z, z, -P["g"])


class FurutaPendulum(LagrangianPlant):
    """Furuta rotary pendulum, full inertia tensors (dissertation eq. 116; see the module docstring).

    ======  =========  =====  =====================================================
    index   name       unit   meaning
    ======  =========  =====  =====================================================
    0       theta1     rad    arm angle about the vertical, counter-clockwise from above
    1       theta2     rad    pendulum angle about the arm axis, 0 upright, π hanging
    2       theta1_dot rad/s  arm rate
    3       theta2_dot rad/s  pendulum rate
    ======  =========  =====  =====================================================

    Input ``tau1`` (N·m), the motor torque on the arm, saturating at ``tau_max`` = 0.642 N·m.
    Outputs θ1, θ2. Presets ``table2`` (eqs 182–183, slender rod) and ``virtual-prototype``
    (eqs 186–188, full tensors; note the source's state order [θ̇1, θ1, θ̇2, θ2] there).
    """

    name = "furuta"
    description = "Furuta rotary pendulum: motor-driven arm with a free pendulum (Moura 2021)"
    Params = FurutaParams
    default_preset = "table2"
    coordinates = ("theta1", "theta2")
    state_layout = ("theta1", "theta2", "theta1_dot", "theta2_dot")
    state_units_map = {
        "theta1": "rad", "theta2": "rad", "theta1_dot": "rad/s", "theta2_dot": "rad/s",
    }
    inputs = (Signal("tau1", "N·m", "motor torque on the arm"),)
    outputs = (
        Signal("theta1", "rad", "arm angle"),
        Signal("theta2", "rad", "pendulum angle from upright"),
    )
    operating_point = "upright"

    params: FurutaParams

    @staticmethod
    def system() -> MechanicalSystem:
        return furuta_system(slender=False)

    @property
    def input_limit(self) -> float | None:
        return self.params.tau_max

    def equilibria(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Pendulum upright (θ2 = 0) and hanging (θ2 = π), arm at rest at θ1 = 0, no torque."""
        return {
            "upright": (np.zeros(4), np.zeros(1)),
            "hanging": (np.array([0.0, np.pi, 0.0, 0.0]), np.zeros(1)),
        }

    def geometry(self, x: Any) -> dict[str, np.ndarray]:
        """3-D positions (m) in {0} (ẑ0 up, origin at joint A): arm tip B, centres of mass, tip.

        Every entry has shape (..., 3) for ``x`` of shape (..., 4).
        """
        X = self._as_state(x)
        p = self.params
        t1, t2 = X[..., 0], X[..., 1]
        c1, s1, c2, s2 = np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2)
        zero = np.zeros_like(t1)
        x1 = np.stack([c1, s1, zero], axis=-1)  # along the arm
        # x̂2 = −sin θ2 ŷ1 + cos θ2 ẑ1 (first column of eq. 62 read as rows), ŷ1 = (−s1, c1, 0)
        x2 = np.stack([s2 * s1, -s2 * c1, c2], axis=-1)
        B = p.L1 * x1
        return {
            "pivot": np.zeros_like(B),
            "arm_com": p.l1 * x1,
            "arm_tip": B,
            "pendulum_com": B + p.l2 * x2,
            "pendulum_tip": B + p.L2 * x2,
        }
