"""Matplotlib helper: one axis per state, one for the inputs (commanded dashed, applied solid)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pendulab.errors import UnknownNameError, did_you_mean


def plot_trajectory(traj: Any, states: Sequence[str] | None = None, *, ax: Any = None) -> Any:
    """Plot ``traj`` (a :class:`~pendulab.sim.trajectory.Trajectory`); returns the Figure.

    states : names to show (default all).  Events are drawn as vertical lines.
    """
    import matplotlib.pyplot as plt

    names = list(traj.state_names if states is None else states)
    for n in names:
        if n not in traj.state_names:
            raise UnknownNameError(f"{n!r} is not a state{did_you_mean(n, traj.state_names)}")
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
            a.legend(loc="best", fontsize="small")
        unit = traj.state_units[i] if i < len(traj.state_units) else ""
        a.set_ylabel(f"{n} [{unit}]" if unit else n)
    a = axes[len(names)]
    for j, n in enumerate(traj.input_names):
        a.plot(traj.t, traj.u_cmd[:, j], "--", lw=0.8, label=f"{n} commanded")
        a.plot(traj.t, traj.u[:, j], label=f"{n} applied")
    a.legend(loc="best", fontsize="small")
    a.set_xlabel("t [s]")
    for ev in traj.events:
        for b in axes[:n_ax]:
            b.axvline(ev.t, color="r", lw=0.8, alpha=0.6)
    fig.tight_layout()
    return fig
