"""DC motor with gears and load (slides): the derived model against the slides' equations."""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.plants import get_plant


@pytest.mark.parametrize("preset", ["slides", "ip02-motor"])
def test_equations_of_the_slides(preset):
    """L di/dt + R i = V − K φ̇ with φ̇ = c ν, and (Jc + Jm c²) ν̇ + b ν = c K i."""
    m = get_plant("dc-motor", preset=preset)
    p = m.params
    rng = np.random.default_rng(3)
    for _ in range(30):
        x = rng.uniform(-5, 5, 3)
        V = rng.uniform(-10, 10)
        dx = m.rhs(x, [V])
        nu, i = x[1], x[2]
        assert dx[0] == pytest.approx(nu)
        assert p.L * dx[2] + p.R * i == pytest.approx(V - p.K * p.c * nu, rel=1e-12, abs=1e-12)
        assert (p.Jc + p.Jm * p.c**2) * dx[1] + p.b * nu == pytest.approx(p.c * p.K * i, rel=1e-12)


def test_slides_preset_statements():
    """ν∞ = 50 rad/s is reachable within V_max, and the slowest time constant is ≈ 1 s (b = 1)."""
    m = get_plant("dc-motor", preset="slides")
    V0 = 50.0 / m.steady_speed(1.0)
    assert V0 == pytest.approx(100.0) and V0 < m.params.V_max
    poles = np.linalg.eigvals(m.linearize().A)
    slow = min(abs(p.real) for p in poles if abs(p) > 1e-9)
    assert 1 / slow == pytest.approx(1.0, rel=0.02)
    for b in (0.5, 1.0, 1.5):
        mb = m.with_params(b=b)
        x_ss = np.array([0.0, mb.steady_speed(V0), 0.0])
        x_ss[2] = mb.params.b * x_ss[1] / (mb.params.c * mb.params.K)
        assert mb.rhs(x_ss, [V0])[1:] == pytest.approx([0.0, 0.0], abs=1e-9)


def test_real_motor_is_stiff():
    """The IP02 motor's armature time constant L/R = 69 µs is far below a 1 ms step."""
    m = get_plant("dc-motor", preset="ip02-motor")
    fastest = max(abs(np.linalg.eigvals(m.linearize().A)))
    assert 1 / fastest < 1e-4
    assert m.params.L / m.params.R == pytest.approx(69.2e-6, rel=1e-2)
