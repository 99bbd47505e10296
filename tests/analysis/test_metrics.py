"""Step metrics: closed forms of the standard 2nd-order system, grid independence, python-control.

Lab-report style: each test states the exact value, ours, the tolerance and why.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from pendulab.analysis import lti_step_metrics, step_metrics, step_response_exact
from pendulab.errors import ShapeError, SpecificationError

ZETA, WN = 0.5911550, 25.967  # the thesis's PV loop (ch. 5): PO = 10 %, tp = 0.15 s


def second_order_step(t: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    """Closed-form unit-step response of ωn²/(s² + 2ζωn s + ωn²), 0 < ζ < 1 (slides)."""
    wd = wn * math.sqrt(1 - zeta**2)
    s = zeta * wn
    return 1 - np.exp(-s * t) * (np.cos(wd * t) + s / wd * np.sin(wd * t))


def exact_settling(zeta: float, wn: float, band: float) -> float:
    """Last instant |y − 1| = band, by root-finding on the closed form (independent of splines)."""
    from scipy.optimize import brentq

    t = np.linspace(0, 20 / (zeta * wn), 400001)
    e = np.abs(second_order_step(t, zeta, wn) - 1) - band
    k = np.nonzero(e > 0)[0][-1]
    return brentq(lambda x: abs(second_order_step(np.array([x]), zeta, wn)[0] - 1) - band,
                  t[k], t[k + 1], xtol=1e-15)


@pytest.mark.parametrize("zeta", [0.2, 0.5911550, 0.8])
def test_closed_forms_of_the_second_order_system(zeta: float) -> None:
    wn = WN
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.linspace(0, 12 / (zeta * wn), 3001)
    m = step_metrics(t, second_order_step(t, zeta, wn), final_value=1.0)
    po = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))  # thesis eq. 5.11 (sign fixed)
    assert m.overshoot_pct == pytest.approx(po, rel=1e-6)
    assert m.peak_time == pytest.approx(math.pi / wd, rel=1e-6)  # thesis eq. 5.12
    # first time y = 1: cos(wd t) + (σ/wd) sin(wd t) = 0  →  t = (π − atan(wd/σ))/wd  (Ogata)
    tr = (math.pi - math.atan2(wd, zeta * wn)) / wd
    assert m.rise_time_0_100 == pytest.approx(tr, rel=1e-6)
    assert m.settling_time == pytest.approx(exact_settling(zeta, wn, 0.02), rel=1e-6)
    assert m.undershoot_pct <= 1e-8  # the spline may dip ~1e-10 below y(0) = 0 at the start
    assert m.steady_state_error is None


def test_metrics_do_not_depend_on_the_time_grid() -> None:
    """Three grids (uniform fine, uniform coarse, random non-uniform) agree to 1e-4 relative."""
    rng = np.random.default_rng(0)
    grids = [
        np.linspace(0, 1, 2001),
        np.linspace(0, 1, 301),
        np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 700)])),
    ]
    results = [step_metrics(t, second_order_step(t, ZETA, WN), final_value=1.0) for t in grids]
    ref = results[0]
    for m in results[1:]:
        for name in ("overshoot_pct", "peak_time", "rise_time_0_100", "rise_time_10_90",
                     "settling_time", "delay_time"):
            assert getattr(m, name) == pytest.approx(getattr(ref, name), rel=1e-4), name


def test_linear_interpolation_is_grid_dependent_but_consistent() -> None:
    """The 'linear' option (for noisy data) converges to the same values as the grid is refined."""
    t = np.linspace(0, 1, 20001)
    y = second_order_step(t, ZETA, WN)
    lin = step_metrics(t, y, final_value=1.0, interpolation="linear")
    cub = step_metrics(t, y, final_value=1.0)
    assert lin.overshoot_pct == pytest.approx(cub.overshoot_pct, rel=1e-5)
    assert lin.settling_time == pytest.approx(cub.settling_time, rel=1e-4)


def test_cross_check_with_control_step_info() -> None:
    """python-control reads the samples without interpolation: agreement to its grid step."""
    G = control.tf([WN**2], [1, 2 * ZETA * WN, WN**2])
    T = np.linspace(0, 1, 100001)
    dt = T[1]
    info = control.step_info(G, T=T)
    m = lti_step_metrics(G)
    assert m.overshoot_pct == pytest.approx(info["Overshoot"], rel=1e-6)
    assert m.peak_time == pytest.approx(info["PeakTime"], abs=dt)
    assert m.rise_time_10_90 == pytest.approx(info["RiseTime"], abs=2 * dt)
    assert m.settling_time == pytest.approx(info["SettlingTime"], abs=dt)
    assert m.undershoot_pct == pytest.approx(info["Undershoot"], abs=1e-9)


def test_undershoot_of_a_non_minimum_phase_response() -> None:
    """(1 − s)/(s + 1)² has a right-half-plane zero: closed form and python-control's Undershoot
    (same definition as thesis eq. 8.4's PU)."""
    G = control.tf([-1, 1], [1, 2, 1])
    # y(t) = 1 − e^{−t} − 2 t e^{−t}; y' = e^{−t}(2t − 1) → min at t = 1/2: y = 1 − 2 e^{−1/2}
    pu = 100 * (2 * math.exp(-0.5) - 1)
    m = lti_step_metrics(G)
    assert m.undershoot_pct == pytest.approx(pu, rel=1e-7)
    info = control.step_info(G, T=np.linspace(0, 20, 200001))
    assert m.undershoot_pct == pytest.approx(info["Undershoot"], rel=1e-6)


def test_step_response_exact_matches_python_control() -> None:
    sys = control.tf([3, 1], [1, 0.4, 9, 2])
    t = np.linspace(0, 30, 3001)
    _, y = control.step_response(sys, T=t)
    assert np.allclose(step_response_exact(sys, t), y, atol=1e-10)


def test_steady_state_error_and_offsets() -> None:
    """A response from y0 = 2 to y∞ = 2.8 for a commanded 3: e_ss = 0.2, PO relative to 0.8."""
    t = np.linspace(0, 1, 2001)
    y = 2 + 0.8 * second_order_step(t, ZETA, WN)
    m = step_metrics(t, y, reference=3.0, final_value=2.8)
    assert m.steady_state_error == pytest.approx(0.2)
    assert m.overshoot_pct == pytest.approx(10.0, rel=1e-4)


def test_absent_metrics_are_none() -> None:
    t = np.linspace(0, 10, 1001)
    y = 1 - np.exp(-t)
    m = step_metrics(t, y, final_value=1.0)
    assert m.peak_time is None and m.rise_time_0_100 is None and m.overshoot_pct == 0.0
    m2 = step_metrics(t[:200], y[:200], final_value=1.0)  # record ends at 2 s, outside 2 %
    assert m2.settling_time is None
    m3 = step_metrics(t, y)  # final value from the last sample: its crossing is not a rise
    assert m3.rise_time_0_100 is None


@pytest.mark.parametrize(
    "kwargs, err",
    [
        (dict(t=[0, 1, 2], y=[0, 1, 1]), ShapeError),
        (dict(t=[0, 2, 1, 3], y=[0, 1, 1, 1]), ShapeError),
        (dict(t=[0, 1, 2, 3], y=[0, np.nan, 1, 1]), ShapeError),
        (dict(t=[0, 1, 2, 3], y=[1, 1, 1, 1]), SpecificationError),
        (dict(t=[0, 1, 2, 3], y=[0, 1, 1, 1], settling_band=0.0), SpecificationError),
        (dict(t=[0, 1, 2, 3], y=[0, 1, 1, 1], interpolation="spline"), SpecificationError),
    ],
)
def test_bad_input(kwargs: dict, err: type) -> None:
    with pytest.raises(err):
        step_metrics(**kwargs)


def test_unstable_system_has_no_metrics() -> None:
    with pytest.raises(SpecificationError, match="not asymptotically stable"):
        lti_step_metrics(control.tf([1], [1, -1]))


def test_settling_time_not_fooled_by_subnormal_tail():
    """A response that decays into the subnormal range must not produce late band crossings
    (found while building the reproduction report: cubic roots on pieces with ~1e-317 coefficients)."""
    t = np.arange(0.0, 30.0, 1e-3)
    y = 1.0 - np.exp(-t / 0.4) * np.cos(3 * t) * np.where(t < 25.0, 1.0, 0.0)
    y = np.where(np.abs(y - 1.0) < 1e-305, 1.0 - 1e-317, y)
    m = step_metrics(t, y, final_value=1.0)
    exact = step_metrics(t, y, final_value=1.0, interpolation="linear")
    assert m.settling_time == pytest.approx(exact.settling_time, abs=2e-3)
    assert m.settling_time < 2.0
