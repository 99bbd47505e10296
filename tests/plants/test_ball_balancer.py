"""Ball balancer against the paper (dos Santos & de Oliveira), eqs 3–6 and Table 1."""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.plants import get_plant
from published import assert_matches_printed


@pytest.fixture(scope="module")
def bb():
    return get_plant("ball-balancer", preset="paper")


def test_symbolic_A_B_of_eq_6(bb):
    """Eq. 6: A = [[0,1,0,0],[0,0,K_bb,0],[0,0,0,1],[0,0,0,−1/τ]], B = [0,0,0,Km/τ]."""
    p = bb.params
    lin = bb.linearize()
    A = np.array([[0, 1, 0, 0], [0, 0, p.K_bb, 0], [0, 0, 0, 1], [0, 0, 0, -1 / p.tau]])
    np.testing.assert_allclose(lin.A, A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(lin.B.ravel(), [0, 0, 0, p.Km / p.tau], rtol=1e-12)
    np.testing.assert_array_equal(lin.C, [[1, 0, 0, 0]])


def test_numeric_A_B_of_the_paper(bb):
    """The paper's numbers: A(2,3) = 1.3, A(4,4) = −35.08, B(4) = 61.75.

    K_bb from Table 1 is 1.2944; the paper rounds it to 1.3 (0.45 % off, beyond 0.1 %, and
    outside the printed precision), so that entry is asserted against 1.2944 and the rounding
    stated. τ = 0.0285 s (Table 1 prints 0.00285, which would give −350.9 and 617.5).
    """
    lin = bb.linearize()
    assert_matches_printed(lin.A[3, 3], "-35.08", what="A(4,4)")
    assert_matches_printed(lin.B[3, 0], "61.75", what="B(4)")
    assert lin.A[1, 2] == pytest.approx(1.2944, abs=5e-5)
    assert round(lin.A[1, 2], 1) == 1.3
    assert abs(lin.A[1, 2] - 1.3) / 1.3 > 1e-3  # the paper's rounding, documented
    misprinted = bb.with_params(tau=0.00285).linearize()
    assert misprinted.A[3, 3] == pytest.approx(-350.877, rel=1e-5)


def test_K_bb_property_matches_the_formula(bb):
    p = bb.params
    assert p.Jb == pytest.approx(2 / 5 * p.mb * p.rb**2)
    assert p.K_bb == pytest.approx(2 * p.g * p.r_arm / (p.L_plate * 1.4), rel=1e-12)


def test_nonlinear_ball_acceleration(bb):
    """On a still plate tilted by β the ball accelerates at (5/7) g sin β (solid sphere)."""
    p = bb.params
    theta = 0.3
    beta = np.arcsin(2 * p.r_arm / p.L_plate * np.sin(theta))
    dx = bb.rhs(np.array([0.05, 0.0, theta, 0.0]), [0.0])
    assert dx[1] == pytest.approx(5 / 7 * p.g * np.sin(beta), rel=1e-12)
    # the servo obeys τ θ̈ + θ̇ = Km V regardless of the ball (driven coordinate)
    dx = bb.rhs(np.array([0.1, 0.2, 0.1, 0.5]), [2.0])
    assert dx[3] == pytest.approx((p.Km * 2.0 - 0.5) / p.tau, rel=1e-12)


def test_two_axes_are_two_copies(bb):
    both = get_plant("ball-balancer-2d")
    lin2 = both.linearize()
    lin1 = bb.linearize()
    np.testing.assert_allclose(lin2.A[:4, :4], lin1.A)
    np.testing.assert_allclose(lin2.A[4:, 4:], lin1.A)
    np.testing.assert_array_equal(lin2.A[:4, 4:], 0)
    x = np.array([0.02, 0.1, 0.2, -0.3, -0.04, 0.05, -0.1, 0.2])
    dx = both.rhs(x, [1.0, -2.0])
    np.testing.assert_allclose(dx[:4], bb.rhs(x[:4], [1.0]), rtol=1e-14)
    np.testing.assert_allclose(dx[4:], bb.rhs(x[4:], [-2.0]), rtol=1e-14)


def test_plate_limit(bb):
    assert bb.params.d_max == pytest.approx(0.1375)
