"""Pole placement: generic for any controllable (A, B), and from PO and settling time with extra real
poles for the SPG gantry with the tip output (thesis ch. 10).

Sign convention: u = −K x + N r (as :class:`pendulab.control.StateFeedback`), closed loop
ẋ = (A − BK) x + BN r.
"""

from __future__ import annotations

from collections import Counter
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ..analysis import specs
from ..analysis.linear import controllability
from ..analysis.specs import number
from ..control.spec import LawSpec
from ..errors import DesignError, ShapeError, SpecificationError, numerical
from ._matrices import pole_set, real_array, regulator_loop, state_matrices
from ._siso import positive
from .result import Design, Quantity, SpecCheck
from .units import ONE, SECOND, Signals, Unit, inverse

__all__ = ["place_poles", "pole_placement_from_specs"]

PlaceMethod = Literal["place", "acker"]


def _ab(A: ArrayLike, B: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) validated; a 1-D B is one column (a single input)."""
    b = real_array(B, "B")
    return state_matrices(A, b.reshape(-1, 1) if b.ndim == 1 else b)


def _poles(poles: ArrayLike, n: int) -> np.ndarray:
    return pole_set(poles, "poles", n)


def _multiplicities(p: np.ndarray) -> Counter[complex]:
    rounded = [complex(round(z.real, 9), round(z.imag, 9)) for z in p]
    return Counter(rounded)


def place_poles(
    *,
    A: ArrayLike,
    B: ArrayLike,
    poles: ArrayLike,
    method: PlaceMethod = "place",
    signals: Signals | None = None,
) -> Design:
    """Gain K (m×n) with eig(A − BK) = ``poles``, for any controllable pair; u = −K x.

    Controllability is checked first (rank of [B AB … A^(n−1)B], thesis eq. 10.1). ``method``:

    * ``"place"`` — python-control ``place`` (scipy's Tits–Yang, robust, multi-input). A pole may be
      repeated at most rank(B) times: with one input each closed-loop eigenvalue has a single
      eigenvector, so a multiple pole is a Jordan block, which Tits–Yang's eigenvector assignment
      cannot produce.
    * ``"acker"`` — Ackermann's formula K = [0 … 0 1] Co⁻¹ φ(A), single input only; accepts repeated
      poles but is numerically fragile for large n or ill-conditioned Co.

    Returns a :class:`~pendulab.design.result.Design`: the gain K; intermediate values the
    controllability rank, the desired and achieved poles and the largest |achieved − desired| matched
    pole by pole (also a check row). Desired poles in the right half-plane are placed as asked — the
    stability row then says the closed loop is unstable.

    Raises ShapeError (shapes, pole count), SpecificationError (non-finite, unpaired complex pole,
    unknown method), DesignError (uncontrollable pair; a multiplicity the method cannot give; acker
    with several inputs).
    """
    import control

    a, b = _ab(A, B)
    n, m = b.shape
    p = _poles(poles, n)
    if method not in ("place", "acker"):
        raise SpecificationError(f"method = {method!r} is unknown; allowed: 'place', 'acker'")
    rep = controllability(a, b)
    if not rep.full_rank:
        raise DesignError(
            f"(A, B) is not controllable: rank [B AB … A^{n - 1}B] = {rep.rank} < n = {n}; some "
            "poles cannot be moved (thesis ch. 10: any set of poles needs a controllable pair)"
        )
    rank_b = int(np.linalg.matrix_rank(b))
    mult = _multiplicities(p)
    worst_pole, worst = max(mult.items(), key=lambda kv: kv[1])
    if method == "place" and worst > rank_b:
        raise DesignError(
            f"pole {worst_pole} is repeated {worst} times, but method 'place' (Tits–Yang) allows a "
            f"multiplicity of at most rank(B) = {rank_b}; use method='acker' (single input) or "
            "spread the poles (e.g. −2, −2.01)"
        )
    if method == "acker" and m != 1:
        raise DesignError(f"method 'acker' is for a single input; B has {m} columns — use 'place'")
    with numerical(f"placing the poles {p.tolist()} with {method!r}", error=DesignError):
        K = np.atleast_2d(
            np.asarray(control.place(a, b, p) if method == "place" else control.acker(a, b, p),
                       dtype=float)
        )
        achieved = np.linalg.eigvals(a - b @ K)
    err = _match_error(achieved, p)
    sig = (signals or Signals.generic(n, m)).check(n, m)
    k_q = Quantity.matrix(K, sig.u, inverse(sig.x), "eig(A − BK) = desired poles", rule="[u_i]/[x_j]")
    inter = [
        ("controllability_rank", Quantity(rep.rank, "–", "thesis eq. 10.1")),
        ("desired_poles", Quantity(p, "1/s", "specified")),
        ("K", k_q),
        ("achieved_poles", Quantity(achieved, "1/s", "eig(A − BK)")),
        ("pole_error", Quantity(err, "1/s", "max |achieved − desired|")),
    ]
    scale = max(1.0, float(np.max(np.abs(p))))
    return Design(
        method="place",
        function="pendulab.design.place_poles",
        source="thesis 000, ch. 10 (any controllable pair)",
        law="u = −K x",
        gains={"K": k_q},
        intermediate=dict(inter),
        checks=(SpecCheck("closed-loop poles = desired (max |error|)", "<=", 0.0, err, "1/s", rtol=0.0,
                          atol=1e-6 * scale),),
        closed_loop=regulator_loop(a, b, K, None, sig),
        runs=LawSpec("StateFeedback", {"K": K.tolist()}),
    )


def _match_error(achieved: np.ndarray, desired: np.ndarray) -> float:
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(achieved[:, None] - desired[None, :])
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].max())


def pole_placement_from_specs(
    *,
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    overshoot_pct: float,
    settling_time: float,
    extra_poles: ArrayLike,
    undershoot_max_pct: float | None = None,
    convention: specs.SettlingConvention = "thesis",
    method: PlaceMethod = "place",
    output_name: str = "y",
    signals: Signals | None = None,
) -> Design:
    """Dominant pair from PO and settling time plus real poles, by state feedback (thesis ch. 10).

    ζ from PO (thesis eq. 10.6), ωn = 4/(ζ ts) (eq. 10.8 — eq. 10.7 prints 5, a misprint, see
    :mod:`pendulab.analysis.specs`), p1,2 = −ζωn ± jωn√(1−ζ²) (eq. 10.3–10.5), and the ``extra_poles``
    (eq. 10.10) for the remaining n − 2 states. K by :func:`place_poles`. The reference gain
    N = −1/(C (A − BK)⁻¹ B) gives unit DC gain from r to y = Cx (for the SPG it equals K₁, i.e.
    Quanser's u = −K(x − [r 0 0 0])).

    The achieved PO, undershoot PU (thesis eq. 8.4) and 2 % settling time are computed on the step
    response of y and reported beside the specifications (PO ≤, ts ≤, PU ≤), with e_ss.

    Thesis ch. 10 (SPG, A, B of eq. 9.15–9.16, C = [1 Lp 0 0], Lp = 0.6413 m, eq. 9.22): PO = 5 %,
    ts = 2.2 s → ζ = 0.69, ωn = 2.63 rad/s, p1,2 = −1.8182 ± 1.9067j, p3 = −20, p4 = −40.

    Raises SpecificationError (PO ∉ (0, 100), ts ≤ 0, extra poles not real and negative, wrong
    count), ShapeError (C shape), DesignError (uncontrollable, unstable, zero DC gain from r to y).
    """
    import control

    a, b = _ab(A, B)
    n = a.shape[0]
    c = np.atleast_2d(real_array(C, "C"))
    if c.shape != (1, n):
        raise ShapeError(f"C must be one row of n = {n} entries (the controlled output); got {c.shape}")
    if b.shape[1] != 1:
        raise DesignError(f"the thesis ch. 10 design is single-input; B has {b.shape[1]} columns")
    zeta = specs.zeta_from_overshoot(overshoot_pct)
    ts = positive("settling time ts", settling_time, "s")
    wn = specs.omega_n_from_settling_time(ts, zeta, convention=convention)
    p12 = specs.dominant_poles(zeta, wn)
    extra = np.atleast_1d(np.asarray(extra_poles, dtype=complex))
    if extra.size != n - 2 or np.any(extra.imag != 0) or np.any(extra.real >= 0):
        raise SpecificationError(
            f"extra_poles = {np.asarray(extra_poles).tolist()} must be n − 2 = {n - 2} real negative "
            "numbers (thesis eq. 10.10: p3 = −20, p4 = −40)"
        )
    sigma = zeta * wn
    if np.any(extra.real > -sigma):
        raise SpecificationError(
            f"extra_poles {extra.real.tolist()} must lie left of the dominant pair (Re < −ζωn = "
            f"{-sigma:.6g}) so as not to dominate (thesis ch. 10)"
        )
    desired = np.concatenate([np.array(p12), extra])
    placed = place_poles(A=a, B=b, poles=desired, method=method)
    K = placed.gain("K")
    Acl = a - b @ K
    with numerical(f"the reference gain N of the loop with the poles {desired.tolist()}", error=DesignError):
        # poles far apart (an extra pole at −1e30, fuzz campaign seed 2026) make A − B K singular
        # to working precision
        dc_den = float((c @ np.linalg.solve(Acl, b))[0, 0])
    if dc_den == 0.0:
        raise DesignError("the output has zero DC gain from the input: no reference gain N exists")
    N = -1.0 / dc_den
    sig = (signals or Signals.generic(n, 1)).check(n, 1)
    y_unit = _output_unit(c, sig)
    Ccl = np.vstack([c, np.eye(n), -K])
    Dcl = np.vstack([[[0.0]], np.zeros((n, 1)), [[N]]])
    # the controlled output first; named "<name>_y" when it is also a state or an input (python-control
    # keeps one label per name: `place-spec --output x_c` was a ValueError "wrong number of output labels")
    y_label = output_name if output_name not in (*sig.x_names, *sig.u_names) else f"{output_name}_y"
    cl = control.ss(Acl, b * N, Ccl, Dcl, inputs=["r"], outputs=[y_label, *sig.x_names, *sig.u_names],
                    states=list(sig.x_names))
    from ..analysis.metrics import lti_step_metrics

    resp = lti_step_metrics(cl, output=0, settling_band=0.02)
    po = number("overshoot_pct", overshoot_pct, "%")
    rows = [
        SpecCheck("percent overshoot PO", "<=", po, resp.overshoot_pct, "%", rtol=1e-3),
        SpecCheck("settling time ts (2 %)", "<=", ts, resp.settling_time, "s", rtol=1e-3),
        SpecCheck("steady-state error (unit step)", "<=", 0.0,
                  None if resp.steady_state_error is None else abs(resp.steady_state_error),
                  str(y_unit), atol=1e-9),
    ]
    if undershoot_max_pct is not None:
        pu = number("undershoot_max_pct", undershoot_max_pct, "%")
        if not 0.0 <= pu < 100.0:
            raise SpecificationError(f"undershoot_max_pct = {undershoot_max_pct!r} must be in [0, 100)")
        rows.append(SpecCheck("percent undershoot PU", "<=", pu, resp.undershoot_pct, "%",
                              rtol=1e-3, note="thesis eq. 8.4"))
    rep = controllability(a, b)
    co_cols = tuple(ONE / (u * SECOND ** (k + 1)) for k in range(n) for u in sig.u)
    k_q = Quantity.matrix(K, sig.u, inverse(sig.x), "eig(A − BK) = {p1…p4}", rule="[u_i]/[x_j]")
    n_q = Quantity(N, str(sig.u[0] / y_unit), "N = −1/(C(A − BK)⁻¹B), unit DC gain r → y")
    inter = [
        ("controllability_rank", Quantity(rep.rank, "–", "thesis eq. 10.1")),
        ("controllability_matrix", Quantity.matrix(rep.matrix, sig.x, co_cols, "thesis eq. 10.2",
                                                   rule="[x_i]/([u]·s^(k+1)) in block A^k B")),
        ("controllability_det", Quantity(float(np.linalg.det(rep.matrix)), _det_unit(sig),
                                         "thesis ch. 10 (printed −14877)")),
        ("zeta", Quantity(zeta, "–", "thesis eq. 10.6")),
        ("omega_n", Quantity(wn, "rad/s", f"thesis eq. 10.8 (settling convention '{convention}')")),
        ("beta", Quantity(float(np.sqrt(1 - zeta**2)), "–", "thesis eq. 10.4")),
        ("phi", Quantity(float(np.degrees(np.arccos(zeta))), "deg", "thesis eq. 10.5")),
        ("p1_p2", Quantity(np.array(p12), "1/s", "thesis eq. 10.3, 10.9")),
        ("p3_p4", Quantity(extra, "1/s", "thesis eq. 10.10")),
        ("K", k_q),
        ("N", n_q),
        ("achieved_poles", Quantity(placed.value("achieved_poles"), "1/s", "eig(A − BK)")),
        ("pole_error", Quantity(placed.value("pole_error"), "1/s", "max |achieved − desired|")),
    ]
    return Design(
        method="place-spec",
        function="pendulab.design.pole_placement_from_specs",
        source="thesis 000, ch. 10",
        gains={"K": k_q, "N": Quantity(np.array([[N]]), n_q.unit, n_q.equation)},
        intermediate=dict(inter),
        law="u = −K x + N r  (thesis ch. 10; N = K₁ for the SPG: u = −K(x − [r 0 0 0]ᵀ))",
        closed_loop=cl,
        checks=tuple(rows),
        response=resp,
        runs=LawSpec("StateFeedback", {"K": K.tolist(), "N": [[N]]}),
    )


def _output_unit(c: np.ndarray, sig: Signals) -> Unit:
    """The unit of y = C x: that of the first state C weighs (C's entries carry the ratio)."""
    j = int(np.flatnonzero(np.abs(c[0]) > 0)[0]) if np.any(c[0]) else 0
    return sig.x[j]


def _det_unit(sig: Signals) -> str:
    """det Co (Co = [B AB … A^(n−1)B], one input): Π[x_i] / ([u]ⁿ s^(1+2+…+n))."""
    n = len(sig.x)
    u = ONE
    for x in sig.x:
        u = u * x
    return str(u / (sig.u[0] ** n * SECOND ** (n * (n + 1) // 2)))
