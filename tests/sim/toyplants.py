"""Small plants that follow the pendulab plant contract, written by hand for the engine tests.

* ``Linear2``: m q̈ = −k q − c q̇ + u + w  (state [q, q̇]); exact solution by the matrix exponential.
* ``CartPendulum``: the slides' (003) textbook cart with a point-mass pendulum, M=10 kg, m=2 kg,
  l=1 m, g=9.8 m/s², frictionless; θ = φ − π/2 with φ measured from the horizontal (counter-
  clockwise), so θ > 0 leans the mass to −x: mass at (x − l sin θ, l cos θ).  State [x, ẋ, θ, θ̇].
  Lagrange: (M+m) ẍ − m l cos θ θ̈ + m l sin θ θ̇² = F + w_x ;  −m l cos θ ẍ + m l² θ̈ − m g l sin θ = w_θ.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import control
import numba as nb
import numpy as np


@nb.njit(cache=True)
def linear2_rhs(x, u, w, p, dx):  # type: ignore[no-untyped-def]
    m, k, c = p[0], p[1], p[2]
    dx[0] = x[1]
    dx[1] = (-k * x[0] - c * x[1] + u[0] + w[0]) / m


@nb.njit(cache=True)
def cartpend_rhs(x, u, w, p, dx):  # type: ignore[no-untyped-def]
    M, m, l, g = p[0], p[1], p[2], p[3]
    th, thd = x[2], x[3]
    s, c = math.sin(th), math.cos(th)
    a11, a12 = M + m, -m * l * c
    a21, a22 = -m * l * c, m * l * l
    f1 = u[0] + w[0] - m * l * s * thd * thd
    f2 = w[1] + m * g * l * s
    det = a11 * a22 - a12 * a21
    dx[0] = x[1]
    dx[2] = x[3]
    dx[1] = (a22 * f1 - a12 * f2) / det
    dx[3] = (a11 * f2 - a21 * f1) / det


@nb.njit(cache=True)
def _output(x, p, y):  # type: ignore[no-untyped-def]
    for i in range(y.shape[0]):
        y[i] = x[i]


class Compiled(NamedTuple):
    rhs: object
    output: object
    p: np.ndarray
    param_names: tuple[str, ...]
    n_x: int
    n_u: int
    n_y: int
    n_q: int


class _Toy:
    name = "toy"
    input_names: tuple[str, ...] = ("u",)
    param_names: tuple[str, ...] = ()
    _rhs: object = None

    def __init__(self, **params: float) -> None:
        self.params = dict(self.defaults, **params)  # type: ignore[attr-defined]
        for k, v in self.params.items():
            if not math.isfinite(v):
                raise ValueError(f"{k}={v} must be finite")

    def with_params(self, **overrides: float) -> _Toy:
        return type(self)(**dict(self.params, **overrides))

    @property
    def p(self) -> np.ndarray:
        return np.array([self.params[n] for n in self.param_names], dtype=float)

    @property
    def n_x(self) -> int:
        return len(self.state_names)  # type: ignore[attr-defined]

    n_u = 1

    @property
    def n_q(self) -> int:
        return len(self.coordinates)  # type: ignore[attr-defined]

    @property
    def compiled(self) -> Compiled:
        return Compiled(self._rhs, _output, self.p, self.param_names, self.n_x, 1, self.n_x, self.n_q)

    def rhs(self, x, u=None, w=None):  # type: ignore[no-untyped-def]
        dx = np.empty(self.n_x)
        u_ = np.atleast_1d(np.asarray(0.0 if u is None else u, dtype=float))
        w_ = np.zeros(self.n_q) if w is None else np.asarray(w, dtype=float)
        self._rhs(np.ascontiguousarray(x, dtype=float), u_, w_, self.p, dx)  # type: ignore[operator]
        return dx

    def linearize(self, x0=None, u0=None) -> control.StateSpace:  # type: ignore[no-untyped-def]
        x0 = np.zeros(self.n_x) if x0 is None else np.asarray(x0, dtype=float)
        eps = 1e-6
        A = np.column_stack(
            [(self.rhs(x0 + eps * e) - self.rhs(x0 - eps * e)) / (2 * eps) for e in np.eye(self.n_x)]
        )
        B = ((self.rhs(x0, eps) - self.rhs(x0, -eps)) / (2 * eps)).reshape(-1, 1)
        return control.ss(A, B, np.eye(self.n_x), np.zeros((self.n_x, 1)))


class Linear2(_Toy):
    name = "toy-linear2"
    state_names = ("q", "q_dot")
    state_units = ("m", "m/s")
    coordinates = ("q",)
    q_index = (0,)
    qd_index = (1,)
    param_names = ("m", "k", "c")
    defaults = {"m": 1.0, "k": 4.0, "c": 0.4}
    _rhs = staticmethod(linear2_rhs)

    @property
    def A(self) -> np.ndarray:
        m, k, c = self.p
        return np.array([[0.0, 1.0], [-k / m, -c / m]])

    @property
    def B(self) -> np.ndarray:
        return np.array([[0.0], [1.0 / self.p[0]]])


class CartPendulum(_Toy):
    name = "toy-cart-pendulum"
    state_names = ("x", "x_dot", "theta", "theta_dot")
    state_units = ("m", "m/s", "rad", "rad/s")
    coordinates = ("x", "theta")
    q_index = (0, 2)
    qd_index = (1, 3)
    param_names = ("M", "m", "l", "g")
    defaults = {"M": 10.0, "m": 2.0, "l": 1.0, "g": 9.8}
    _rhs = staticmethod(cartpend_rhs)
