"""Controller laws: each realization is checked against the transfer function it claims to be."""

from __future__ import annotations

import control
import numpy as np
import pytest

from pendulab.control import PID, PV, LTICompensator, PlantSignature, StateFeedback
from pendulab.errors import ParameterError, ShapeError, SimulationError, UnknownNameError

# a cart-like signature: state [x, v], one coordinate "x"
SIG = PlantSignature(("x", "v"), 1, ("x",), (0,), (1,))
SIG4 = PlantSignature(("x_c", "alpha", "xd_c", "alphad"), 1, ("x_c", "alpha"), (0, 1), (2, 3))


def _freq(A, B, C, D, s):
    n = A.shape[0]
    return (C @ np.linalg.solve(s * np.eye(n) - A, B) if n else 0.0) + D


def test_pid_realization_equals_its_transfer_function() -> None:
    kp, ki, kd, tau = 2.0, 3.0, 0.5, 0.01
    law = PID(kp, ki, kd, tau, measure="x")
    A, B, C, D, aw, n_r = law.continuous(SIG)
    ref = control.tf([kp], [1]) + control.tf([ki], [1, 0]) + control.tf([kd, 0], [tau, 1])
    for s in (0.3j, 2.0 + 1.0j, 40j):
        g = _freq(A, B, C, D, s)
        # column 0 is r (e = r − x), column 1 is x (−C(s)), column 2 is v (unused)
        assert g[0, 0] == pytest.approx(complex(ref(s)), rel=1e-12)
        assert g[0, 1] == pytest.approx(-complex(ref(s)), rel=1e-12)
        assert g[0, 2] == 0
    assert aw.tolist() == [1.0, 0.0] and n_r == 1


def test_pid_derivative_on_measurement_has_no_reference_derivative() -> None:
    law = PID(1.0, 0.0, 2.0, 0.1, derivative_on="measurement")
    A, B, C, D, _, _ = law.continuous(SIG)
    s = 5j
    assert _freq(A, B, C, D, s)[0, 0] == pytest.approx(1.0)  # r sees kp only (ki = 0)


def test_discrete_law_is_c2d_of_the_continuous_law() -> None:
    kp, ki, kd, tau, T = 2.0, 3.0, 0.5, 0.01, 0.005
    cont = control.ss(*PID(kp, ki, kd, tau).continuous(SIG)[:4])
    for method, c2d in (("zoh", "zoh"), ("tustin", "tustin"), ("euler", "euler")):
        R = PID(kp, ki, kd, tau, sample_time=T, method=method).realize(SIG)
        ref = control.c2d(cont, T, method=c2d)
        np.testing.assert_allclose(R.A, ref.A, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(R.B, ref.B, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(R.C, ref.C, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(R.D, ref.D, rtol=1e-12, atol=1e-14)
        assert R.sample_time == T and R.discrete


def test_euler_integrator_is_T_over_z_minus_1() -> None:
    # slides 003: the integrator 1/s discretized by Euler becomes T/(z − 1)
    R = PID(0.0, 1.0, 0.0, 0.0, sample_time=0.25, method="euler").realize(SIG)
    assert R.A.tolist() == [[1.0]] and R.B[0, 0] == 0.25 and R.C.tolist() == [[1.0]]


def test_state_feedback_signs_and_integrator() -> None:
    K = [[1.0, 2.0]]
    law = StateFeedback(K, N=[[3.0]])
    R = law.realize(SIG)
    assert R.n_c == 0 and R.D.tolist() == [[3.0, -1.0, -2.0]]
    law = StateFeedback(K, K_i=[[4.0]], E=[[1.0, 0.0]])
    R = law.realize(SIG)
    assert R.A.tolist() == [[0.0]] and R.B.tolist() == [[1.0, -1.0, 0.0]]
    assert R.C.tolist() == [[-4.0]] and R.aw.tolist() == [1.0]


def test_pv_is_thesis_eq_5_1() -> None:
    R = PV(274.62, 5.53).realize(SIG4)
    # V = Kp (x_d − x_c) − Kv ẋ_c ; columns [x_d, x_c, alpha, xd_c, alphad]
    np.testing.assert_array_equal(R.D, [[274.62, -274.62, 0.0, -5.53, 0.0]])
    R = PV(1.0, 2.0, position="alpha").realize(SIG4)
    np.testing.assert_array_equal(R.D, [[1.0, 0.0, -1.0, 0.0, -2.0]])


def test_lti_compensator_on_error_and_feedback() -> None:
    lead = control.tf([0.5, 1.0], [0.05, 1.0])
    A, B, C, D, _, _ = LTICompensator(lead).continuous(SIG)
    s = 3j
    assert _freq(A, B, C, D, s)[0, 0] == pytest.approx(complex(lead(s)), rel=1e-12)
    assert _freq(A, B, C, D, s)[0, 1] == pytest.approx(-complex(lead(s)), rel=1e-12)
    A, B, C, D, _, _ = LTICompensator(lead, on="feedback", reference_gain=2.0).continuous(SIG)
    g = _freq(A, B, C, D, s)
    assert g[0, 0] == pytest.approx(2.0) and g[0, 1] == pytest.approx(-complex(lead(s)), rel=1e-12)


def test_discrete_lti_runs_at_its_own_dt() -> None:
    law = LTICompensator(control.tf([1.0], [1.0, -0.5], 0.01))
    R = law.realize(SIG)
    assert R.sample_time == 0.01 and R.A.tolist() == [[0.5]]
    with pytest.raises(SimulationError, match="differs"):
        LTICompensator(control.tf([1.0], [1.0, -0.5], 0.01), sample_time=0.02)


def test_set_gains_validates_and_bumps_revision() -> None:
    law = StateFeedback([[1.0, 2.0]])
    r0 = law.revision
    law.set_gains([[5.0, 6.0]])
    assert law.revision == r0 + 1 and law.realize(SIG).D.tolist() == [[-5.0, -6.0]]
    with pytest.raises(ShapeError, match="keep the shapes"):
        law.set_gains([[1.0, 2.0, 3.0]])
    with pytest.raises(ParameterError, match="non-finite"):
        law.set_gains([[np.nan, 1.0]])
    pid = PID(1, 1, 0, 0)
    pid.set_gains(kp=2.0)
    assert pid.kp == 2.0
    with pytest.raises(ParameterError, match="tau"):
        pid.set_gains(kd=1.0)


def test_bad_input_raises_clear_errors() -> None:
    with pytest.raises(ShapeError, match="n_x=2"):
        StateFeedback([[1.0, 2.0, 3.0]]).realize(SIG)
    with pytest.raises(ShapeError, match="K_i and E"):
        StateFeedback([[1.0, 2.0]], K_i=[[1.0]])
    with pytest.raises(ShapeError, match="K_i has shape"):
        StateFeedback([[1.0, 2.0]], K_i=[[1.0, 1.0]], E=[[1.0, 0.0]])
    with pytest.raises(SimulationError, match="sample_time"):
        PID(1, 0, 0, 0, sample_time=0.0)
    with pytest.raises(SimulationError, match="sample_time"):
        PV(1, 1, sample_time=-1e-3)
    with pytest.raises(UnknownNameError, match="tustin"):
        PID(1, 0, 0, 0, sample_time=0.1, method="tustn")
    with pytest.raises(ParameterError, match="kp"):
        PID(float("nan"), 0, 0, 0)
    with pytest.raises(ParameterError, match="u_min"):
        PID(1, 1, 0, 0, u_min=1.0, u_max=-1.0)
    with pytest.raises(UnknownNameError, match="not a state"):
        PID(1, 0, 0, 0, measure="theta").realize(SIG)
    with pytest.raises(ParameterError, match="cannot be realized"):
        LTICompensator(control.tf([1.0, 0.0, 0.0], [1.0, 1.0]))
    with pytest.raises(ShapeError, match="TransferFunction"):
        LTICompensator([1.0, 2.0])  # type: ignore[arg-type]
