"""What a map colours: one number per run, computed from its recorded samples, for many runs at once.

Every metric is a vectorized function of a block of runs' records — the tracked state ``y`` =
``x[..., j]`` (runs, samples) and the reference ``r`` (samples,), shared by the runs — on the time
grid ``t`` (samples,), with the run's status and the largest |x_i| and |u_j| the engine kept over
every step.  The step they measure starts at ``t0``, the first sample where the reference
differs from its initial value (0 when it never changes), from ``y0 = y(t0)`` towards the final
reference ``r∞ = r(T)``; with ``s = sign(r∞ − y0)`` and ``Δ = |r∞ − y0|``:

``overshoot`` (%)
    100 · max(0, max over t ≥ t0 of s·(y − r∞)) / Δ — the percent overshoot PO of thesis eq. 5.6;
``peak_time`` (s)
    time of that first maximum after t0 (NaN without overshoot: an overdamped response has no peak);
``settling_time`` (s)
    from t0 to the first sample after which |y − r∞| ≤ ``band``·Δ for good (2 % by default; NaN
    when the run ends outside the band, or was stopped);
``peak_effort`` (unit of the input)
    max |u| over the run and the inputs — the amplifier's output, after saturation;
``tripped`` (0/1)
    1 when a limit stopped the run (a watchdog, the end of the track);
``stable`` (0/1)
    1 when the run completed (not tripped, finite) and came to rest: over the last 10 % of the run
    every state stays within 2 % of its largest magnitude of its final value.

Δ = 0 (no step to follow, e.g. a regulation from an initial state) makes overshoot, peak and
settling time NaN; ``stable`` and ``tripped`` still apply (a region of attraction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: metric → (unit, description); "input" is replaced by the plant's input unit
METRICS: dict[str, tuple[str, str]] = {
    "stable": ("", "completed and at rest at the end (1) or not (0)"),
    "overshoot": ("%", "percent overshoot of the tracked state"),
    "peak_time": ("s", "time of the first peak after the step"),
    "settling_time": ("s", "time to stay within the settling band"),
    "peak_effort": ("input", "largest |u| applied"),
    "tripped": ("", "a limit stopped the run (1) or not (0)"),
}
#: metrics that need every recorded sample of a run; ``stable`` needs only the last TAIL of it, and
#: ``peak_effort`` none (the engine keeps each run's largest |u| applied)
NEEDS_RECORD = frozenset({"overshoot", "peak_time", "settling_time"})
#: the part of a run, at its end, in which a stable run must be at rest
TAIL = 0.1


@dataclass(frozen=True)
class Step:
    """The step a run follows: from sample ``k0`` (time ``t0``) towards ``r_final``."""

    k0: int
    t0: float
    r_final: float

    @classmethod
    def of(cls, t: np.ndarray, r: np.ndarray) -> Step:
        changed = np.flatnonzero(r != r[0])
        k0 = int(changed[0]) if changed.size else 0
        return cls(k0, float(t[k0]), float(r[-1]))


def step_response(t: np.ndarray, y: np.ndarray, step: Step, *, band: float = 0.02) -> dict[str, np.ndarray]:
    """overshoot, peak_time and settling_time of each run's ``y`` (runs, samples); NaN samples (a
    stopped run's missing rows) count as outside the band."""
    n = y.shape[0]
    seg = y[:, step.k0:]
    ts = t[step.k0:] - step.t0
    y0 = seg[:, 0]
    delta = step.r_final - y0
    size = np.abs(delta)
    ok = size > 1e-12 * max(1.0, abs(step.r_final))
    s = np.sign(delta)
    with np.errstate(invalid="ignore", divide="ignore"):
        excess = s[:, None] * (seg - step.r_final)  # > 0 beyond the final value
        safe = np.where(np.isnan(excess), -np.inf, excess)
        k_peak = np.argmax(safe, axis=1)
        peak = safe[np.arange(n), k_peak]
        po = np.where(ok, 100.0 * np.maximum(peak, 0.0) / size, np.nan)
        # a peak: above the final value by more than rounding, and before the last sample (a response
        # still rising at the end has not peaked)
        peaked = ok & (peak > 1e-9 * size) & (k_peak < seg.shape[1] - 1)
        tp = np.where(peaked, ts[k_peak], np.nan)
        outside = ~(np.abs(seg - step.r_final) <= band * size[:, None])  # NaN: outside
        last_out = seg.shape[1] - 1 - np.argmax(outside[:, ::-1], axis=1)
        any_out = outside.any(axis=1)
        settled = ~outside[:, -1]
        k_in = np.where(any_out, last_out + 1, 0)
        t_settle = ts[np.minimum(k_in, ts.size - 1)]
        tset = np.where(ok & settled, t_settle, np.nan)
    return {"overshoot": po, "peak_time": tp, "settling_time": tset}


def at_rest(tail: np.ndarray, peak: np.ndarray, *, rel: float = 0.02) -> np.ndarray:
    """Whether each run is at rest over ``tail`` (runs, samples, n_x: the last samples of the run,
    ending with its final state): every state within ``rel`` of its largest magnitude over the
    whole run (``peak``: runs, n_x — the engine tracks it at every step) of its final value."""
    end = tail[:, -1:, :]
    with np.errstate(invalid="ignore"):
        ok = np.abs(tail - end) <= rel * peak[:, None, :] + 1e-12
    return np.all(ok, axis=(1, 2)) & np.all(np.isfinite(tail), axis=(1, 2))


def evaluate(names: tuple[str, ...], *, t: np.ndarray, y: np.ndarray | None, step: Step | None,
             status: np.ndarray, peak: np.ndarray, upeak: np.ndarray, tail: np.ndarray | None,
             band: float = 0.02) -> dict[str, np.ndarray]:
    """The requested metrics of a block of runs (``status``: "running", "stopped", "non-finite";
    ``peak``, ``upeak``: max |x_i|, max |u_j| applied over each run (runs, n_x), (runs, n_u);
    ``tail``: the samples of the last :data:`TAIL` of each run)."""
    out: dict[str, np.ndarray] = {}
    completed = status == "running"
    if "tripped" in names:
        out["tripped"] = (status == "stopped").astype(np.float64)
    if "stable" in names:
        assert tail is not None
        out["stable"] = (completed & at_rest(tail, peak)).astype(np.float64)
    if {"overshoot", "peak_time", "settling_time"} & set(names):
        assert y is not None and step is not None
        resp = step_response(t, y, step, band=band)
        resp["settling_time"] = np.where(completed, resp["settling_time"], np.nan)
        out.update({k: v for k, v in resp.items() if k in names})
    if "peak_effort" in names:
        out["peak_effort"] = np.max(upeak, axis=1, initial=0.0)
    return {k: out[k] for k in names}
