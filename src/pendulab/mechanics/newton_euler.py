"""Recursive Newton–Euler equations of a serial chain of revolute joints.

The chain is data: a tuple of :class:`RevoluteJoint`, base first. Each joint carries one rigid
link; its frame {i} is reached from the parent frame {i−1} by a translation (``offset``, parent
components), a few fixed body-fixed rotations (``rotations``) and finally the joint angle q_i about
the resulting ẑ_i axis (Craig's convention, *Introduction to Robotics*, ch. 6). The recursion is
the one the Furuta dissertation follows (Moura 2021, section 4.4, eqs 117–160), written with
:mod:`sympy.physics.mechanics` frames and vectors:

outward, i = 1 … n (eqs 79, 119, 124, 130, 117, 118)::

    ω_i   = ω_{i−1} + q̇_i ẑ_i
    ω̇_i   = ω̇_{i−1} + ω_{i−1} × q̇_i ẑ_i + q̈_i ẑ_i
    v̇_i   = v̇_{i−1} + ω̇_{i−1} × P_i + ω_{i−1} × (ω_{i−1} × P_i)
    v̇_ci  = v̇_i + ω̇_i × Pc_i + ω_i × (ω_i × Pc_i)
    F_i   = m_i v̇_ci,        N_i = I_i · ω̇_i + ω_i × (I_i · ω_i)

with v̇_0 = −g (the base accelerates upward at g, which puts gravity into every link, eq. 126);

inward, i = n … 1 (eqs 143, 144)::

    f_i = f_{i+1} + F_i
    n_i = N_i + n_{i+1} + Pc_i × F_i + P_{i+1} × f_{i+1}

and the joint torque that produces the motion is τ_i = n_i · ẑ_i + b_i q̇_i. With the applied torques
Q_i the equations are τ_i(q, q̇, q̈) = Q_i, returned in the implicit form M(q) q̈ = f(q, q̇, u) of
:class:`~pendulab.mechanics.system.EquationsOfMotion`: M_ij = ∂τ_i/∂q̈_j and
f = Q − τ|_{q̈=0} (τ is linear in q̈).

sympy vectors carry their frames, so each vector is a coordinate-free object; every intermediate
is also kept expressed in its own link frame ({i} components, as the dissertation prints them) so
that the recursion can be compared term by term with a published derivation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp
import sympy.physics.mechanics as me

from ..errors import ShapeError
from .system import Coordinate

Triple = tuple[sp.Expr | float, sp.Expr | float, sp.Expr | float]

_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class RevoluteJoint:
    """A revolute joint and the rigid link it carries.

    Attributes
    ----------
    coordinate: the joint angle q_i (rad), turning the link about ẑ_i.
    offset: components, in the parent frame {i−1}, of the vector P_i from the parent's origin to
        this joint's origin (m). For the first joint the parent is the base frame {0}.
    rotations: fixed rotations ``(axis, angle)``, axis ``"x"``, ``"y"`` or ``"z"``, applied in
        order about the moving axes (body-fixed) from {i−1} to the frame in which q_i is measured.
    mass: link mass m_i (kg).
    com: components in {i} of Pc_i, the vector from the joint origin to the link's centre of
        mass (m).
    inertia: (Ixx, Iyy, Izz, Ixy, Iyz, Izx) of the link about its centre of mass in {i} axes
        (kg·m²); products of inertia are optional.
    damping: viscous coefficient b_i at the joint (N·m·s/rad).
    torque: the applied joint torque Q_i (N·m), an expression in the inputs.
    """

    coordinate: Coordinate
    offset: Triple
    mass: sp.Expr | float
    com: Triple
    inertia: Sequence[sp.Expr | float]
    rotations: tuple[tuple[str, sp.Expr | float], ...] = ()
    damping: sp.Expr | float = 0
    torque: sp.Expr | float = 0

    def __post_init__(self) -> None:
        name = self.coordinate.name
        if len(self.offset) != 3 or len(self.com) != 3:
            raise ShapeError(
                f"joint {name!r}: offset and com need 3 components each, got "
                f"{len(self.offset)} and {len(self.com)}"
            )
        if len(self.inertia) not in (3, 6):
            raise ShapeError(
                f"joint {name!r}: inertia needs (Ixx, Iyy, Izz) or (Ixx, Iyy, Izz, Ixy, Iyz, Izx), "
                f"got {len(self.inertia)} values"
            )
        for axis, _ in self.rotations:
            if axis not in _AXES:
                raise ShapeError(
                    f"joint {name!r}: rotation axis {axis!r} is not allowed; allowed: x, y, z"
                )


@dataclass(frozen=True)
class LinkTerms:
    """The recursion's quantities for one link, as sympy vectors (see the module docstring)."""

    frame: me.ReferenceFrame
    omega: me.Vector
    omega_dot: me.Vector
    v_dot: me.Vector
    v_dot_com: me.Vector
    inertial_force: me.Vector  # F_i
    inertial_moment: me.Vector  # N_i
    force: me.Vector  # f_i, exerted on link i by link i−1
    moment: me.Vector  # n_i
    torque: sp.Expr  # τ_i = n_i · ẑ_i + b_i q̇_i

    def components(self, name: str) -> sp.Matrix:
        """A vector of this link (``"omega"``, ``"v_dot_com"``, …) in its own frame {i}, simplified."""
        vec = getattr(self, name)
        return vec.to_matrix(self.frame).applyfunc(sp.trigsimp)


@dataclass(frozen=True)
class NewtonEulerResult:
    """The equations M q̈ = f of a chain and the per-link terms of the recursion."""

    base: me.ReferenceFrame
    coordinates: tuple[Coordinate, ...]
    links: tuple[LinkTerms, ...]
    M: sp.Matrix
    f: sp.Matrix

    @property
    def torques(self) -> list[sp.Expr]:
        """τ_i(q, q̇, q̈): the joint torques that produce a given motion (inverse dynamics)."""
        return [link.torque for link in self.links]


def _vector(frame: me.ReferenceFrame, comps: Triple) -> me.Vector:
    return comps[0] * frame.x + comps[1] * frame.y + comps[2] * frame.z


def newton_euler(
    joints: Sequence[RevoluteJoint],
    gravity: Triple,
    *,
    base: me.ReferenceFrame | None = None,
) -> NewtonEulerResult:
    """Equations of motion of a serial chain of revolute joints by recursive Newton–Euler.

    Parameters
    ----------
    joints: the chain, base first.
    gravity: components in the base frame {0} of the gravitational acceleration (m/s²), e.g.
        ``(0, 0, -g)`` for ẑ_0 pointing up.
    base: the inertial frame {0} (a new one named ``N0`` when not given).

    Returns
    -------
    NewtonEulerResult with M (n×n), f (n×1) in the coordinates as functions of time, and the
    link terms of both recursions.

    Raises
    ------
    ShapeError: an empty chain or a coordinate used twice.
    """
    if not joints:
        raise ShapeError("a Newton–Euler chain needs at least one joint")
    names = [j.coordinate.name for j in joints]
    if len(set(names)) != len(names):
        raise ShapeError(f"every joint needs its own coordinate; got {names}")
    t = me.dynamicsymbols._t
    N0 = base if base is not None else me.ReferenceFrame("N0")

    # Frames: {i} from {i−1} by the fixed rotations, then q_i about the resulting z.
    frames: list[me.ReferenceFrame] = []
    parent = N0
    for k, joint in enumerate(joints):
        fixed = parent
        for m, (axis, angle) in enumerate(joint.rotations):
            fixed = fixed.orientnew(f"F{k + 1}_{m}", "Axis", [angle, getattr(fixed, axis)])
        q = joint.coordinate.symbol
        frame = fixed.orientnew(f"F{k + 1}", "Axis", [q, fixed.z])
        frames.append(frame)
        parent = frame

    # Outward recursion: velocities and accelerations from the base to the tip.
    omega_prev = me.Vector(0)
    omega_dot_prev = me.Vector(0)
    v_dot_prev = -_vector(N0, gravity)  # eq. 126: the base accelerates against gravity
    parent = N0
    outward = []
    for joint, frame in zip(joints, frames):
        q = joint.coordinate.symbol
        qd, qdd = q.diff(t), q.diff(t, 2)
        z = frame.z
        P = _vector(parent, joint.offset)
        Pc = _vector(frame, joint.com)
        omega = omega_prev + qd * z  # eq. 79
        omega_dot = omega_dot_prev + (omega_prev ^ (qd * z)) + qdd * z  # eq. 119
        v_dot = v_dot_prev + (omega_dot_prev ^ P) + (omega_prev ^ (omega_prev ^ P))  # eq. 124
        v_dot_com = v_dot + (omega_dot ^ Pc) + (omega ^ (omega ^ Pc))  # eq. 130
        I = me.inertia(frame, *joint.inertia)
        F = joint.mass * v_dot_com  # eq. 117
        Nm = (I & omega_dot) + (omega ^ (I & omega))  # eq. 118
        outward.append((frame, omega, omega_dot, v_dot, v_dot_com, F, Nm, P, Pc))
        omega_prev, omega_dot_prev, v_dot_prev, parent = omega, omega_dot, v_dot, frame

    # Inward recursion: forces and moments from the tip to the base.
    f_next = me.Vector(0)
    n_next = me.Vector(0)
    P_next = me.Vector(0)  # the free end: no next joint
    links: list[LinkTerms] = []
    for joint, (frame, omega, omega_dot, v_dot, v_dot_com, F, Nm, P, Pc) in zip(
        reversed(joints), reversed(outward)
    ):
        f_i = f_next + F  # eq. 143
        n_i = Nm + n_next + (Pc ^ F) + (P_next ^ f_next)  # eq. 144
        qd = joint.coordinate.symbol.diff(t)
        tau = sp.expand(n_i.dot(frame.z) + joint.damping * qd)
        links.append(
            LinkTerms(frame, omega, omega_dot, v_dot, v_dot_com, F, Nm, f_i, n_i, tau)
        )
        # P_i (in {i−1}) is the lever arm of f_i in the moment balance of link i−1.
        f_next, n_next, P_next = f_i, n_i, P
    links.reverse()

    coords = tuple(j.coordinate for j in joints)
    qdd = [c.symbol.diff(t, 2) for c in coords]
    n = len(coords)
    tau_vec = sp.Matrix([link.torque for link in links])
    M = sp.Matrix(n, n, lambda i, j: sp.expand(sp.diff(tau_vec[i], qdd[j])))
    rest = tau_vec.subs({a: 0 for a in qdd})
    f = sp.Matrix([sp.expand(sp.sympify(j.torque) - rest[i]) for i, j in enumerate(joints)])
    return NewtonEulerResult(N0, coords, tuple(links), M, f)

