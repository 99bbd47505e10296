"""``simulate``: one run to ``t_final`` with the engine or, for validation, the reference integrator.

It sits above both paths — :mod:`pendulab.sim.engine` (the compiled RK4 loop) and
:mod:`pendulab.sim.reference` (DOP853, which sets its runs up with the engine's
:class:`~pendulab.sim.engine.Simulator`) — so that neither imports the other's caller.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pendulab.control.base import ControlLaw
from pendulab.errors import Cancelled, SimulationError, UnknownNameError, did_you_mean
from pendulab.sim.engine import Simulator, steps_for
from pendulab.sim.trajectory import Trajectory

METHODS = ("rk4", "reference")


def simulate(
    plant: Any,
    controller: ControlLaw | None = None,
    *,
    t_final: float,
    method: str = "rk4",
    rtol: float = 1e-12,
    atol: float = 1e-12,
    stream_to: str | Path | None = None,
    **kwargs: Any,
) -> Trajectory:
    """Run ``plant`` under ``controller`` to ``t_final`` (s) and return the :class:`Trajectory`.

    ``method`` "rk4" (the engine) or "reference" (DOP853 at rtol/atol, for validation); the other
    keyword arguments are those of :class:`~pendulab.sim.engine.Simulator`.  The run's cost and
    record size are checked before it starts; ``cancel`` (a ``threading.Event``) set from another
    thread stops it within ~0.1 s and raises :class:`~pendulab.errors.Cancelled`; Ctrl-C raises
    KeyboardInterrupt as quickly.

    ``stream_to`` (a .csv or .parquet path) streams the rows to that file while the run goes on
    (:mod:`pendulab.sim.stream`): memory stays bounded by one chunk whatever the duration, and
    the Trajectory returned holds the final instant only (``metadata["stream"]`` says where the
    rows are).  With ``record_stride=k`` every k-th step is written.
    """
    if method not in METHODS:
        raise UnknownNameError(f"method {method!r}{did_you_mean(str(method), METHODS)}")
    if method == "reference":
        from pendulab.sim.reference import simulate_reference

        if stream_to is not None:
            raise SimulationError(
                "stream_to: the reference method keeps its samples in memory; use method='rk4'"
            )
        return simulate_reference(plant, controller, t_final=t_final, rtol=rtol, atol=atol, **kwargs)
    sim = Simulator(plant, controller, **kwargs)
    n = steps_for(t_final, sim.dt)
    if stream_to is not None:
        from pendulab.sim.stream import stream_run

        sim.check_cost(n)
        return stream_run(sim, n, stream_to)
    sim.advance(n)
    if sim.cancelled:
        raise Cancelled(f"simulate cancelled at t = {sim.t:.6g} s of {n * sim.dt:.6g} s")
    return sim.trajectory(take=True)
