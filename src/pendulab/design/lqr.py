"""Linear-quadratic regulators: LQR, discrete LQR, Bryson's rule, and LQR with integral action.

Sign convention. pendulab writes every state feedback as **u = −K x** (plus ``N r − K_i z`` when
there is a reference and integrators, see :mod:`pendulab.control`). This is MATLAB's and
python-control's ``lqr`` convention, so the thesis's gain (thesis eq. 11.39,
K = [−44.72 200.80 −49.77 27.38] for Q = diag(0.4, 4.5, 0, 0), R = 0.0002, eq. 11.38) is used as
printed: u = 44.72 x_c − 200.80 α + 49.77 ẋ_c − 27.38 α̇ (state [x_c, α, ẋ_c, α̇], thesis eq.
11.25). The dissertation's LQR-I (dissertation eq. 50, u = −[K1 K2][x; z]) is in the same
convention: K = K1, K_i = K2. (Its tracking controller, eq. 14, is not: see
:mod:`pendulab.design.tracking`.)

Cost (dissertation eq. 36, thesis ch. 11): J = ∫₀^∞ xᵀQx + uᵀRu dt (the factor ½ of eq. 36 does
not change K). Riccati equation (dissertation eq. 45): AᵀS + SA − SBR⁻¹BᵀS + Q = 0,
K = R⁻¹BᵀS (eq. 44). Discrete: S = AᵀSA − AᵀSB(R + BᵀSB)⁻¹BᵀSA + Q,
K = (R + BᵀSB)⁻¹BᵀSA, u[k] = −K x[k].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from pendulab.design._matrices import (
    FloatArray,
    augment,
    integral_loop,
    output_selection,
    regulator_loop,
    require_detectable,
    require_stabilizable,
    require_tracking_rank,
    state_matrices,
    to_jsonable,
    weight,
)
from pendulab.errors import DesignError, SolverError, SpecificationError

__all__ = [
    "BrysonWeights",
    "LQRDesign",
    "LQRIDesign",
    "bryson_weights",
    "dlqr",
    "lqr",
    "lqr_integral",
]


def _care(a: FloatArray, b: FloatArray, q: FloatArray, r: FloatArray) -> FloatArray:
    try:
        s = scipy.linalg.solve_continuous_are(a, b, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"the continuous algebraic Riccati equation has no solution: {exc}") from exc
    return np.asarray(0.5 * (s + s.T), dtype=float)


def _dare(a: FloatArray, b: FloatArray, q: FloatArray, r: FloatArray) -> FloatArray:
    try:
        s = scipy.linalg.solve_discrete_are(a, b, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"the discrete algebraic Riccati equation has no solution: {exc}") from exc
    return np.asarray(0.5 * (s + s.T), dtype=float)


@dataclass(frozen=True, eq=False)
class LQRDesign:
    """Result of :func:`lqr` or :func:`dlqr`.

    Attributes:
        A, B: the plant (n×n, n×m), continuous or discrete per ``sample_time``.
        Q, R: the weights (n×n PSD, m×m PD).
        K: gain (m×n) of u = −K x.
        S: stabilizing Riccati solution (n×n, symmetric PSD); the optimal cost from x0 is x0ᵀ S x0.
        poles: eigenvalues of A − BK (closed loop), sorted by real part.
        riccati_residual: ‖Riccati residual‖_F / max(1, ‖Q‖_F) at the returned S.
        sample_time: None for continuous time, else T in s.
        closed_loop: ``control.StateSpace`` of u = −Kx + v; input v, outputs [x; u].
        references: which source equation each quantity follows.
    """

    A: FloatArray
    B: FloatArray
    Q: FloatArray
    R: FloatArray
    K: FloatArray
    S: FloatArray
    poles: np.ndarray
    riccati_residual: float
    sample_time: float | None
    closed_loop: Any
    references: dict[str, str] = field(default_factory=dict)

    @property
    def method(self) -> str:
        return "lqr" if self.sample_time is None else "dlqr"

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable dictionary of every field (complex numbers as [re, im])."""
        out = {
            "method": self.method,
            "A": self.A,
            "B": self.B,
            "Q": self.Q,
            "R": self.R,
            "K": self.K,
            "S": self.S,
            "poles": self.poles,
            "riccati_residual": self.riccati_residual,
            "sample_time": self.sample_time,
            "closed_loop": self.closed_loop,
            "references": self.references,
        }
        return dict(to_jsonable(out))

    def controller(self, *, method: str = "zoh") -> Any:
        """The law u = −K x as a :class:`pendulab.control.StateFeedback`.

        A :func:`dlqr` design runs at its own ``sample_time``; ``method`` only matters there.
        """
        from pendulab.control.statefeedback import StateFeedback

        return StateFeedback(self.K, sample_time=self.sample_time, method=method)


def lqr(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike) -> LQRDesign:
    """Continuous-time LQR: the gain K of u = −K x minimizing ∫ xᵀQx + uᵀRu dt.

    Follows dissertation eqs 36–45 (thesis ch. 11 uses MATLAB's ``lqr``, same convention).

    Args:
        A: state matrix, n×n.
        B: input matrix, n×m.
        Q: state weight, n×n symmetric PSD (a length-n vector is a diagonal).
        R: input weight, m×m symmetric PD (a scalar when m = 1).

    Returns:
        :class:`LQRDesign` with K (m×n), the Riccati solution S, the closed-loop poles and the
        Riccati residual.

    Raises:
        ShapeError: A not square, B with the wrong row count, Q or R of the wrong size.
        SpecificationError: non-finite entries, Q not symmetric PSD, R not symmetric PD.
        DesignError: (A, B) not stabilizable or (Q^½, A) not detectable (an unstable or marginal
            mode unseen by the cost), named by its eigenvalue.
        SolverError: the Riccati solver fails.
    """
    a, b = state_matrices(A, B)
    n, m = b.shape
    q = weight(Q, "Q", n, definite=False)
    r = weight(R, "R", m, definite=True)
    require_stabilizable(a, b)
    require_detectable(a, q)
    s = _care(a, b, q, r)
    k = np.asarray(np.linalg.solve(r, b.T @ s), dtype=float)
    residual = a.T @ s + s @ a - s @ b @ np.linalg.solve(r, b.T @ s) + q
    res = float(np.linalg.norm(residual) / max(1.0, float(np.linalg.norm(q))))
    poles = np.linalg.eigvals(a - b @ k)
    if np.max(poles.real) >= 0.0:
        raise SolverError(f"the Riccati solution is not stabilizing: closed-loop poles {poles}")
    return LQRDesign(
        A=a,
        B=b,
        Q=q,
        R=r,
        K=k,
        S=s,
        poles=np.sort_complex(poles),
        riccati_residual=res,
        sample_time=None,
        closed_loop=regulator_loop(a, b, k, None),
        references={
            "cost": "dissertation eq. 36; thesis ch. 11 (MATLAB lqr)",
            "S": "dissertation eq. 45 (algebraic Riccati equation)",
            "K": "dissertation eq. 44, K = R^-1 B^T S; u = -K x (eq. 33)",
            "poles": "eig(A - B K), dissertation eq. 34",
        },
    )


def dlqr(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, *, sample_time: float) -> LQRDesign:
    """Discrete-time LQR for x[k+1] = A x[k] + B u[k], u[k] = −K x[k].

    Minimizes Σ x[k]ᵀQx[k] + u[k]ᵀRu[k]. Use :func:`pendulab.design.discretize.c2d` (ZOH) to get
    (A, B) from a continuous plant: the pair must be the sampled plant, not the continuous one.

    Args:
        A: discrete state matrix, n×n.
        B: discrete input matrix, n×m.
        Q: n×n symmetric PSD.
        R: m×m symmetric PD.
        sample_time: T > 0 in s (recorded in the result and the closed loop).

    Raises:
        SpecificationError: ``sample_time`` not finite and positive, and as :func:`lqr`.
        ShapeError, DesignError, SolverError: as :func:`lqr`, with stability meaning |λ| < 1.
    """
    if not (isinstance(sample_time, int | float) and math.isfinite(sample_time) and sample_time > 0):
        raise SpecificationError(f"sample_time must be a finite time > 0 s, got {sample_time!r}")
    a, b = state_matrices(A, B)
    n, m = b.shape
    q = weight(Q, "Q", n, definite=False)
    r = weight(R, "R", m, definite=True)
    require_stabilizable(a, b, discrete=True)
    require_detectable(a, q, discrete=True)
    s = _dare(a, b, q, r)
    g = r + b.T @ s @ b
    k = np.asarray(np.linalg.solve(g, b.T @ s @ a), dtype=float)
    residual = a.T @ s @ a - a.T @ s @ b @ np.linalg.solve(g, b.T @ s @ a) + q - s
    res = float(np.linalg.norm(residual) / max(1.0, float(np.linalg.norm(q))))
    poles = np.linalg.eigvals(a - b @ k)
    if np.max(np.abs(poles)) >= 1.0:
        raise SolverError(f"the discrete Riccati solution is not stabilizing: poles {poles}")
    return LQRDesign(
        A=a,
        B=b,
        Q=q,
        R=r,
        K=k,
        S=s,
        poles=np.sort_complex(poles),
        riccati_residual=res,
        sample_time=float(sample_time),
        closed_loop=regulator_loop(a, b, k, float(sample_time)),
        references={
            "S": "discrete algebraic Riccati equation",
            "K": "K = (R + B^T S B)^-1 B^T S A; u[k] = -K x[k]",
        },
    )


@dataclass(frozen=True, eq=False)
class BrysonWeights:
    """Q and R from Bryson's rule (Bryson & Ho 1975, cited by thesis §11, after eq. 11.38).

    Q_ii = 1 / x_max,i² (0 for an unbounded state), R_jj = 1 / u_max,j².

    Attributes:
        Q: n×n diagonal, units 1/(unit of x_i)².
        R: m×m diagonal, 1/(unit of u_j)².
        x_max: the maximum acceptable deviations (inf = not weighted).
        u_max: the maximum acceptable inputs.
    """

    Q: FloatArray
    R: FloatArray
    x_max: FloatArray
    u_max: FloatArray

    def to_dict(self) -> dict[str, Any]:
        x_max = [None if math.isinf(v) else float(v) for v in self.x_max]
        return {
            "method": "bryson",
            "Q": self.Q.tolist(),
            "R": self.R.tolist(),
            "x_max": x_max,
            "u_max": self.u_max.tolist(),
        }


def bryson_weights(x_max: Sequence[float] | ArrayLike, u_max: Sequence[float] | ArrayLike) -> BrysonWeights:
    """Bryson's rule: weights from the largest acceptable state and input values.

    Args:
        x_max: length n, each > 0 in the unit of its state (``math.inf`` for a state that is
            not penalized, giving a zero weight like the velocities of thesis eq. 11.38).
        u_max: length m (or a scalar), each finite and > 0 in the unit of its input.

    Raises:
        SpecificationError: an entry ≤ 0 or NaN, or an infinite u_max (R must be definite).
    """
    x = np.atleast_1d(np.asarray(x_max, dtype=float))
    u = np.atleast_1d(np.asarray(u_max, dtype=float))
    if x.ndim != 1 or x.size == 0 or np.any(np.isnan(x)) or np.any(x <= 0):
        raise SpecificationError(
            f"x_max must be a non-empty vector of values > 0 (inf allowed), got {x_max!r}"
        )
    if u.ndim != 1 or u.size == 0 or not np.all(np.isfinite(u)) or np.any(u <= 0):
        raise SpecificationError(f"u_max must be finite values > 0, got {u_max!r}")
    return BrysonWeights(Q=np.diag(1.0 / x**2), R=np.diag(1.0 / u**2), x_max=x.copy(), u_max=u.copy())


@dataclass(frozen=True, eq=False)
class LQRIDesign:
    """Result of :func:`lqr_integral` (dissertation section 3.4.1, Appendix D).

    Attributes:
        A, B, E: plant (n×n, n×m) and tracked-output selection (p×n), w = E x.
        A_bar, B_bar: augmented system (dissertation eq. 49), (n+p)×(n+p) and (n+p)×m.
        Q, R: weights on the augmented state x' = [x; z] ((n+p)×(n+p)) and on u (m×m).
        K_bar: [K1 K2] (m×(n+p)), u = −K_bar x' (eq. 50).
        K1: state gain (m×n); pendulab's ``K``.
        K2: integral gain (m×p); pendulab's ``K_i``.
        S: Riccati solution of the augmented problem.
        poles: eigenvalues of Ā − B̄K̄ (eq. 52).
        rank_singular_values: singular values of [B A; 0 −E] (eq. 16 rank test).
        riccati_residual: relative residual of eq. 45 on the augmented system.
        closed_loop: ``control.StateSpace`` of eq. 51: input r (p), states and outputs
            [x; z] followed by u = −K1 x − K2 z.
        references: equation per quantity.
    """

    A: FloatArray
    B: FloatArray
    E: FloatArray
    A_bar: FloatArray
    B_bar: FloatArray
    Q: FloatArray
    R: FloatArray
    K_bar: FloatArray
    K1: FloatArray
    K2: FloatArray
    S: FloatArray
    poles: np.ndarray
    rank_singular_values: FloatArray
    riccati_residual: float
    closed_loop: Any
    references: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable dictionary of every field."""
        names = [
            "A", "B", "E", "A_bar", "B_bar", "Q", "R", "K_bar", "K1", "K2", "K", "K_i", "S", "poles",
            "rank_singular_values", "riccati_residual", "closed_loop", "references",
        ]  # fmt: skip
        out = {"method": "lqr_integral"} | {k: getattr(self, k) for k in names}
        return dict(to_jsonable(out))

    @property
    def K(self) -> FloatArray:
        """pendulab's state gain (u = −K x − K_i z): equal to K1 (same sign convention)."""
        return self.K1

    @property
    def K_i(self) -> FloatArray:
        """pendulab's integral gain: equal to K2."""
        return self.K2

    def controller(self, *, sample_time: float | None = None, method: str = "zoh") -> Any:
        """The law u = −K1 x − K2 z, ż = r − E x as a :class:`pendulab.control.StateFeedback`."""
        from pendulab.control.statefeedback import StateFeedback

        return StateFeedback(self.K1, K_i=self.K2, E=self.E, sample_time=sample_time, method=method)


def lqr_integral(A: ArrayLike, B: ArrayLike, E: ArrayLike, Q: ArrayLike, R: ArrayLike) -> LQRIDesign:
    """LQR with integral action (LQR-I) on the augmented system of dissertation eq. 49.

    ż = r − E x (eq. 48), Ā = [A 0; −E 0], B̄ = [B; 0], u = −K1 x − K2 z (eq. 50). The LQR of
    (Ā, B̄, Q, R) gives K̄ = [K1 K2]. The rank condition of eq. 16 is checked first, as
    Appendix D does.

    Args:
        A: n×n.
        B: n×m.
        E: p×n selection of the tracked outputs (a length-n vector is one row).
        Q: (n+p)×(n+p) symmetric PSD weight on [x; z] (a vector is a diagonal).
        R: m×m symmetric PD.

    Raises:
        ShapeError, SpecificationError: bad shapes or weights (see :func:`lqr`).
        DesignError: the rank condition of eq. 16 fails, (Ā, B̄) is not stabilizable, or
            (Q^½, Ā) is not detectable (every integrator state needs a positive weight).
        SolverError: the Riccati solver fails.
    """
    a, b = state_matrices(A, B)
    n = a.shape[0]
    e = output_selection(E, n)
    sv = require_tracking_rank(a, b, e)
    a_bar, b_bar = augment(a, b, e)
    base = lqr(a_bar, b_bar, Q, R)
    k_bar = base.K
    if not np.all(np.isfinite(k_bar)):
        raise DesignError("LQR-I produced a non-finite gain")
    return LQRIDesign(
        A=a,
        B=b,
        E=e,
        A_bar=a_bar,
        B_bar=b_bar,
        Q=base.Q,
        R=base.R,
        K_bar=k_bar,
        K1=k_bar[:, :n].copy(),
        K2=k_bar[:, n:].copy(),
        S=base.S,
        poles=base.poles,
        rank_singular_values=sv,
        riccati_residual=base.riccati_residual,
        closed_loop=integral_loop(a_bar, b_bar, k_bar, n),
        references={
            "z": "dissertation eq. 48, z' = r - E x",
            "A_bar, B_bar": "dissertation eq. 49",
            "rank": "dissertation eq. 16 (Appendix D checks it before lqr)",
            "K_bar": "dissertation eq. 50, u = -K_bar x'; Appendix D: lqr(Abarra, Bbarra, Q, R)",
            "poles": "dissertation eq. 52, eig(A_bar - B_bar K_bar)",
        },
    )
