"""The example user-defined plant: a double pendulum on a cart, checked against hand algebra."""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.plants import get_plant


@pytest.fixture(scope="module")
def dp():
    return get_plant("double-pendulum-cart")


def test_mass_matrix_by_hand(dp):
    """Point masses: M = [[M+m1+m2, −(m1+m2) l1 c1, −m2 l2 c2], [., (m1+m2) l1², m2 l1 l2 c12],
    [., ., m2 l2²]] with c1 = cos θ1, c2 = cos θ2, c12 = cos(θ1 − θ2)."""
    p = dp.params
    x = np.array([0.3, 0.4, -0.7, 0.1, 0.2, 0.3])
    M, _ = dp.implicit(x, [0.0])
    c1, c2, c12 = np.cos(0.4), np.cos(-0.7), np.cos(0.4 + 0.7)
    expected = np.array([
        [p.M + p.m1 + p.m2, -(p.m1 + p.m2) * p.l1 * c1, -p.m2 * p.l2 * c2],
        [-(p.m1 + p.m2) * p.l1 * c1, (p.m1 + p.m2) * p.l1**2, p.m2 * p.l1 * p.l2 * c12],
        [-p.m2 * p.l2 * c2, p.m2 * p.l1 * p.l2 * c12, p.m2 * p.l2**2],
    ])
    np.testing.assert_allclose(M, expected, rtol=1e-13)


def test_upright_is_unstable_hanging_is_stable(dp):
    assert np.linalg.eigvals(dp.linearize().A).real.max() > 1
    x_h, u_h = dp.equilibria()["hanging"]
    assert np.linalg.eigvals(dp.linearize(x_h, u_h).A).real.max() < 1e-9


def test_energy_upright(dp):
    p = dp.params
    assert dp.energy(np.zeros(6)) == pytest.approx(p.g * (p.m1 * p.l1 + p.m2 * (p.l1 + p.l2)))


def test_controllable_from_the_cart(dp):
    import control

    lin = dp.linearize()
    assert np.linalg.matrix_rank(control.ctrb(lin.A, lin.B)) == 6
