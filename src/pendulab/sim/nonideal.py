"""Non-idealities of real rigs, each optional and off by default.

The IP02 thesis (000) lists after every experiment why hardware and simulation differ: amplifier
saturation, Coulomb friction, backlash, noise from differentiating the encoder signal, the delay of the
low-pass filter on that derivative, and the motor dead band.  Each is modelled here as a small frozen
object; :class:`NonIdealities` collects them for the engine.

Actuator side (act at every Runge–Kutta stage, also for continuous laws):

* :class:`Saturation` — |u| ≤ limit (VoltPAQ ±10 V; Quanser Furuta rig ±0.642 N·m).
* :class:`DeadBand` — u_applied = 0 for |u| ≤ width, else u − width·sign(u) (continuous dead zone).
* :class:`CoulombFriction` — Karnopp stick–slip on a coordinate (D. Karnopp, "Computer simulation of
  stick-slip friction in mechanical dynamic systems", J. Dyn. Sys. Meas. Control 107 (1985) 100–103):
  outside the velocity window |q̇| > v_window the friction force is −F_c sign(q̇); inside it, the
  force that keeps the coordinate at rest is applied if its magnitude is at most F_s (stiction), else
  F_c opposing the applied force.  Because ẋ is affine in the generalized force w_i, that force comes
  from two right-hand-side evaluations: ẋ(w_i + 1) − ẋ(w_i) is the response to a unit force.

Measurement side (act at the controller's sample instants; they need a discrete controller):

* :class:`Camera` — channels (e.g. ball position) refresh only at a frame rate, sample-and-hold.
* :class:`Quantization` — y = q·round(x/q) per channel (the Simulink Quantizer); :func:`encoder_step`
  gives q for an encoder of 4096 counts/rev, on a shaft or through a pinion radius.
* :class:`Noise` — additive Gaussian noise with a standard deviation per channel; seeded.
* :class:`Delay` — the controller sees the measurement of ``samples`` samples ago.
* :class:`VelocityFilter` — the velocity of a coordinate is replaced by the filtered derivative of its
  measured position, H(s) = ω_f² s / (s² + 2 ζ ω_f s + ω_f²), discretized at the sample time by Tustin
  (exact on a ramp: a constant velocity is estimated exactly in steady state) (the
  courseware's "second-order low-pass on s"; the thesis names its delay as a discrepancy).  The defaults
  ω_f = 2π·50 rad/s, ζ = 0.9 are an assumption, not a published value: set them to your rig's.

Order of the measurement chain: camera hold → quantization → noise → delay → velocity filter.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from pendulab.errors import ParameterError


def _pos(value: object, name: str, *, allow_zero: bool = False) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={value!r} is not a number") from None
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        allowed = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name}={value!r} must be finite and {allowed}")
    return v


def encoder_step(counts_per_rev: int = 4096, radius: float | None = None) -> float:
    """Resolution of an encoder: 2π/counts rad, or 2π·radius/counts m through a pinion (m).

    IP02: 4096 counts/rev (quadrature); the cart encoder's pinion radius r_pp = 0.01482 m gives
    2.27e-5 m per count.
    """
    if not isinstance(counts_per_rev, int) or counts_per_rev <= 0:
        raise ParameterError(f"counts_per_rev={counts_per_rev!r} must be a positive integer")
    q = 2.0 * math.pi / counts_per_rev
    return q if radius is None else q * _pos(radius, "radius")


@dataclass(frozen=True)
class Saturation:
    """Actuator saturation |u| ≤ limit (input units; scalar or one per input)."""

    limit: float | tuple[float, ...]

    def __post_init__(self) -> None:
        lims = self.limit if isinstance(self.limit, tuple) else (self.limit,)
        for i, v in enumerate(lims):
            _pos(v, f"saturation limit[{i}]" if len(lims) > 1 else "saturation limit")


@dataclass(frozen=True)
class DeadBand:
    """Motor dead band of half-width ``width`` (input units): no output for |u| ≤ width."""

    width: float | tuple[float, ...]

    def __post_init__(self) -> None:
        ws = self.width if isinstance(self.width, tuple) else (self.width,)
        for v in ws:
            _pos(v, "dead band width")


@dataclass(frozen=True)
class CoulombFriction:
    """Karnopp friction on ``coordinate``: Coulomb level F_c, stiction F_s ≥ F_c (N or N·m),
    velocity window (m/s or rad/s) inside which the coordinate counts as at rest.

    The window must be wider than the velocity change that F_c makes in one step (F_c·dt/M),
    or a decelerating coordinate steps over it and chatters instead of sticking. ``v_window =
    None`` (the default) lets the engine choose twice that change at the initial state; an
    explicit window that is too narrow is an error.
    """

    coordinate: str | int
    coulomb: float
    stiction: float | None = None
    v_window: float | None = None

    def __post_init__(self) -> None:
        fc = _pos(self.coulomb, "coulomb", allow_zero=True)
        fs = fc if self.stiction is None else _pos(self.stiction, "stiction", allow_zero=True)
        if fs < fc:
            raise ParameterError(f"stiction={self.stiction!r} must be >= coulomb={self.coulomb!r}")
        if self.v_window is not None:
            _pos(self.v_window, "v_window")

    @property
    def breakaway(self) -> float:
        return float(self.coulomb if self.stiction is None else self.stiction)


@dataclass(frozen=True)
class Quantization:
    """Quantization step per state (name or index → step in the state's unit)."""

    steps: Mapping[str | int, float]

    def __post_init__(self) -> None:
        for k, v in self.steps.items():
            _pos(v, f"quantization step of {k!r}")


@dataclass(frozen=True)
class Noise:
    """Gaussian measurement noise: standard deviation per state (name or index → σ)."""

    std: Mapping[str | int, float]

    def __post_init__(self) -> None:
        for k, v in self.std.items():
            _pos(v, f"noise std of {k!r}", allow_zero=True)


@dataclass(frozen=True)
class Delay:
    """Measurement delay of ``samples`` controller samples (a delay d s at sample time T is d/T)."""

    samples: int

    def __post_init__(self) -> None:
        if not isinstance(self.samples, int) or isinstance(self.samples, bool) or self.samples < 0:
            raise ParameterError(f"delay samples={self.samples!r} must be an integer >= 0")


@dataclass(frozen=True)
class VelocityFilter:
    """Velocity of each listed coordinate from the filtered derivative of its measured position."""

    coordinates: Sequence[str | int]
    cutoff: float = 2.0 * math.pi * 50.0
    damping: float = 0.9

    def __post_init__(self) -> None:
        _pos(self.cutoff, "cutoff (rad/s)")
        _pos(self.damping, "damping")
        if len(self.coordinates) == 0:
            raise ParameterError("VelocityFilter needs at least one coordinate")


@dataclass(frozen=True)
class Camera:
    """States (e.g. the ball position) measured by a camera at ``fps`` frames/s, held in between."""

    states: Sequence[str | int]
    fps: float = 30.0

    def __post_init__(self) -> None:
        _pos(self.fps, "camera fps")
        if len(self.states) == 0:
            raise ParameterError("Camera needs at least one state")


@dataclass(frozen=True)
class NonIdealities:
    """The set of non-idealities of a run; every field is off (None / empty) by default."""

    saturation: Saturation | None = None
    dead_band: DeadBand | None = None
    friction: tuple[CoulombFriction, ...] = field(default_factory=tuple)
    quantization: Quantization | None = None
    noise: Noise | None = None
    delay: Delay | None = None
    velocity_filter: VelocityFilter | None = None
    camera: Camera | None = None

    @property
    def measures(self) -> bool:
        """True when any measurement-side non-ideality is on."""
        return any(
            v is not None
            for v in (self.quantization, self.noise, self.delay, self.velocity_filter, self.camera)
        )
