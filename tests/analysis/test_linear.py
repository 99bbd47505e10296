"""Linear analysis: controllability (thesis eq. 10.2), damping, margins vs python-control, S + T = 1,
bandwidth, and the slides' region Ω."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from pendulab.analysis import (
    bandwidth,
    controllability,
    observability,
    pole_info,
    pole_region,
    poles_in_region,
    sensitivity_functions,
    stability_margins,
)
from pendulab.errors import ShapeError, SpecificationError

# thesis eq. 9.15–9.16 (SPG, long pendulum with the extra weight), as printed
SPG_A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [0, 1.5216, -11.6513, 0.0049],
                  [0, -26.1093, 26.8458, -0.0841]])
SPG_B = np.array([[0], [0], [1.5304], [-3.5261]])


def test_spg_controllability_matrix_reproduces_eq_10_2() -> None:
    """Co printed to one decimal (eq. 10.2); det Co printed −14877 (ours −14878.2: 0.008 %, the
    printed A, B are rounded to 4 decimals)."""
    rep = controllability(SPG_A, SPG_B)
    printed = np.array([[0, 1.5, -17.8, 202.8], [0, -3.5, 41.4, -390.6],
                        [1.5, -17.8, 202.8, -2301.7], [-3.5, 41.4, -390.6, 4396.5]])
    assert np.all(np.abs(rep.matrix - printed) <= 0.05 + 1e-3 * np.abs(printed))
    assert rep.full_rank and rep.rank == 4
    assert np.linalg.det(rep.matrix) == pytest.approx(-14877, rel=1e-3)
    assert rep.condition_number > 1  # finite for a full-rank matrix
    assert math.isfinite(rep.condition_number)


def test_rank_deficient_pair_and_observability() -> None:
    A = np.diag([-1.0, -2.0])
    rep = controllability(A, [[1.0], [0.0]])
    assert rep.rank == 1 and not rep.full_rank and rep.condition_number == math.inf
    assert observability(A, [[1.0, 1.0]]).full_rank
    assert not observability(A, [[1.0, 0.0]]).full_rank
    with pytest.raises(ShapeError):
        controllability(np.ones((2, 3)), [[1], [0]])


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # control.damp at the s = 0 pole
def test_spg_open_loop_poles_and_damping_eq_9_18_9_19() -> None:
    """Thesis: poles −11.3975, −0.1689 ± 4.8040j, 0; ζ = 0.0351, ωn = 4.8070 rad/s."""
    info = pole_info(np.linalg.eigvals(SPG_A))
    osc = [p for p in info if p.pole.imag > 0][0]
    assert osc.pole.real == pytest.approx(-0.1689, abs=5e-5)
    assert osc.pole.imag == pytest.approx(4.8040, abs=5e-5)
    assert osc.zeta == pytest.approx(0.0351, abs=5e-5)
    # eq. 9.19 computes ωn from the *rounded* pole (√(0.1689² + 4.8040²) = 4.80697 → 4.8070);
    # from the unrounded eigenvalue ωn = 4.80694: within 0.1 %, not within the last printed digit
    assert osc.wn == pytest.approx(4.8070, rel=1e-3)
    assert math.hypot(-0.1689, 4.8040) == pytest.approx(4.8070, abs=5e-5)
    origin = [p for p in info if abs(p.pole) < 1e-9][0]
    assert origin.zeta is None and origin.time_constant == math.inf
    # cross-check with python-control's damp
    wn, zeta, _ = control.damp(control.ss(SPG_A, SPG_B, np.eye(4), 0), doprint=False)
    k = int(np.argmin(np.abs(wn - osc.wn)))
    assert zeta[k] == pytest.approx(osc.zeta, rel=1e-9)


@pytest.mark.parametrize(
    "L",
    [
        control.tf([10], [1, 3, 2, 0]),  # finite GM and PM
        control.tf([2.4546 * 2666.6], [1, 17.129, 0, 0]) * control.tf([6.657, 80], [1, 532.6]),
        control.tf([50], [1, 6, 11, 6]),
    ],
)
def test_margins_match_control_margin(L: control.TransferFunction) -> None:
    gm, pm, wcg, wcp = control.margin(L)
    m = stability_margins(L)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert m.gain_crossover == pytest.approx(wcp, rel=1e-6)
    if math.isfinite(gm):
        assert m.gain_margin_ratio == pytest.approx(gm, rel=1e-6)
        assert m.gain_margin_db == pytest.approx(20 * math.log10(gm), rel=1e-6)
        assert m.phase_crossover == pytest.approx(wcg, rel=1e-6)


def test_margins_closed_form() -> None:
    """L = 10/(s(s+1)(s+2)): ω180 = √2, GM = 6/10 ... |L(j√2)| = 10/(√2·√3·√6) = 10/6."""
    m = stability_margins(control.tf([10], [1, 3, 2, 0]))
    assert m.phase_crossover == pytest.approx(math.sqrt(2), rel=1e-9)
    assert m.gain_margin_ratio == pytest.approx(0.6, rel=1e-9)
    assert m.gain_margin_db < 0  # unstable loop: GM below 0 dB
    assert m.to_dict()["gain_margin_db"] == pytest.approx(20 * math.log10(0.6))


def test_margin_without_phase_crossover_is_infinite() -> None:
    m = stability_margins(control.tf([4], [1, 1]))
    assert m.gain_margin_ratio == math.inf and m.phase_crossover is None
    assert m.gain_crossover == pytest.approx(math.sqrt(15), rel=1e-9)
    assert m.to_dict()["gain_margin_db"] == "inf"


def test_sensitivity_sum_is_one() -> None:
    """Slides: S + T = 1 at every frequency."""
    L = control.tf([2.4546 * 13950.36 * 0.0022834, 2.4546 * 13950.36 * 0.0022834 * 24.65],
                   [1, 17.129]) * control.tf([1], [1, 0.0563])
    S, T = sensitivity_functions(L)
    w = np.geomspace(1e-3, 1e4, 200)
    assert np.allclose(S(1j * w) + T(1j * w), 1.0, atol=1e-12)
    # independent: T = feedback(L, 1)
    assert np.allclose(T(1j * w), control.feedback(L, 1)(1j * w), rtol=1e-9)


def test_bandwidth_first_order_and_control_bandwidth() -> None:
    """a/(s + a) has bandwidth a·√(10^0.3 − 1) ≈ a (−3 dB ≈ −3.0103 dB at a exactly)."""
    a = 7.0
    bw = bandwidth(control.tf([a], [1, a]))
    assert bw == pytest.approx(a * math.sqrt(10 ** 0.3 - 1), rel=1e-9)
    T = control.tf([26.0**2], [1, 2 * 0.59 * 26, 26.0**2])
    assert bandwidth(T) == pytest.approx(float(control.bandwidth(T)), rel=1e-4)
    with pytest.raises(SpecificationError):
        bandwidth(control.tf([1], [1, 0]))  # integrator: no finite DC gain


def test_region_omega_reproduces_the_slides_example() -> None:
    """Slides: max error 0.2 → ξ_p ≈ 0.455 (ours 0.45595: the slides truncate); ε = 0.05,
    t_ε = 10 s → σ_ε ≈ 0.3 (−ln 0.05/10 = 0.29957)."""
    region = pole_region(max_error=0.2, settling_time=10.0, band=0.05)
    assert region.zeta_min == pytest.approx(0.455, abs=1e-3)
    assert region.decay_min == pytest.approx(0.3, rel=2e-3)
    inside = -1.0 + 1.0j       # ζ = 0.707, σ = 1
    low_damping = -0.5 + 2.0j  # ζ = 0.24
    slow = -0.2                 # σ = 0.2 < 0.3
    m = poles_in_region([inside, low_damping, slow, 1.0], region)
    assert [x.inside for x in m] == [True, False, False, False]
    with pytest.raises(SpecificationError):
        pole_region(max_error=1.2, settling_time=10, band=0.05)
    with pytest.raises(SpecificationError):
        pole_region(max_error=0.2, settling_time=0.0, band=0.05)
