"""Common machinery of the controller laws that run in a loop.

Every law in :mod:`pendulab.control` reduces to one linear state-space controller acting on the
stacked vector ``v = [r; x_m]`` of its reference channels ``r`` (``n_r``) and the *measured* plant
state ``x_m`` (``n_x``)::

    continuous:  xc' = A xc + B v,          u = sat(C xc + D v)
    discrete:    xc[k+1] = A xc[k] + B v[k], u[k] = sat(C xc[k] + D v[k]),  held (ZOH) for T

with float64 arrays only, so that the simulation engine (:mod:`pendulab.sim.engine`) evaluates it in
compiled code.  ``sat`` is the law's own output limit (``u_min``/``u_max``, e.g. a PID with
anti-windup); it is part of the law, not the actuator's saturation (that is a non-ideality of the
plant, :mod:`pendulab.sim.nonideal`).  Anti-windup is conditional integration (clamping): while an
output is saturated, an integrator state whose update would drive that output further into the limit
is frozen (Åström & Hägglund, *Advanced PID Control*, ISA 2006, sec. 3.5).

Discretization of a continuous law at sample time ``T`` is :func:`discretize` — the one discretizer
of pendulab, also behind :func:`pendulab.design.c2d`: ``"zoh"`` (exact for a held input),
``"tustin"`` (bilinear) or ``"euler"`` (forward difference; the slides 003 map an integrator 1/s to
T/(z − 1) this way), computed as ``scipy.signal.cont2discrete`` (and so ``control.c2d``) does.

Laws are mutable on purpose: the live lab changes gains and set-points between samples.  Each change
is validated and increments :attr:`ControlLaw.revision`; the engine re-realizes the law when the
revision changes and keeps the controller state when its dimension is unchanged.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pendulab.errors import (
    SQUARE_SAFE,
    ParameterError,
    ShapeError,
    SimulationError,
    SolverError,
    UnknownNameError,
    did_you_mean,
    numerical,
    short_value,
)

METHODS = ("zoh", "tustin", "euler")

Array = NDArray[np.float64]


class PlantSignature(NamedTuple):
    """What a law needs to know about the plant it is bound to.

    ``state_names`` (length ``n_x``), ``n_u``, and for each generalized coordinate the index of its
    position and velocity in the state (``None`` when it is not a state), as a plant declares them.
    """

    state_names: tuple[str, ...]
    n_u: int
    coordinates: tuple[str, ...] = ()
    q_index: tuple[int | None, ...] = ()
    qd_index: tuple[int | None, ...] = ()
    name: str = "the plant"

    @property
    def n_x(self) -> int:
        return len(self.state_names)

    @classmethod
    def of(cls, plant: object) -> PlantSignature:
        """Signature of a plant object that follows the pendulab plant contract."""
        return cls(
            state_names=tuple(plant.state_names),  # type: ignore[attr-defined]
            n_u=int(plant.n_u),  # type: ignore[attr-defined]
            coordinates=tuple(getattr(plant, "coordinates", ())),
            q_index=tuple(getattr(plant, "q_index", ())),
            qd_index=tuple(getattr(plant, "qd_index", ())),
            name=str(getattr(plant, "name", "the plant")),
        )

    # -- name → index: the one lookup of states and coordinates (engine, laws, lab, scenarios) ------
    def _index(self, names: tuple[str, ...], which: object, what: str, kind: str) -> int:
        if isinstance(which, str):
            if which not in names:
                raise UnknownNameError(
                    f"{what}: {which!r} is not a {kind} of {self.name}{did_you_mean(which, names)}"
                )
            return names.index(which)
        if isinstance(which, (int, np.integer)) and not isinstance(which, bool):
            if not 0 <= int(which) < len(names):
                raise ShapeError(f"{what}: {kind} index {which} is outside 0..{len(names) - 1} ({names})")
            return int(which)
        raise UnknownNameError(f"{what}: {kind} {which!r} must be a name or an index of {names}")

    def state_index(self, which: int | str, what: str = "state") -> int:
        """Index of a state given by name or index (UnknownNameError / ShapeError naming ``what``)."""
        return self._index(self.state_names, which, what, "state")

    def coordinate_index(self, which: int | str, what: str = "coordinate") -> int:
        """Index of a generalized coordinate given by name or index."""
        return self._index(self.coordinates, which, what, "coordinate")

    def velocity_index(self, coordinate: int | str, what: str = "velocity") -> int:
        """Index in the state of a coordinate's velocity (ShapeError when it is not a state)."""
        q = self.coordinate_index(coordinate, what)
        v = self.qd_index[q] if q < len(self.qd_index) else None
        if v is None:
            raise ShapeError(f"{what}: coordinate {coordinate!r} has no velocity state")
        return int(v)

    def position_index(self, coordinate: int | str, what: str = "position") -> int | None:
        """Index in the state of a coordinate's position (None for an ignorable coordinate)."""
        q = self.coordinate_index(coordinate, what)
        p = self.q_index[q] if q < len(self.q_index) else None
        return None if p is None else int(p)


class Realization(NamedTuple):
    """A law as float64 arrays for the compiled engine (see the module docstring).

    ``A`` (n_c, n_c), ``B`` (n_c, n_r + n_x), ``C`` (n_u, n_c), ``D`` (n_u, n_r + n_x);
    ``u_min`` and ``u_max`` (n_u,) with ±inf where unlimited; ``aw`` (n_c,) is 1.0 for the
    states under anti-windup.
    ``sample_time`` is 0.0 for a continuous law; then the matrices are the continuous ones.
    ``E`` (n_c, n_u), optional, feeds the law's own output (after its limits) back into its state:
    xc' = A xc + B v + E u (an observer that knows the saturated command,
    :mod:`pendulab.control.observer`); None for every law without it.
    ``hybrid`` (a :class:`pendulab.control.swingup.Hybrid`), optional: the swing-up law that runs
    instead of this realization outside the switching region; None for every other law.
    """

    A: Array
    B: Array
    C: Array
    D: Array
    u_min: Array
    u_max: Array
    aw: Array
    n_r: int
    sample_time: float
    method: str
    E: Array | None = None
    hybrid: Any = None

    @property
    def n_c(self) -> int:
        return int(self.A.shape[0])

    @property
    def discrete(self) -> bool:
        return self.sample_time > 0.0


def check_method(method: str) -> str:
    if not isinstance(method, str) or method not in METHODS:
        raise UnknownNameError(
            f"discretization method {method!r} is unknown{did_you_mean(str(method), METHODS)}"
        )
    return method


def check_sample_time(sample_time: float | None) -> float | None:
    if sample_time is None:
        return None
    try:
        T = float(sample_time)
    except (TypeError, ValueError):
        raise SimulationError(
            f"sample_time={sample_time!r} is not a number; give seconds > 0 or None"
        ) from None
    if not math.isfinite(T) or T <= 0.0:
        raise SimulationError(
            f"sample_time={sample_time!r} s must be finite and > 0 (None = continuous)"
        )
    return T


#: the largest magnitude of a number a law multiplies by a signal (gains, N, E, PID gains): times a
#: state of magnitude ≤ 1e150 (the engine's bound on x0) the product stays finite (issue 17)
GAIN_BOUND = SQUARE_SAFE
_WHY_GAIN = "the law multiplies it by the state: the product must stay finite in double precision"


def as_scalar(value: object, name: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite float of magnitude ≤ :data:`GAIN_BOUND`, or a :class:`ParameterError` naming
    ``name`` and ``value`` (a bool is not a number; an integer too large for a float is refused)."""
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name}={value!r} must be a number, not a bool")
    try:
        v = float(value)  # type: ignore[arg-type]
    except OverflowError:  # an integer beyond the float range
        raise ParameterError(
            f"{name} = {short_value(value)} is too large for a float: |{name}| must be ≤ {GAIN_BOUND:g} "
            f"({_WHY_GAIN})"
        ) from None
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={value!r} is not a number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name}={value!r} must be finite")
    if abs(v) > GAIN_BOUND:
        raise ParameterError(
            f"{name}={value!r} is too large: |{name}| must be ≤ {GAIN_BOUND:g} ({_WHY_GAIN})"
        )
    if positive and v <= 0.0:
        raise ParameterError(f"{name}={value!r} must be > 0")
    if nonneg and v < 0.0:
        raise ParameterError(f"{name}={value!r} must be >= 0")
    return v


def as_matrix(value: ArrayLike, name: str, *, ndim: int = 2) -> Array:
    """A finite float64 matrix, entries of magnitude ≤ :data:`GAIN_BOUND`; a 1-D input becomes one
    row.  Raises ShapeError (not a rectangular array of real numbers) / ParameterError."""
    try:
        a = np.array(value, dtype=np.float64)
    except OverflowError:  # an integer beyond the float range
        raise ParameterError(
            f"{name} = {short_value(value)} has an entry too large for a float: every entry must be ≤ "
            f"{GAIN_BOUND:g} in magnitude ({_WHY_GAIN})"
        ) from None
    except (TypeError, ValueError):
        raise ShapeError(f"{name}={short_value(value)} is not a numeric array") from None
    if ndim == 2:
        if a.ndim == 0:
            a = a.reshape(1, 1)
        elif a.ndim == 1:
            a = a.reshape(1, -1)
        if a.ndim != 2 or a.size == 0:
            raise ShapeError(
                f"{name} must be a non-empty matrix (n_u × n); got shape {np.shape(value)}"
            )
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} has non-finite entries: {a.tolist()}")
    if a.size and float(np.max(np.abs(a))) > GAIN_BOUND:
        i = np.unravel_index(int(np.argmax(np.abs(a))), a.shape)
        raise ParameterError(
            f"{name}{list(map(int, i))} = {float(a[i])!r} is too large: every entry of {name} must be ≤ "
            f"{GAIN_BOUND:g} in magnitude ({_WHY_GAIN})"
        )
    return np.ascontiguousarray(a)


def measure_row(
    sig: PlantSignature, measure: int | str | ArrayLike, what: str = "measure"
) -> Array:
    """Row c (1, n_x) such that the measured output is y = c x_m."""
    if isinstance(measure, (str, int, np.integer)) and not isinstance(measure, bool):
        row = np.zeros((1, sig.n_x))
        which = measure if isinstance(measure, str) else int(measure)
        row[0, sig.state_index(which, what)] = 1.0
        return row
    row = as_matrix(measure, what)
    if row.shape != (1, sig.n_x):
        raise ShapeError(
            f"{what} row must have shape (1, {sig.n_x}) (states {sig.state_names}); got {row.shape}"
        )
    return row


def limits(u_min: ArrayLike | None, u_max: ArrayLike | None, n_u: int) -> tuple[Array, Array]:
    """Output limits as (n_u,) arrays with ±inf where absent; lower < upper is required."""
    lo = np.full(n_u, -np.inf)
    hi = np.full(n_u, np.inf)
    for arr, val, name in ((lo, u_min, "u_min"), (hi, u_max, "u_max")):
        if val is None:
            continue
        v = (
            np.broadcast_to(np.asarray(val, dtype=np.float64), (n_u,))
            if np.ndim(val) <= 1
            else None
        )
        if v is None or (np.ndim(val) == 1 and np.size(val) not in (1, n_u)):
            raise ShapeError(f"{name}={val!r} must be a scalar or have length n_u={n_u}")
        if np.any(np.isnan(v)):
            raise ParameterError(f"{name}={val!r} must not be NaN")
        arr[:] = v
    if np.any(lo >= hi):
        raise ParameterError(f"u_min={u_min!r} must be < u_max={u_max!r}")
    return lo, hi


def discretize(
    A: Array, B: Array, C: Array, D: Array, T: float, method: str
) -> tuple[Array, Array, Array, Array]:
    """Discretize ẋ = A x + B u, y = C x + D u at sample time T (s) — the one discretizer of pendulab.

    * ``"zoh"``: A_d = e^{AT}, B_d = ∫₀^T e^{Aτ} dτ B, from one matrix exponential of
      [[A, B], [0, 0]]·T (Van Loan 1978); C, D unchanged. Exact for a held input.
    * ``"tustin"`` (bilinear, s = (2/T)(z − 1)/(z + 1)) and ``"euler"`` (forward difference,
      s = (z − 1)/T) are the generalized bilinear transform with α = ½ and α = 0: with
      F = I − αTA, A_d = F⁻¹(I + (1 − α)TA), B_d = F⁻¹TB, C_d = C F⁻¹, D_d = D + αC B_d.

    The arithmetic is that of ``scipy.signal.cont2discrete`` step for step (a test checks the bits
    agree), so a law discretized here and a system discretized by python-control's ``c2d`` match.
    """
    if A.shape[0] == 0:
        return A.copy(), B.copy(), C.copy(), D.copy()
    import scipy.linalg

    n, m = B.shape
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is checked for below
        if method == "zoh":
            block = np.vstack([np.hstack([A, B]), np.zeros((m, n + m))])
            e = scipy.linalg.expm(T * block)
            out = (e[:n, :n], e[:n, n:], C, D)
        else:
            alpha = 0.5 if method == "tustin" else 0.0
            f = np.eye(n) - alpha * T * A
            ad = scipy.linalg.solve(f, np.eye(n) + (1.0 - alpha) * T * A)
            bd = scipy.linalg.solve(f, T * B)
            cd = scipy.linalg.solve(f.T, C.T).T
            out = (ad, bd, cd, D + alpha * (C @ bd))
    if not all(np.isfinite(m_).all() for m_ in out):
        # e^{λT} of an unstable (or a very fast) pole overflows: the plant at the controller's
        # sample time 2^31 s (the fuzz campaign, seed 2026) — a discrete law cannot exist there
        lam = np.linalg.eigvals(A) if np.isfinite(A).all() else np.array([np.nan])
        grow = float(np.max(np.abs(lam.real))) if np.isfinite(lam).all() and lam.size else float("nan")
        raise SolverError(
            f"discretizing by {method!r} at T = {T:g} s gives non-finite matrices (a pole with "
            f"|Re λ| = {grow:.4g} 1/s grows by e^(|Re λ| T) beyond a float in one sample): "
            "the sample time is far too long for this system"
        )
    return tuple(np.ascontiguousarray(m_, dtype=np.float64) for m_ in out)  # type: ignore[return-value]


class ControlLaw:
    """Base class: sample time, discretization method, output limits and revision counter.

    Subclasses implement :meth:`continuous` returning (A, B, C, D, aw, n_r) for a bound plant.
    """

    def __init__(
        self,
        *,
        sample_time: float | None = None,
        method: str = "zoh",
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
    ) -> None:
        self._sample_time = check_sample_time(sample_time)
        self._method = check_method(method)
        self._u_min = u_min
        self._u_max = u_max
        limits(u_min, u_max, _n_of(u_min, u_max))
        self.revision = 0
        self._native_discrete = False  # True when continuous() already returns discrete matrices

    # -- properties -------------------------------------------------------------------------
    @property
    def sample_time(self) -> float | None:
        """Sample time T in s, or None for a continuous law."""
        return self._sample_time

    @property
    def method(self) -> str:
        return self._method

    @property
    def discrete(self) -> bool:
        return self._sample_time is not None

    def set_limits(self, u_min: ArrayLike | None = None, u_max: ArrayLike | None = None) -> None:
        """Change the law's own output limits (anti-windup acts against them)."""
        limits(u_min, u_max, _n_of(u_min, u_max))
        self._u_min, self._u_max = u_min, u_max
        self.revision += 1

    def _touch(self) -> None:
        self.revision += 1

    # -- realization ------------------------------------------------------------------------
    def continuous(self, sig: PlantSignature) -> tuple[Array, Array, Array, Array, Array, int]:
        raise NotImplementedError  # pragma: no cover - abstract

    def realize(self, plant: PlantSignature | object) -> Realization:
        """The law's arrays for a plant (or :class:`PlantSignature`); discretized when T is set."""
        sig = plant if isinstance(plant, PlantSignature) else PlantSignature.of(plant)
        A, B, C, D, aw, n_r = self.continuous(sig)
        if C.shape[0] != sig.n_u:
            raise ShapeError(
                f"{type(self).__name__} gives {C.shape[0]} inputs; the plant has n_u={sig.n_u}"
            )
        lo, hi = limits(self._u_min, self._u_max, sig.n_u)
        T = self._sample_time
        if T is not None and not self._native_discrete:
            with numerical(f"{self!r}: discretizing the law", error=ParameterError):
                A, B, C, D = discretize(A, B, C, D, T, self._method)
        for mname, M in (("A", A), ("B", B), ("C", C), ("D", D)):
            _check_realization(self, mname, np.asarray(M, dtype=np.float64))
        return Realization(
            A=np.ascontiguousarray(A, dtype=np.float64).reshape(A.shape[0], A.shape[0]),
            B=np.ascontiguousarray(B, dtype=np.float64).reshape(A.shape[0], n_r + sig.n_x),
            C=np.ascontiguousarray(C, dtype=np.float64).reshape(sig.n_u, A.shape[0]),
            D=np.ascontiguousarray(D, dtype=np.float64).reshape(sig.n_u, n_r + sig.n_x),
            u_min=lo,
            u_max=hi,
            aw=np.ascontiguousarray(aw, dtype=np.float64).reshape(A.shape[0]),
            n_r=n_r,
            sample_time=0.0 if T is None else T,
            method=self._method,
        )

    def __repr__(self) -> str:
        T = (
            "continuous"
            if self._sample_time is None
            else f"T={self._sample_time:g} s, {self._method}"
        )
        return f"{type(self).__name__}({T})"


def _check_realization(law: ControlLaw, name: str, M: Array) -> None:
    """Every entry of the law's realization matrix ``name`` finite and ≤ :data:`GAIN_BOUND` (the
    engine multiplies them by the state every step: a gain whose product overflows is refused here,
    before a run records an infinite command)."""
    if M.size == 0:
        return
    bad = ~np.isfinite(M) | (np.abs(M) > GAIN_BOUND)
    if np.any(bad):
        i = tuple(int(v) for v in np.argwhere(bad)[0])
        raise ParameterError(
            f"{law!r}: its realization's matrix {name} has the entry {float(M[i])!r} at {list(i)}; every "
            f"entry must be finite and ≤ {GAIN_BOUND:g} in magnitude ({_WHY_GAIN}) — a smaller gain, or "
            "for a filter a time constant that is not tiny"
        )


def _n_of(u_min: ArrayLike | None, u_max: ArrayLike | None) -> int:
    return max(
        int(np.size(u_min)) if u_min is not None else 1,
        int(np.size(u_max)) if u_max is not None else 1,
    )
