"""Recursive Newton–Euler: checked term by term against the Furuta dissertation's printed recursion
(Moura 2021, section 4.4), and its equations against Lagrange's (sympy's LagrangesMethod on energies
built from the same parameters) symbolically for the Furuta pendulum and numerically for a general
spatial chain."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import sympy as sp
import sympy.physics.mechanics as me

from pendulab.errors import ShapeError
from pendulab.mechanics.newton_euler import RevoluteJoint, newton_euler
from pendulab.mechanics.system import MechanicalSystem, coordinate, derive, plain_substitutions
from pendulab.plants.furuta import furuta_chain, furuta_system

t = me.dynamicsymbols._t


def _zero(expr: sp.Matrix) -> bool:
    return all(sp.simplify(e) == 0 for e in expr)


# -- Furuta: Newton–Euler = Lagrange ------------------------------------------------------------

@pytest.mark.parametrize("slender", [False, True], ids=["full-inertia", "slender-rod"])
def test_furuta_newton_euler_equals_lagrange_symbolically(slender: bool) -> None:
    """Dissertation: 'a equação ... pelo formalismo de Newton-Euler é idêntica à ... Lagrangeano'
    (after eq. 160). M and f from both derivations differ by exactly zero after simplification."""
    joints, gravity = furuta_chain(slender)
    ne = newton_euler(joints, gravity)
    lag = derive(furuta_system(slender))
    assert ne.M.shape == (2, 2) and ne.f.shape == (2, 1)
    assert _zero(ne.M - lag.M)
    assert _zero(ne.f - lag.f)
    # not trivially zero: the equations do carry the inertias and gravity
    assert ne.M[0, 0].has(sp.Symbol("m2", positive=True))
    assert ne.f[1].has(sp.Symbol("g", positive=True))


def test_furuta_frames_give_the_rotation_matrix_of_eq_62() -> None:
    """²₁R = [[0, −s2, c2], [0, −c2, −s2], [1, 0, 0]] (eq. 62): components in {1} → in {2}."""
    joints, gravity = furuta_chain()
    ne = newton_euler(joints, gravity)
    q2 = joints[1].coordinate.symbol
    s, c = sp.sin(q2), sp.cos(q2)
    R21 = ne.links[1].frame.dcm(ne.links[0].frame)
    assert _zero(R21 - sp.Matrix([[0, -s, c], [0, -c, -s], [1, 0, 0]]))
    # eq. 59: ¹₀R
    q1 = joints[0].coordinate.symbol
    R10 = ne.links[0].frame.dcm(ne.base)
    assert _zero(R10 - sp.Matrix([[sp.cos(q1), sp.sin(q1), 0], [-sp.sin(q1), sp.cos(q1), 0], [0, 0, 1]]))


def _furuta_symbols() -> dict[str, sp.Expr]:
    joints, _ = furuta_chain()
    q1, q2 = (j.coordinate.symbol for j in joints)
    names = ("g", "L1", "l1", "l2", "m1", "m2", "I1zz", "I2xx", "I2yy", "I2zz")
    d = {n: sp.Symbol(n, positive=True) for n in names}
    d.update(
        s=sp.sin(q2), c=sp.cos(q2), d1=q1.diff(t), d2=q2.diff(t), dd1=q1.diff(t, 2),
        dd2=q2.diff(t, 2),
    )
    return d


def test_furuta_outward_recursion_matches_the_printed_vectors() -> None:
    """Each vector of the outward recursion, in its own frame, equals the dissertation's:
    ω2 (eq. 85), ω̇1 (121), ω̇2 (123), v̇1 (127), v̇2 (129), v̇c1 (132), v̇c2 (134/138), N1 (140),
    N2 (142). Eq. 134 prints 2 θ̇1 θ̈2 l2 cos θ2 in its third row — a misprint: eq. 138, the same
    vector times m2, has 2 θ̇1 θ̇2 l2 cos θ2, and so does the recursion."""
    ne = newton_euler(*furuta_chain())
    S = _furuta_symbols()
    g, L1, l1, l2 = S["g"], S["L1"], S["l1"], S["l2"]
    s, c, d1, d2, dd1, dd2 = S["s"], S["c"], S["d1"], S["d2"], S["dd1"], S["dd2"]
    I2xx, I2yy, I2zz = S["I2xx"], S["I2yy"], S["I2zz"]
    arm, pend = ne.links
    printed = {
        (pend, "omega"): [d1 * c, -d1 * s, d2],  # eq. 85
        (arm, "omega_dot"): [0, 0, dd1],  # eq. 121
        (pend, "omega_dot"): [dd1 * c - d1 * d2 * s, -dd1 * s - d1 * d2 * c, dd2],  # eq. 123
        (arm, "v_dot"): [0, 0, g],  # eq. 127
        (pend, "v_dot"): [g * c - L1 * dd1 * s, -L1 * dd1 * c - g * s, -L1 * d1**2],  # eq. 129
        (arm, "v_dot_com"): [-l1 * d1**2, l1 * dd1, g],  # eq. 132
        (pend, "v_dot_com"): [  # eq. 138 / m2 (eq. 134 with its misprint corrected)
            -l2 * d2**2 + g * c - d1**2 * l2 * s**2 - dd1 * L1 * s,
            l2 * dd2 - dd1 * L1 * c - g * s - l2 * d1**2 * c * s,
            -L1 * d1**2 + 2 * d1 * d2 * l2 * c + l2 * dd1 * s,
        ],
        (arm, "inertial_moment"): [0, 0, S["I1zz"] * dd1],  # eq. 140
        (pend, "inertial_moment"): [  # eq. 142
            I2yy * d1 * d2 * s - I2zz * d1 * d2 * s + I2xx * (dd1 * c - d1 * d2 * s),
            I2xx * d1 * d2 * c - I2zz * d1 * d2 * c + I2yy * (-d1 * d2 * c - dd1 * s),
            I2zz * dd2 + I2xx * d1**2 * c * s - I2yy * d1**2 * c * s,
        ],
    }
    for (link, name), want in printed.items():
        assert _zero(link.components(name) - sp.Matrix(want)), name
    # the misprinted form of eq. 134 is not what the recursion gives
    misprint = -L1 * d1**2 + 2 * d1 * dd2 * l2 * c + l2 * dd1 * s
    assert sp.simplify(pend.components("v_dot_com")[2] - misprint) != 0


def test_furuta_inward_recursion_matches_eq_150() -> None:
    """n2 (eq. 150), whose ẑ2 component is the pendulum row of eq. 160 without damping."""
    ne = newton_euler(*furuta_chain())
    S = _furuta_symbols()
    g, L1, l2, m2 = S["g"], S["L1"], S["l2"], S["m2"]
    s, c, d1, d2, dd1, dd2 = S["s"], S["c"], S["d1"], S["d2"], S["dd1"], S["dd2"]
    I2xx, I2yy, I2zz = S["I2xx"], S["I2yy"], S["I2zz"]
    want = sp.Matrix([
        I2yy * d1 * d2 * s - I2zz * d1 * d2 * s + I2xx * (dd1 * c - d1 * d2 * s),
        L1 * l2 * m2 * d1**2 + I2xx * d1 * d2 * c - I2zz * d1 * d2 * c - 2 * l2**2 * m2 * d1 * d2 * c
        - l2**2 * m2 * dd1 * s + I2yy * (-d1 * d2 * c - dd1 * s),
        I2zz * dd2 + l2**2 * m2 * dd2 - L1 * l2 * m2 * dd1 * c - g * l2 * m2 * s
        + I2xx * d1**2 * c * s - I2yy * d1**2 * c * s - l2**2 * m2 * d1**2 * c * s,
    ])
    assert _zero(ne.links[1].components("moment") - want)


# -- general chains -----------------------------------------------------------------------------

def test_single_pendulum_closed_form() -> None:
    """One link about a horizontal axis: (Izz + m l²) q̈ = τ − b q̇ − m g l cos q.

    +90° about x̂0 turns ẑ into −ŷ0 and ŷ into ẑ0, so x̂1 = cos q x̂0 + sin q ẑ0: the link is
    horizontal at q = 0 and its centre of mass is at height l sin q.
    """
    q = coordinate("q", "rad")
    m, l, Izz, g, b, tau = sp.symbols("m l Izz g b tau", positive=True)
    joint = RevoluteJoint(
        q, offset=(0, 0, 0), rotations=(("x", sp.pi / 2),), mass=m, com=(l, 0, 0),
        inertia=(0, Izz, Izz), damping=b, torque=tau,
    )
    ne = newton_euler([joint], (0, 0, -g))
    qs = q.symbol
    assert sp.simplify(ne.M[0, 0] - (Izz + m * l**2)) == 0
    assert sp.simplify(ne.f[0] - (tau - b * qs.diff(t) - m * g * l * sp.cos(qs))) == 0
    assert ne.torques[0].has(qs.diff(t, 2))


def _lagrange_for_chain(joints: list[RevoluteJoint], ne_frames: list[me.ReferenceFrame],
                        base: me.ReferenceFrame, g: sp.Symbol) -> MechanicalSystem:
    """The same chain by energies: points from the offsets, velocities by differentiating
    positions in the base frame, rigid-body kinetic energy with the full inertia dyadic."""
    O = me.Point("O")
    parent_pt, parent_frame = O, base
    T = sp.Integer(0)
    V = sp.Integer(0)
    for joint, frame in zip(joints, ne_frames):
        joint_pt = parent_pt.locatenew("J", sum(
            (c * v for c, v in zip(joint.offset, (parent_frame.x, parent_frame.y, parent_frame.z))),
            me.Vector(0),
        ))
        com = joint_pt.locatenew("G", sum(
            (c * v for c, v in zip(joint.com, (frame.x, frame.y, frame.z))), me.Vector(0)
        ))
        com.set_vel(base, com.pos_from(O).dt(base))
        body = me.RigidBody("b", com, frame, joint.mass, (me.inertia(frame, *joint.inertia), com))
        T += body.kinetic_energy(base)
        V += joint.mass * g * com.pos_from(O).dot(base.z)
        parent_pt, parent_frame = joint_pt, frame
    coords = tuple(j.coordinate for j in joints)
    return MechanicalSystem(
        name="chain", coordinates=coords, kinetic=T, potential=V,
        dissipation=sum((sp.Rational(1, 2) * j.damping * j.coordinate.symbol.diff(t) ** 2
                         for j in joints), sp.Integer(0)),
        forces=tuple(sp.sympify(j.torque) for j in joints), inputs=(), parameters=(),
    )


def test_spatial_chain_matches_lagrange_numerically() -> None:
    """A general chain — skewed joint axes, offsets in all directions, full inertia tensors with
    products of inertia, damping and torques — agrees with Lagrange at random states to 1e-10.
    (Two links: a third costs half a minute of symbolic expansion and tests nothing new, the
    recursion being the same from link to link.)"""
    rng = np.random.default_rng(7)
    g = sp.Symbol("g", positive=True)
    coords = [coordinate(f"q{i}", "rad") for i in range(2)]
    taus = sp.symbols("u0 u1")

    def r() -> float:
        return float(rng.uniform(0.1, 0.5))

    joints = []
    for i, c in enumerate(coords):
        Ixx, Iyy, Izz = 0.02 + 0.01 * r(), 0.03 + 0.01 * r(), 0.04 + 0.01 * r()
        prods = (0.002 * r(), -0.001 * r(), 0.0015 * r())
        joints.append(RevoluteJoint(
            c, offset=(r(), -r(), r()) if i else (0, 0, 0),
            rotations=(("x", 0.3 + r()), ("y", -0.7 * r()), ("z", r())),
            mass=1 + r(), com=(r(), r(), -r()), inertia=(Ixx, Iyy, Izz, *prods),
            damping=0.1 * r(), torque=taus[i],
        ))
    ne = newton_euler(joints, (0, 0, -g))
    lag = derive(_lagrange_for_chain(joints, [lk.frame for lk in ne.links], ne.base, g))
    subs = plain_substitutions(lag.system)
    syms = [subs[c.symbol] for c in coords] + [subs[c.symbol.diff(t)] for c in coords]
    args = [*syms, g, *taus]

    def num(expr: sp.Matrix):  # type: ignore[no-untyped-def]
        return sp.lambdify(args, me.msubs(expr, subs), "numpy")

    fM_ne, ff_ne, fM_l, ff_l = num(ne.M), num(ne.f), num(lag.M), num(lag.f)
    for _ in range(20):
        z = [*rng.uniform(-3, 3, 2), *rng.uniform(-2, 2, 2), 9.81, *rng.uniform(-1, 1, 2)]
        np.testing.assert_allclose(np.asarray(fM_ne(*z), float), np.asarray(fM_l(*z), float),
                                   rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(np.asarray(ff_ne(*z), float), np.asarray(ff_l(*z), float),
                                   rtol=1e-10, atol=1e-12)


# -- bad input ----------------------------------------------------------------------------------

def test_bad_chains_raise_shape_errors() -> None:
    q = coordinate("q", "rad")
    ok: dict[str, Any] = dict(offset=(0, 0, 0), mass=1, com=(1, 0, 0), inertia=(0, 1, 1))
    with pytest.raises(ShapeError, match="at least one joint"):
        newton_euler([], (0, 0, -9.81))
    with pytest.raises(ShapeError, match="offset and com need 3"):
        RevoluteJoint(q, **{**ok, "com": (1, 0)})
    with pytest.raises(ShapeError, match="inertia needs"):
        RevoluteJoint(q, **{**ok, "inertia": (1, 1)})
    with pytest.raises(ShapeError, match="rotation axis 'w'"):
        RevoluteJoint(q, **ok, rotations=(("w", 1.0),))
    with pytest.raises(ShapeError, match="its own coordinate"):
        newton_euler([RevoluteJoint(q, **ok), RevoluteJoint(q, **ok)], (0, 0, -9.81))
