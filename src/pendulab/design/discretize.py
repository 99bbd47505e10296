"""Discretization of designed controllers (zoh, tustin, euler) and sampled-data LQR design.

Slides 003, "Discretização": a digital controller samples e(kT) and holds its output for one
period; with a zero-order hold (SOZ) C_D(z) = Z{L⁻¹[(1 − e^{−Ts}) C(s) / s]}. For the integrator
C(s) = 1/s this is T/(z − 1), whose recursion y[k+1] = y[k] + T e[k] is Euler's method; the
slides' motor example C(s) = 0.25/s gives C(z) = 0.25 T/(z − 1) for T = 0.25 s and 2.5 s.

The three maps, for ẋ = A x + B u, y = C x + D u and sample time T:

* ``zoh``: A_d = e^{AT}, B_d = ∫₀^T e^{Aτ} dτ B (one matrix exponential of [[A, B], [0, 0]] T,
  Van Loan 1978), C, D unchanged — exact for piecewise-constant inputs;
* ``tustin`` (bilinear, s = (2/T)(z − 1)/(z + 1)): with F = (I − AT/2)⁻¹,
  A_d = F (I + AT/2), B_d = F B T, C_d = C F, D_d = D + C F B T/2;
* ``euler`` (forward, s = (z − 1)/T): A_d = I + AT, B_d = BT, C, D unchanged.

Implemented here (not delegated) so that each formula is visible and checked against
``scipy.signal.cont2discrete`` in the tests.
"""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from pendulab.design._matrices import state_matrices
from pendulab.design.lqr import LQRDesign, dlqr
from pendulab.errors import ShapeError, SpecificationError, UnknownNameError, did_you_mean

__all__ = ["METHODS", "c2d", "controller_lti", "discretize_controller", "sampled_lqr"]

METHODS = ("zoh", "tustin", "euler")


def _check(sample_time: float, method: str) -> None:
    if not (isinstance(sample_time, int | float) and math.isfinite(sample_time) and sample_time > 0):
        raise SpecificationError(f"sample_time must be a finite time > 0 s, got {sample_time!r}")
    if method not in METHODS:
        raise UnknownNameError(f"unknown discretization method {method!r}{did_you_mean(method, METHODS)}")


def _discretize_matrices(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, t: float, method: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n, m = b.shape
    if method == "zoh":
        block = np.zeros((n + m, n + m))
        block[:n, :n], block[:n, n:] = a * t, b * t
        e = scipy.linalg.expm(block)
        return e[:n, :n], e[:n, n:], c.copy(), d.copy()
    if method == "tustin":
        f = np.linalg.inv(np.eye(n) - a * t / 2.0)
        return f @ (np.eye(n) + a * t / 2.0), f @ b * t, c @ f, d + c @ f @ b * t / 2.0
    return np.eye(n) + a * t, b * t, c.copy(), d.copy()


def c2d(sys: Any, sample_time: float, method: str = "zoh") -> Any:
    """Discretize a continuous LTI system (``control.StateSpace`` or ``TransferFunction``).

    Args:
        sys: continuous-time system (dt = 0); a transfer function comes back as one.
        sample_time: T in s, > 0.
        method: "zoh", "tustin" or "euler".

    Returns:
        The discrete system with ``dt = sample_time``, same type as ``sys``, same labels.

    Raises:
        SpecificationError: T not finite and positive, or ``sys`` already discrete.
        UnknownNameError: an unknown method (the message lists the allowed ones).
        ShapeError: ``sys`` is not a python-control LTI system.
    """
    _check(sample_time, method)
    if not isinstance(sys, control.StateSpace | control.TransferFunction):
        raise ShapeError(f"sys must be a control.StateSpace or TransferFunction, got {type(sys)!r}")
    if sys.dt not in (0, None):
        raise SpecificationError(f"sys is already discrete (dt = {sys.dt}); c2d needs dt = 0")
    ss = control.ss(sys) if isinstance(sys, control.TransferFunction) else sys
    a, b = np.asarray(ss.A, dtype=float), np.asarray(ss.B, dtype=float)
    c, d = np.asarray(ss.C, dtype=float), np.asarray(ss.D, dtype=float)
    if a.shape[0] == 0:  # a static gain is unchanged by any of the three maps
        out = control.ss([], [], [], d, dt=sample_time)
    else:
        ad, bd, cd, dd = _discretize_matrices(a, b, c, d, float(sample_time), method)
        out = control.ss(ad, bd, cd, dd, dt=sample_time)
    if isinstance(sys, control.TransferFunction):
        return control.tf(out)
    return control.ss(
        out.A, out.B, out.C, out.D, dt=sample_time,
        inputs=list(ss.input_labels), outputs=list(ss.output_labels),
    )  # fmt: skip


def controller_lti(design: Any) -> Any:
    """The continuous controller of a design as a ``control.StateSpace`` from [r; x] to u.

    For a design with integrators (``K_i`` and ``E``, e.g. :func:`~pendulab.design.lqr.lqr_integral`
    or :func:`~pendulab.design.tracking.tracking_controller`): state z, ż = r − E x,
    u = −K x − K_i z. For a static gain: no state, u = −K x (inputs x only).

    Raises:
        ShapeError: ``design`` has no gain ``K``.
    """
    if not hasattr(design, "K"):
        raise ShapeError(f"{type(design).__name__} has no state gain K to discretize")
    k = np.atleast_2d(np.asarray(design.K, dtype=float))
    m, n = k.shape
    x_labels = [f"x[{i}]" for i in range(n)]
    u_labels = [f"u[{j}]" for j in range(m)]
    k_i = getattr(design, "K_i", None)
    e = getattr(design, "E", None)
    if k_i is None or e is None:
        return control.ss([], [], [], -k, inputs=x_labels, outputs=u_labels)
    k_i = np.atleast_2d(np.asarray(k_i, dtype=float))
    e = np.atleast_2d(np.asarray(e, dtype=float))
    p = e.shape[0]
    a = np.zeros((p, p))
    b = np.hstack([np.eye(p), -e])
    d = np.hstack([np.zeros((m, p)), -k])
    return control.ss(
        a, b, -k_i, d,
        inputs=[f"r[{i}]" for i in range(p)] + x_labels, outputs=u_labels,
        states=[f"z[{i}]" for i in range(p)],
    )  # fmt: skip


def discretize_controller(design: Any, sample_time: float, method: str = "zoh") -> Any:
    """c2d of a designed controller (:func:`controller_lti`) at ``sample_time``.

    With integrators the integrator becomes z[k+1] = z[k] + T (r − E x) for zoh and euler (the
    slides' remark: ZOH of an integrator is Euler) and the trapezoidal rule for tustin.

    Raises:
        As :func:`c2d` and :func:`controller_lti`.
    """
    return c2d(controller_lti(design), sample_time, method)


def sampled_lqr(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, *, sample_time: float) -> LQRDesign:
    """Discrete-time design: ZOH-sample the plant at T, then :func:`~pendulab.design.lqr.dlqr`.

    The gain is for u[k] = −K x[k] held over [kT, (k+1)T); it tends to the continuous LQR gain as
    T → 0.

    Raises:
        As :func:`c2d` and :func:`~pendulab.design.lqr.dlqr`.
    """
    _check(sample_time, "zoh")
    a, b = state_matrices(A, B)
    n, m = b.shape
    ad, bd, _, _ = _discretize_matrices(a, b, np.eye(n), np.zeros((n, m)), float(sample_time), "zoh")
    return dlqr(ad, bd, Q, R, sample_time=float(sample_time))
