"""The slides' cart–pendulum: equations and linearization as printed."""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.plants import get_plant


@pytest.fixture(scope="module")
def cp():
    return get_plant("cart-pendulum")


def test_nonlinear_equations_of_the_slides(cp):
    """(M+m)ẍ − m l sin φ φ̈ − m l cos φ φ̇² = F and l φ̈ − sin φ ẍ + g cos φ = 0, φ = θ + π/2."""
    p = cp.params
    rng = np.random.default_rng(1)
    for _ in range(50):
        x = rng.uniform(-2, 2, 4)
        F = rng.uniform(-20, 20)
        dx = cp.rhs(x, [F])
        xdd, thdd = dx[1], dx[3]
        phi, phid = x[2] + np.pi / 2, x[3]
        r1 = (p.M + p.m) * xdd - p.m * p.l * np.sin(phi) * thdd - p.m * p.l * np.cos(phi) * phid**2 - F
        r2 = p.l * thdd - np.sin(phi) * xdd + p.g * np.cos(phi)
        assert abs(r1) < 1e-10 and abs(r2) < 1e-10


def test_linearization_of_the_slides(cp):
    """(M+m)ẍ − m l θ̈ = F and l θ̈ − ẍ − g θ = 0 ⇒ ẍ = (F + m g θ)/M, θ̈ = (F + (M+m) g θ)/(M l)."""
    p = cp.params
    lin = cp.linearize()
    A = np.array([[0, 1, 0, 0], [0, 0, p.m * p.g / p.M, 0], [0, 0, 0, 1],
                  [0, 0, (p.M + p.m) * p.g / (p.M * p.l), 0]])
    np.testing.assert_allclose(lin.A, A, atol=1e-12)
    np.testing.assert_allclose(lin.B.ravel(), [0, 1 / p.M, 0, 1 / (p.M * p.l)], atol=1e-14)
    assert lin.A[1, 2] == pytest.approx(1.96) and lin.A[3, 2] == pytest.approx(11.76)


def test_energy_upright_and_hanging(cp):
    p = cp.params
    assert cp.energy(np.zeros(4)) == pytest.approx(p.m * p.g * p.l)
    assert cp.energy(np.array([0, 0, np.pi, 0])) == pytest.approx(-p.m * p.g * p.l)
