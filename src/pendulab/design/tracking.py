"""Tracking controller with integral action by eigenvector assignment (D'Azzo & Houpis).

Dissertation section 3.3 and Appendix C. Integrators of the tracking error ż = r − E x (eq. 10)
augment the plant to Ā = [A 0; −E 0], B̄ = [B; 0] (eqs 11, 13). For every desired closed-loop
eigenvalue λ_i the vector [ν_i; g_i] is taken in the kernel of S̄(λ_i) = [Ā − λ_i I, B̄]
(eqs 25, 27); then K̄ = G V⁻¹ (eqs 29–30), and Ā + B̄K̄ has eigenvalues λ_i and eigenvectors ν_i
(eq. 24).

Sign convention. The dissertation writes u = K1 x + K2 z = K̄ x' (eq. 14; closed loop Ā + B̄K̄,
eq. 19). pendulab writes u = −K x − K_i z, so **K = −K1 and K_i = −K2**. The results keep both:
``K1``, ``K2`` as the dissertation prints them (K1 ≈ [0.2271 −1.7318 0.1085 −0.2431],
K2 ≈ −0.1990, eqs 190–191) and ``K``, ``K_i`` for :class:`pendulab.control.StateFeedback`.

With one input the kernel of S̄(λ) is one-dimensional, so K̄ is unique and equals Ackermann's
formula; with m inputs the kernel has dimension m, an eigenvalue may be repeated up to m times
(one kernel basis vector per repetition), and the choice of vectors is a design freedom: this
module takes the orthonormal kernel basis in order, as a reproducible default.
"""

from __future__ import annotations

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
    require_controllable,
    require_tracking_rank,
    state_matrices,
    to_jsonable,
)
from pendulab.errors import DesignError, SpecificationError

__all__ = [
    "EigenvectorAssignment",
    "TrackingDesign",
    "eigenvector_assignment",
    "tracking_controller",
]


def _desired_poles(poles: ArrayLike, size: int, m: int) -> np.ndarray:
    """Validate the requested spectrum: size entries, finite, conjugate-closed, multiplicity ≤ m."""
    lam = np.atleast_1d(np.asarray(poles, dtype=complex))
    if lam.ndim != 1 or lam.size != size:
        raise SpecificationError(f"need exactly {size} closed-loop eigenvalues, got {poles!r}")
    if not np.all(np.isfinite(lam)):
        raise SpecificationError(f"eigenvalues must be finite, got {poles!r}")
    scale = max(1.0, float(np.max(np.abs(lam))))
    tol = 1e-9 * scale
    for value in lam:
        if abs(value.imag) > tol and np.min(np.abs(lam - np.conj(value))) > tol:
            raise SpecificationError(
                f"complex eigenvalue {value} has no conjugate partner in {lam.tolist()}; a "
                "real gain needs conjugate pairs"
            )
        count = int(np.sum(np.abs(lam - value) <= tol))
        if count > m:
            raise SpecificationError(
                f"eigenvalue {value} is requested {count} times but the plant has m = {m} "
                f"input(s): eigenvector assignment gives each eigenvalue at most m independent "
                "eigenvectors (the kernel of [A − λI, B] has dimension m), so choose distinct values"
            )
    return lam


@dataclass(frozen=True, eq=False)
class EigenvectorAssignment:
    """Result of :func:`eigenvector_assignment` (dissertation eqs 24–30).

    Attributes:
        A, B: the pair (N×N, N×m) whose feedback is designed.
        poles: the assigned eigenvalues λ_i (N).
        V: eigenvectors ν_i as columns (N×N, complex when some λ_i are).
        G: g_i = K̄ ν_i as columns (m×N), eq. 26.
        K_bar: gain of u = +K̄ x (m×N), eq. 30 — the dissertation's sign.
        achieved_poles: eigenvalues of A + B K̄ computed by numpy, sorted.
        cond_V: condition number of V (large → the assignment is sensitive).
    """

    A: FloatArray
    B: FloatArray
    poles: np.ndarray
    V: np.ndarray
    G: np.ndarray
    K_bar: FloatArray
    achieved_poles: np.ndarray
    cond_V: float

    def to_dict(self) -> dict[str, Any]:
        names = ["A", "B", "poles", "V", "G", "K_bar", "achieved_poles", "cond_V"]
        out = {"method": "eigenvector_assignment"} | {k: getattr(self, k) for k in names}
        return dict(to_jsonable(out))


def eigenvector_assignment(A: ArrayLike, B: ArrayLike, poles: ArrayLike) -> EigenvectorAssignment:
    """State feedback u = K̄ x with eig(A + BK̄) = poles, by eigenvector assignment.

    For each λ_i a kernel vector [ν_i; g_i] of [A − λ_i I, B] (dissertation eqs 25, 27); the
    j-th repetition of an eigenvalue takes the j-th kernel basis vector; conjugate eigenvalues
    take conjugate vectors, so K̄ = G V⁻¹ (eq. 30) is real. Each [ν_i; g_i] is scaled so that
    ν_i has unit norm (Appendix C scales by the first entry instead; the scale cancels in G V⁻¹).

    Args:
        A: N×N.
        B: N×m.
        poles: N desired eigenvalues (complex ones in conjugate pairs), each at most m times.

    Returns:
        :class:`EigenvectorAssignment`; note the **dissertation sign** u = +K̄ x.

    Raises:
        ShapeError: bad shapes.
        SpecificationError: wrong number of eigenvalues, a missing conjugate, a multiplicity > m.
        DesignError: (A, B) not controllable, or V singular (the chosen eigenvectors are not
            independent — possible with m > 1; move an eigenvalue slightly).
    """
    a, b = state_matrices(A, B)
    size, m = b.shape
    lam = _desired_poles(poles, size, m)
    require_controllable(a, b)
    V = np.zeros((size, size), dtype=complex)
    G = np.zeros((m, size), dtype=complex)
    scale = max(1.0, float(np.max(np.abs(lam))))
    done = np.zeros(size, dtype=bool)
    for i, value in enumerate(lam):
        if done[i]:
            continue
        previous = int(np.sum(np.abs(lam[:i] - value) <= 1e-9 * scale))
        s_bar = np.hstack([a - value * np.eye(size), b.astype(complex)])
        kernel = scipy.linalg.null_space(s_bar)
        if kernel.shape[1] < m:  # pragma: no cover - excluded by the controllability test
            raise DesignError(f"kernel of [A − λI, B] at λ = {value} has dimension < m = {m}")
        vec = kernel[:, previous]
        nu, g = vec[:size], vec[size:]
        norm = np.linalg.norm(nu)
        if norm <= 1e-12:
            raise DesignError(f"kernel vector at λ = {value} has a zero eigenvector part")
        # Fix the phase so that the largest entry of ν is real positive (reproducible output).
        phase = nu[np.argmax(np.abs(nu))] / abs(nu[np.argmax(np.abs(nu))])
        nu, g = nu / (norm * phase), g / (norm * phase)
        V[:, i], G[:, i] = nu, g
        done[i] = True
        if abs(value.imag) > 1e-9 * scale:
            partners = np.where(~done & (np.abs(lam - np.conj(value)) <= 1e-9 * scale))[0]
            j = int(partners[0])
            V[:, j], G[:, j] = np.conj(nu), np.conj(g)
            done[j] = True
    cond = float(np.linalg.cond(V))
    if not np.isfinite(cond) or cond > 1e12:
        raise DesignError(
            f"the eigenvector matrix V is singular (cond = {cond:.3g}); the assignment of eq. 30 "
            "needs independent eigenvectors — choose other eigenvalues"
        )
    k_complex = np.linalg.solve(V.T, G.T).T
    if np.max(np.abs(k_complex.imag)) > 1e-8 * max(1.0, float(np.max(np.abs(k_complex.real)))):
        raise DesignError(f"eigenvector assignment gave a complex gain {k_complex}")  # pragma: no cover
    k_bar = np.asarray(k_complex.real, dtype=float)
    achieved = np.sort_complex(np.linalg.eigvals(a + b @ k_bar))
    return EigenvectorAssignment(
        A=a,
        B=b,
        poles=lam,
        V=V,
        G=G,
        K_bar=k_bar,
        achieved_poles=achieved,
        cond_V=cond,
    )


@dataclass(frozen=True, eq=False)
class TrackingDesign:
    """Result of :func:`tracking_controller` (dissertation section 3.3, Appendix C).

    Attributes:
        A, B, E: plant (n×n, n×m) and tracked outputs (p×n).
        A_bar, B_bar: augmented system, eq. 13.
        rank_singular_values: singular values of [B A; 0 −E], eq. 16.
        assignment: the eigenvector assignment on (Ā, B̄) (V, G, K̄, eqs 25–30).
        K1, K2: the dissertation's gains, u = K1 x + K2 z (eq. 14), m×n and m×p.
        K, K_i: pendulab's gains, u = −K x − K_i z: K = −K1, K_i = −K2.
        poles: eigenvalues of Ā + B̄K̄ computed by numpy (eq. 22).
        closed_loop: ``control.StateSpace`` of eq. 21; input r, outputs [x; z; u].
        references: equation per quantity.
    """

    A: FloatArray
    B: FloatArray
    E: FloatArray
    A_bar: FloatArray
    B_bar: FloatArray
    rank_singular_values: FloatArray
    assignment: EigenvectorAssignment
    K1: FloatArray
    K2: FloatArray
    K: FloatArray
    K_i: FloatArray
    poles: np.ndarray
    closed_loop: Any
    references: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        names = [
            "A", "B", "E", "A_bar", "B_bar", "rank_singular_values", "K1", "K2", "K", "K_i",
            "poles", "closed_loop", "references",
        ]  # fmt: skip
        out = {"method": "tracking_controller"} | {k: getattr(self, k) for k in names}
        out["assignment"] = self.assignment.to_dict()
        return dict(to_jsonable(out))

    def controller(self, *, sample_time: float | None = None, method: str = "zoh") -> Any:
        """The law u = −K x − K_i z, ż = r − E x as a :class:`pendulab.control.StateFeedback`."""
        from pendulab.control.statefeedback import StateFeedback

        return StateFeedback(self.K, K_i=self.K_i, E=self.E, sample_time=sample_time, method=method)


def tracking_controller(A: ArrayLike, B: ArrayLike, E: ArrayLike, poles: ArrayLike) -> TrackingDesign:
    """Tracking controller with integrators by eigenvector assignment (dissertation §3.3).

    Args:
        A: plant state matrix, n×n.
        B: input matrix, n×m.
        E: p×n selection of the tracked outputs w = E x (a length-n vector is one row; the
            Furuta design tracks θ1 with E = [1 0 0 0], Appendix C ``E = C(1,:)``).
        poles: the n + p eigenvalues of the augmented closed loop (eq. 22).

    Returns:
        :class:`TrackingDesign` with the dissertation's K1, K2 and pendulab's K = −K1, K_i = −K2.

    Raises:
        ShapeError: bad shapes.
        SpecificationError: see :func:`eigenvector_assignment`.
        DesignError: (A, B) not controllable (eq. 17), or the rank condition of eq. 16 fails.
    """
    a, b = state_matrices(A, B)
    n = a.shape[0]
    e = output_selection(E, n)
    require_controllable(a, b)
    sv = require_tracking_rank(a, b, e)
    a_bar, b_bar = augment(a, b, e)
    result = eigenvector_assignment(a_bar, b_bar, poles)
    k_bar = result.K_bar
    k1, k2 = k_bar[:, :n].copy(), k_bar[:, n:].copy()
    return TrackingDesign(
        A=a,
        B=b,
        E=e,
        A_bar=a_bar,
        B_bar=b_bar,
        rank_singular_values=sv,
        assignment=result,
        K1=k1,
        K2=k2,
        K=-k1,
        K_i=-k2,
        poles=result.achieved_poles,
        closed_loop=integral_loop(a_bar, b_bar, -k_bar, n),
        references={
            "z": "dissertation eq. 10, z' = r - E x",
            "A_bar, B_bar": "dissertation eqs 11, 13",
            "rank": "dissertation eqs 16-17",
            "V, G": "dissertation eqs 25-28 (kernel of S(lambda_i) = [A_bar - lambda_i I, B_bar])",
            "K_bar": "dissertation eqs 29-30, K_bar = G V^-1, u = K1 x + K2 z (eq. 14)",
            "K, K_i": "pendulab sign: u = -K x - K_i z, K = -K1, K_i = -K2",
            "poles": "dissertation eq. 22, eig(A_bar + B_bar K_bar)",
        },
    )
