"""Matplotlib helper: one axis per state, one for the inputs (commanded dashed, applied solid).

What the browser lab's charts show, the figure shows too: a reference drawn over the state it
sets (``references``), state limits with the forbidden side shaded (``limits``), the actuator limit
with the saturation band shaded (``input_limit``), events as vertical lines, units on every axis.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from pendulab.errors import SQUARE_SAFE, UnknownNameError, did_you_mean

LIMIT_COLOR, SATURATION_COLOR = "#c0392b", "#e67e22"


#: a limit further beyond the data than this many times the data's scale (its span, or its size
#: when flat) is named on the axis, not drawn: the curve would be a flat line at the bottom of an
#: axis stretched to the limit (and a limit of 1e308 overflows the axis' range)
OFF_SCALE = 100.0


def _in_view(data: Any) -> Any:
    """The finite values of ``data`` within ±1e150 (:data:`~pendulab.errors.SQUARE_SAFE`): what
    an axis can show (matplotlib's ticks overflow on a range near ±1e308)."""
    import numpy as np

    vals = np.asarray(data, dtype=float).ravel()
    return vals[np.isfinite(vals) & (np.abs(vals) <= SQUARE_SAFE)]


def _keep_in_view(a: Any, data: Any) -> None:
    """When ``data`` has values beyond ±1e150 (a run that diverged), the axis shows the rest and
    says so ("values beyond ±1e+150 off scale") instead of failing to draw."""
    import numpy as np

    vals = np.asarray(data, dtype=float).ravel()
    vals = vals[np.isfinite(vals)]
    if not vals.size or np.max(np.abs(vals)) <= SQUARE_SAFE:
        return
    shown = _in_view(vals)
    y0, y1 = (float(shown.min()), float(shown.max())) if shown.size else (-1.0, 1.0)
    pad = 0.16 * max(y1 / 2 - y0 / 2, 1e-12)
    lo, hi = a.get_ylim()
    lo = y0 - pad if not -SQUARE_SAFE <= lo else lo
    hi = y1 + pad if not hi <= SQUARE_SAFE else hi
    a.set_ylim(lo, hi)
    a.text(
        0.01, 0.03, f"values beyond ±{SQUARE_SAFE:g} off scale",
        transform=a.transAxes, ha="left", va="bottom", fontsize="small", color=LIMIT_COLOR,
    )


def _shade(a: Any, data: Any, lo: float | None, hi: float | None, color: str, label: str) -> None:
    """Shade y < lo and y > hi on axis ``a``; the y range covers ``data`` and the limits near it.

    A limit more than :data:`OFF_SCALE` times the data's scale beyond the data is named in a
    note on the axis ("limit 1e+308 off scale") instead of stretching the axis to it.
    """

    vals = _in_view(data)
    d0, d1 = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 0.0)
    # half the data's scale: its span, or its size when it is flat (halves keep the sums finite);
    # data that are all zero take the nearest limit's size
    edges = [e for e in (lo, hi) if e is not None and math.isfinite(e)]
    scale = max(d1 / 2 - d0 / 2, abs(d0) / 2, abs(d1) / 2) or min((abs(e) / 2 for e in edges), default=0.0)
    near: list[float] = []
    far: list[float] = []
    for e in edges:
        off = max(d0 / 2 - e / 2, e / 2 - d1 / 2)  # half the distance beyond the data (<= 0: inside)
        # beyond SQUARE_SAFE, an axis' transform overflows whatever the data
        (far if off > OFF_SCALE * scale or abs(e) > SQUARE_SAFE else near).append(e)
    y0, y1 = min([*near, d0]), max([*near, d1])
    pad = 0.16 * max(y1 / 2 - y0 / 2, 1e-12)  # 8 % of the span
    y0, y1 = y0 - pad, y1 + pad
    a.set_ylim(y0, y1)
    first = True
    for edge, end in ((hi, y1), (lo, y0)):
        if edge is None or edge not in near:
            continue
        a.axhspan(
            min(edge, end), max(edge, end), color=color, alpha=0.13, lw=0, label=label if first else None
        )
        a.axhline(edge, color=color, lw=0.8, ls="--", alpha=0.8)
        first = False
    if far:
        a.text(
            0.99, 0.03, f"{label} {', '.join(f'{e:.3g}' for e in far)} off scale",
            transform=a.transAxes, ha="right", va="bottom", fontsize="small", color=color,
        )


def plot_trajectory(
    traj: Any,
    states: Sequence[str] | None = None,
    *,
    ax: Any = None,
    references: Mapping[str, int] | None = None,
    limits: Mapping[str, tuple[float | None, float | None]] | None = None,
    input_limit: float | None = None,
    input_units: Sequence[str] | None = None,
) -> Any:
    """Plot ``traj`` (a :class:`~pendulab.sim.trajectory.Trajectory`); returns the Figure.

    states : names to show (default all).
    references : state name → reference channel drawn over it (dashed), e.g. {"x_c": 0}.
    limits : state name → (lower, upper), None for no bound; beyond is shaded.
    input_limit : |u| ≤ input_limit (the actuator); the saturation band beyond it is shaded.
    input_units : units of the inputs for the axis label.
    """
    import matplotlib.pyplot as plt
    import numpy as np

    names = list(traj.state_names if states is None else states)
    for n in names:
        if n not in traj.state_names:
            raise UnknownNameError(f"{n!r} is not a state{did_you_mean(n, traj.state_names)}")
    refs = dict(references or {})
    lims = dict(limits or {})
    n_ax = len(names) + 1
    if ax is None:
        fig, axes = plt.subplots(n_ax, 1, sharex=True, figsize=(7, 1.6 * n_ax + 0.6))
    else:
        axes = ax
        fig = axes[0].figure
    for a, n in zip(axes, names):
        i = traj.state_names.index(n)
        a.plot(traj.t, traj.x[:, i], label="true")
        if traj.y.shape[1] and (traj.y[:, i] != traj.x[:, i]).any():
            a.plot(traj.t, traj.y[:, i], lw=0.8, alpha=0.7, label="measured")
        shown = [traj.x[:, i]]
        j = refs.get(n)
        if j is not None and j < traj.r.shape[1]:
            a.plot(traj.t, traj.r[:, j], "--", color="#2c3e50", lw=1.0, label="reference")
            shown.append(traj.r[:, j])
        if traj.y.shape[1]:
            shown.append(traj.y[:, i])
        if n in lims:
            lo, hi = lims[n]
            _shade(a, np.concatenate(shown), lo, hi, LIMIT_COLOR, "limit")
        _keep_in_view(a, np.concatenate(shown))
        if len(a.get_legend_handles_labels()[0]) > 1:
            a.legend(loc="best", fontsize="small")
        unit = traj.state_units[i] if i < len(traj.state_units) else ""
        a.set_ylabel(f"{n} [{unit}]" if unit else n)
    a = axes[len(names)]
    for j, n in enumerate(traj.input_names):
        a.plot(traj.t, traj.u_cmd[:, j], "--", lw=0.8, label=f"{n} commanded")
        a.plot(traj.t, traj.u[:, j], label=f"{n} applied")
    u = np.concatenate([traj.u_cmd.ravel(), traj.u.ravel()])
    if input_limit is not None:
        _shade(a, u, -float(input_limit), float(input_limit), SATURATION_COLOR, "saturation")
    _keep_in_view(a, u)
    a.legend(loc="best", fontsize="small")
    units = list(input_units or [])
    label = ", ".join(traj.input_names)
    a.set_ylabel(f"{label} [{units[0]}]" if units and len(set(units)) == 1 else label)
    a.set_xlabel("t [s]")
    for ev in traj.events:
        for b in axes[:n_ax]:
            b.axvline(ev.t, color="r", lw=0.8, alpha=0.6)
    fig.tight_layout()
    return fig


def plot_annotations(built: Any) -> dict[str, Any]:
    """The keyword arguments of :meth:`Trajectory.plot` for a built scenario (``scenario.build``):
    each reference over the state it sets (read from the law: its steady-state gain is 1, see
    :func:`pendulab.control.closed_loop.reference_targets`), the scenario's state limits and the
    actuator limit.  What ``simulate --plot`` and the gallery's thumbnails draw."""
    import numpy as np

    from pendulab.errors import PendulabError

    plant = built.plant
    kw = built.simulator_kwargs
    limits: dict[str, tuple[float | None, float | None]] = {}
    for lim in kw.get("limits") or ():
        limits[lim.state] = (
            lim.lower if math.isfinite(lim.lower) else None,
            lim.upper if math.isfinite(lim.upper) else None,
        )
    sat = getattr(kw.get("nonideal"), "saturation", None)
    level = getattr(sat, "limit", None)
    input_limit = float(level) if isinstance(level, (int, float)) else None
    references: dict[str, int] = {}
    if built.controller is not None:
        from pendulab.control.closed_loop import LinearLoop, reference_targets

        try:
            pref = [plant.state_names.index(o) for o in plant.output_names if o in plant.state_names]
            for j, i in enumerate(reference_targets(LinearLoop.of(plant, built.controller), pref)):
                if i is not None:
                    references[plant.state_names[i]] = j
        except (PendulabError, ValueError, np.linalg.LinAlgError):
            references = {}
    return {
        "references": references,
        "limits": limits,
        "input_limit": input_limit,
        "input_units": list(plant.input_units),
    }
