"""A mechanical system described by its Lagrangian, and its equations of motion.

A :class:`MechanicalSystem` is what a user writes to define a plant: generalized coordinates,
kinetic and potential energy, a Rayleigh dissipation function and the generalized input forces.
:func:`derive` turns it into :class:`EquationsOfMotion`, the implicit form

    M(q) q̈ = f(q, q̇, u) + w,

obtained with :class:`sympy.physics.mechanics.LagrangesMethod` (Lagrange's equations of the second
kind, d/dt ∂L/∂q̇ − ∂L/∂q = Q − ∂D/∂q̇). ``w`` is a generalized disturbance force, one per coordinate,
that the simulation engine uses for pulses and friction. M is never inverted symbolically.

Two extensions keep actuator models inside the same form:

* a *driven* coordinate replaces its Lagrange equation by a given first-order actuator law
  ``m q̈ = g(q, q̇, u)`` (a position servo with a first-order velocity response, used by the ball
  balancer's plate servo), so the coupling from the driven coordinate to the others stays physical;
* an *ignorable* coordinate appears in the energies only through its velocity (the charge of the
  DC motor's armature, whose velocity is the current); its position is not a state.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import sympy as sp
import sympy.physics.mechanics as me

from ..errors import ShapeError

t = me.dynamicsymbols._t


@dataclass(frozen=True)
class Coordinate:
    """A generalized coordinate: its sympy function of time, name and unit (SI)."""

    symbol: sp.Function
    name: str
    unit: str
    description: str = ""
    ignorable: bool = False
    #: name of the velocity state (default ``<name>_dot``; the DC motor's charge rate is ``i``)
    rate: str = ""

    @property
    def rate_name(self) -> str:
        return self.rate or f"{self.name}_dot"


@dataclass(frozen=True)
class MechanicalSystem:
    """The data of a Lagrangian model.

    Attributes
    ----------
    name: identifier used for the code cache.
    coordinates: generalized coordinates q (sympy dynamicsymbols wrapped in :class:`Coordinate`).
    kinetic, potential: T(q, q̇) and V(q) in J.
    dissipation: Rayleigh function D(q̇) in W/2 (so that the damping force is −∂D/∂q̇).
    forces: generalized input forces Q_i(q, q̇, u), one per coordinate (0 where none).
    inputs: sympy symbols of the inputs u.
    parameters: sympy symbols of the parameters; their names are the fields of the plant's
        parameter dataclass.
    driven: coordinate name → (m, g) replacing its Lagrange equation with m q̈ = g.
    outputs: output name → expression in q, q̇ (for y = h(x)).
    """

    name: str
    coordinates: tuple[Coordinate, ...]
    kinetic: sp.Expr
    potential: sp.Expr
    inputs: tuple[sp.Symbol, ...]
    parameters: tuple[sp.Symbol, ...]
    dissipation: sp.Expr = sp.Integer(0)
    forces: tuple[sp.Expr, ...] = ()
    driven: Mapping[str, tuple[sp.Expr, sp.Expr]] = field(default_factory=dict)
    outputs: Mapping[str, sp.Expr] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.coordinates)
        if self.forces and len(self.forces) != n:
            raise ShapeError(
                f"system {self.name!r}: {len(self.forces)} generalized forces given for "
                f"{n} coordinates; give one per coordinate (0 where none)"
            )
        names = [c.name for c in self.coordinates]
        for key in self.driven:
            if key not in names:
                raise ShapeError(f"driven coordinate {key!r} is not one of {names}")

    @property
    def q(self) -> list[sp.Function]:
        return [c.symbol for c in self.coordinates]

    @property
    def qd(self) -> list[sp.Expr]:
        return [c.symbol.diff(t) for c in self.coordinates]

    @property
    def qdd(self) -> list[sp.Expr]:
        return [c.symbol.diff(t, 2) for c in self.coordinates]

    @property
    def generalized_forces(self) -> list[sp.Expr]:
        return list(self.forces) if self.forces else [sp.Integer(0)] * len(self.coordinates)

    @cached_property
    def lagrangian(self) -> sp.Expr:
        return self.kinetic - self.potential


@dataclass(frozen=True)
class EquationsOfMotion:
    """M(q) q̈ = f(q, q̇, u) (+ w), with the energy E = T + V and the outputs.

    ``M`` is an n×n sympy Matrix and ``f`` an n×1 Matrix, both in terms of the coordinates as
    functions of time (use :meth:`plain` for plain symbols).
    """

    system: MechanicalSystem
    M: sp.Matrix
    f: sp.Matrix

    @property
    def energy(self) -> sp.Expr:
        return self.system.kinetic + self.system.potential

    def plain(self) -> tuple[sp.Matrix, sp.Matrix, dict[str, sp.Symbol]]:
        """M and f with q, q̇ replaced by plain symbols named ``<coord>`` and ``<coord>_dot``."""
        subs = plain_substitutions(self.system)
        return (
            me.msubs(self.M, subs),
            me.msubs(self.f, subs),
            {str(v): v for v in subs.values()},
        )

    def accelerations(self) -> sp.Matrix:
        """q̈ = M⁻¹ f, solved by LU (for tests and printing only; code never inverts M)."""
        return self.M.LUsolve(self.f)


def plain_substitutions(system: MechanicalSystem) -> dict[sp.Expr, sp.Symbol]:
    """Map q̈, q̇, q (functions of t) to plain real symbols, highest derivative first."""
    subs: dict[sp.Expr, sp.Symbol] = {}
    for c in system.coordinates:
        subs[c.symbol.diff(t, 2)] = sp.Symbol(f"{c.name}_ddot", real=True)
    for c in system.coordinates:
        subs[c.symbol.diff(t)] = sp.Symbol(f"{c.name}_dot", real=True)
    for c in system.coordinates:
        subs[c.symbol] = sp.Symbol(c.name, real=True)
    return subs


def derive(system: MechanicalSystem) -> EquationsOfMotion:
    """Lagrange's equations of ``system`` in implicit form M q̈ = f.

    Uses :class:`sympy.physics.mechanics.LagrangesMethod` for the conservative part; the
    generalized forces and the Rayleigh term are added to the forcing vector:
    f = forcing_L + Q − ∂D/∂q̇. Driven coordinates get their own row m q̈ = g.
    """
    q = system.q
    lm = me.LagrangesMethod(system.lagrangian, q)
    lm.form_lagranges_equations()
    M = sp.Matrix(lm.mass_matrix)
    f = sp.Matrix(lm.forcing)
    Q = system.generalized_forces
    qd = system.qd
    for i in range(len(q)):
        f[i] = f[i] + Q[i] - sp.diff(system.dissipation, qd[i])
    for i, c in enumerate(system.coordinates):
        if c.name in system.driven:
            m_i, g_i = system.driven[c.name]
            M[i, :] = sp.zeros(1, len(q))
            M[i, i] = m_i
            f[i] = g_i
    subs = plain_substitutions(system)
    free = me.msubs(M, subs).free_symbols | me.msubs(f, subs).free_symbols
    for c in system.coordinates:
        if c.ignorable and subs[c.symbol] in free:
            raise ShapeError(
                f"coordinate {c.name!r} is declared ignorable but its position appears in the "
                "equations of motion; only coordinates that enter through their velocity can be"
                " ignorable"
            )
    M = M.applyfunc(sp.expand)
    f = f.applyfunc(sp.expand)
    return EquationsOfMotion(system=system, M=M, f=f)


def coordinate(
    name: str, unit: str, description: str = "", *, ignorable: bool = False, rate: str = ""
) -> Coordinate:
    """Make a generalized coordinate named ``name`` (a sympy dynamicsymbol).

    ``rate`` names its velocity state (default ``<name>_dot``); an ``ignorable`` coordinate
    contributes only its velocity to the state.
    """
    return Coordinate(me.dynamicsymbols(name), name, unit, description, ignorable, rate)


def symbols(names: Sequence[str]) -> tuple[sp.Symbol, ...]:
    """Positive real parameter symbols, one per name."""
    return tuple(sp.Symbol(n, positive=True) for n in names)
