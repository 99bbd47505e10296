"""The real-time lab session: the engine paced to the wall clock, live actions, supervisor, recording.

A :class:`LabSession` holds a :class:`LabScenario` (plant, controller, reference, disturbances,
non-idealities, x0, dt, T, supervisor) and advances the engine's :class:`~pendulab.sim.Simulator`
in a background thread at a real-time factor between 0.1× and 10×, one chunk per display frame
(default 60 Hz: at 1× and dt = 1 ms a chunk is ~17 steps).  The number of steps in a chunk follows
the wall clock, so the achieved rate stays at the requested one whatever the chunk length; if the
machine cannot keep up for more than ``max_lag`` s of wall time, the session drops the backlog
(counted in :attr:`LabSession.overruns`) instead of racing to catch up.

Live actions (:mod:`pendulab.lab.actions`) are validated in the caller's thread — a bad one raises
:class:`~pendulab.errors.LabError` there and the session runs on — then queued and applied by the
simulation thread between chunks, at the next controller sample instant.  Each applied action is
recorded with its step, and every sample goes to the :class:`~pendulab.lab.store.RunStore` at full
rate as it is produced.  Because the engine gives the same samples however a run is cut into chunks,
and the actions take effect at recorded steps, :func:`~pendulab.lab.actions.replay` reproduces a
live run offline bit for bit at any real-time factor.

Threads and asyncio.  Every public method is thread-safe.  Control methods (``start``, ``pause``,
``submit`` and the action shortcuts) never wait for more than the chunk in progress (about a
millisecond), so they may be called directly from an asyncio event loop; ``submit`` runs the
validation (and a re-design) in the calling thread — from a loop, use
``await loop.run_in_executor(None, session.redesign, ...)`` for a slow design such as an LMI.
Frames go to any number of :class:`Subscription` objects, each with a bounded buffer: a slow
subscriber loses its oldest frames (counted in :attr:`Subscription.dropped`) and never stalls the
simulation.  A subscription is read with ``get()`` from a thread, ``async for frame in sub`` from a
loop, or drives a callback in its own dispatcher thread.

:class:`LabRun` is the unpaced core used by both the session and the offline replay.

The lab drives a :class:`Simulator` through its live-change API: ``take_rows``/``take_events``
after every chunk (memory stays bounded over a long session), ``set_nonideal``, ``set_limits``,
``set_forces``, and ``snapshot``/``restore`` (to stop exactly at the sample where a saturation
count trips).
"""

from __future__ import annotations

import asyncio
import collections
import copy
import dataclasses
import math
import queue
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pendulab.control.base import ControlLaw, PlantSignature, Realization
from pendulab.errors import LabError, PendulabError, did_you_mean
from pendulab.lab import actions as act
from pendulab.lab.store import Layout, RunStore, RunWriter
from pendulab.lab.supervisor import SaturationCounter, Supervisor, check_mode
from pendulab.sim import signals as sg
from pendulab.sim.engine import REC_KEYS, OpenLoop, Simulator, sample_ratio
from pendulab.sim.events import Event
from pendulab.sim.nonideal import NonIdealities
from pendulab.sim.trajectory import Trajectory

#: allowed real-time factors (inclusive)
RATE_RANGE = (0.1, 10.0)
#: allowed frame rates of a session (Hz)
FRAME_RATE_RANGE = (1.0, 240.0)
#: the core advances at most this many steps per engine call (bounds the event buffer)
CHUNK_CAP = 1000


def _check_rate(rate: object) -> float:
    try:
        r = float(rate)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise LabError(f"real-time factor rate={rate!r} is not a number") from None
    lo, hi = RATE_RANGE
    if not (math.isfinite(r) and lo <= r <= hi):
        raise LabError(f"real-time factor rate={rate!r} must be in [{lo:g}, {hi:g}] (1 = real time)")
    return r


def _check_frame_rate(fr: object) -> float:
    try:
        f = float(fr)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise LabError(f"frame_rate={fr!r} is not a number") from None
    lo, hi = FRAME_RATE_RANGE
    if not (math.isfinite(f) and lo <= f <= hi):
        raise LabError(f"frame_rate={fr!r} Hz must be in [{lo:g}, {hi:g}]")
    return f


# -- the scenario ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class LabScenario:
    """What a lab run starts from (immutable; a session deep-copies the controller it runs).

    Parameters
    ----------
    plant : a pendulab plant (:func:`pendulab.plants.get_plant`).
    controller : a :mod:`pendulab.control` law, a design result (its ``.controller()`` is used), or
        None for open loop (the input is the reference).
    reference, disturbances, nonideal, x0, dt, substeps : as for :class:`~pendulab.sim.Simulator`
        (dt in s, default 1 ms).
    t_final : run length T in s (a multiple of dt), or None to run until stopped.
    seed : measurement-noise seed; None draws a fresh one for every run (it is recorded).
    supervisor : a :class:`~pendulab.lab.supervisor.Supervisor`, ``"default"`` for the courseware's
        watchdogs of this plant (:meth:`Supervisor.for_plant`), ``"warn"`` for the same in warn-only
        mode, or None for none.  Its actuator limit becomes the engine's saturation; a different
        saturation in ``nonideal`` is an error.
    """

    plant: Any
    controller: Any = None
    reference: Any = None
    disturbances: tuple[Any, ...] = ()
    nonideal: NonIdealities | None = None
    x0: tuple[float, ...] | None = None
    dt: float = 1e-3
    t_final: float | None = None
    seed: int | None = None
    substeps: int | str = "auto"
    supervisor: Supervisor | str | None = "default"
    name: str = ""

    def __post_init__(self) -> None:
        plant = self.plant
        for attr in ("compiled", "state_names", "with_params", "linearize"):
            if not hasattr(plant, attr):
                raise LabError(f"plant must be a pendulab plant (get_plant(...)); got {plant!r}")
        ctl = self.controller
        if ctl is not None and not isinstance(ctl, ControlLaw):
            make = getattr(ctl, "controller", None)
            if not callable(make):
                raise LabError(
                    "controller must be a pendulab.control law, a design result or None; "
                    f"got {type(ctl).__name__}"
                )
            try:
                ctl = make()
            except PendulabError as exc:
                raise LabError(
                    f"controller(): {exc}; build the law yourself with design.controller(...)"
                ) from None
            object.__setattr__(self, "controller", ctl)
        try:
            dt = float(self.dt)
        except (TypeError, ValueError):
            raise LabError(f"dt={self.dt!r} is not a number; give the step in s (> 0)") from None
        if not (math.isfinite(dt) and dt > 0.0):
            raise LabError(f"dt={self.dt!r} s must be finite and > 0 (default 1e-3)")
        object.__setattr__(self, "dt", dt)
        if self.t_final is not None:
            try:
                tf = float(self.t_final)
            except (TypeError, ValueError):
                raise LabError(f"t_final={self.t_final!r} is not a number") from None
            n = round(tf / dt) if math.isfinite(tf) else 0
            if not (math.isfinite(tf) and tf > 0.0) or abs(n * dt - tf) > 1e-9 * max(tf, dt):
                raise LabError(
                    f"t_final={self.t_final!r} s must be finite, > 0 and a multiple of dt={dt:g} s"
                )
        if self.x0 is not None:
            x0 = np.asarray(self.x0, dtype=float).reshape(-1)
            if x0.shape != (len(plant.state_names),) or not np.all(np.isfinite(x0)):
                raise LabError(
                    f"x0={self.x0!r} must be {len(plant.state_names)} finite values "
                    f"{tuple(plant.state_names)}"
                )
            object.__setattr__(self, "x0", tuple(float(v) for v in x0))
        object.__setattr__(self, "disturbances", tuple(self.disturbances))
        if self.seed is not None and (not isinstance(self.seed, (int, np.integer)) or self.seed < 0):
            raise LabError(f"seed={self.seed!r} must be None or an integer >= 0")
        sup = self.supervisor
        if sup == "default" or sup == "warn":
            sup = Supervisor.for_plant(plant, mode="trip" if sup == "default" else "warn")
        elif sup is None:
            sup = Supervisor.off()
        elif not isinstance(sup, Supervisor):
            raise LabError(f"supervisor={sup!r} must be a Supervisor, 'default', 'warn' or None")
        object.__setattr__(self, "supervisor", sup)
        ni = self.nonideal
        if ni is not None and not isinstance(ni, NonIdealities):
            raise LabError(f"nonideal must be a pendulab.sim.NonIdealities; got {type(ni).__name__}")
        sat = sup.saturation()
        if ni is not None and ni.saturation is not None and sat is not None and ni.saturation != sat:
            raise LabError(
                f"nonideal saturation {ni.saturation.limit!r} differs from the supervisor's actuator limit "
                f"{sat.limit!r}: set one of them (the supervisor's comes from the plant's input_limit)"
            )

    @classmethod
    def from_simulator_kwargs(
        cls,
        plant: Any,
        controller: Any = None,
        *,
        t_final: float | None = None,
        supervisor: Supervisor | str | None = "default",
        name: str = "",
        **kwargs: Any,
    ) -> LabScenario:
        """A lab scenario from the arguments of :class:`~pendulab.sim.Simulator` / ``simulate``.

        This is the bridge from a scenario file (``pendulab.scenario``'s ``Built.simulator_kwargs``).
        ``limits`` join the supervisor's watchdogs (with ``supervisor=None`` they are the only ones,
        in trip mode if any of them has ``action="stop"``, else warn mode: one mode covers them all);
        ``record_stride`` must be 1 (the lab records at full rate); ``max_events`` and ``metadata``
        are the lab's own and are ignored.
        """
        allowed = (
            "x0",
            "reference",
            "disturbances",
            "nonideal",
            "limits",
            "dt",
            "substeps",
            "seed",
            "record_stride",
            "max_events",
            "metadata",
        )
        for k in kwargs:
            if k not in allowed:
                raise LabError(f"simulator argument {k!r} is unknown{did_you_mean(k, allowed)}")
        if kwargs.get("record_stride", 1) != 1:
            raise LabError(f"record_stride={kwargs['record_stride']!r}: the lab records every step (use 1)")
        limits = tuple(kwargs.pop("limits", ()) or ())
        for k in ("record_stride", "max_events", "metadata"):
            kwargs.pop(k, None)
        if limits:
            if supervisor in ("default", "warn"):
                mode = "trip" if supervisor == "default" else "warn"
                supervisor = Supervisor.for_plant(plant, mode=mode, extra_limits=limits)
            elif isinstance(supervisor, Supervisor):
                supervisor = dataclasses.replace(supervisor, limits=supervisor.limits + limits)
            else:  # no supervisor asked for: the limits as given ("stop" ones make it a trip supervisor)
                supervisor = Supervisor(
                    limits, None, "trip" if any(lim.action == "stop" for lim in limits) else "warn"
                )
        if "x0" in kwargs and kwargs["x0"] is not None:
            kwargs["x0"] = tuple(np.asarray(kwargs["x0"], dtype=float).reshape(-1))
        if "disturbances" in kwargs:
            kwargs["disturbances"] = tuple(kwargs["disturbances"])
        return cls(plant, controller, t_final=t_final, supervisor=supervisor, name=name, **kwargs)

    @property
    def law(self) -> ControlLaw | None:
        return self.controller  # type: ignore[no-any-return]

    @property
    def sup(self) -> Supervisor:
        assert isinstance(self.supervisor, Supervisor)  # normalized in __post_init__
        return self.supervisor

    @property
    def n_final(self) -> int | None:
        """T/dt, the number of steps of the run, or None."""
        return None if self.t_final is None else int(round(float(self.t_final) / self.dt))

    def describe(self) -> dict[str, Any]:
        """JSON-friendly summary stored with every run."""
        p = self.plant
        return {
            "name": self.name,
            "plant": p.name,
            "preset": getattr(p, "preset", None),
            "controller": repr(self.controller),
            "reference": repr(self.reference),
            "disturbances": [repr(d) for d in self.disturbances],
            "nonideal": repr(self.nonideal),
            "x0": None if self.x0 is None else list(self.x0),
            "dt": self.dt,
            "t_final": self.t_final,
            "substeps": self.substeps,
            "supervisor": self.sup.describe(),
        }


# -- the controller wrapper --------------------------------------------------------------------------
class _LabLaw(ControlLaw):
    """The running controller behind an on/off switch (free fall), replaceable while running.

    On, it realizes exactly as the wrapped law.  Off, the output is 0 (C = D = 0, no output limits)
    and the controller state is frozen (A = I for a discrete law, 0 for a continuous one; B = 0).
    Every change goes through :meth:`bump`, which the engine sees as a new revision.
    """

    def __init__(self, inner: ControlLaw) -> None:
        super().__init__()
        self.inner = inner
        self.enabled = True

    def bump(self) -> None:
        self._touch()

    @property
    def sample_time(self) -> float | None:
        return self.inner.sample_time

    @property
    def method(self) -> str:
        return self.inner.method

    @property
    def discrete(self) -> bool:
        return self.inner.discrete

    def realize(self, plant: PlantSignature | object) -> Realization:
        R = self.inner.realize(plant)
        if self.enabled:
            return R
        n_c = R.n_c
        return R._replace(
            A=np.eye(n_c) if R.discrete else np.zeros((n_c, n_c)),
            B=np.zeros_like(R.B),
            C=np.zeros_like(R.C),
            D=np.zeros_like(R.D),
            u_min=np.full_like(R.u_min, -np.inf),
            u_max=np.full_like(R.u_max, np.inf),
        )

    def __repr__(self) -> str:
        return repr(self.inner) if self.enabled else f"off({self.inner!r})"


# -- checks shared by the run and its read-only context ------------------------------------------------
_NONIDEAL_FIELDS = tuple(f.name for f in dataclasses.fields(NonIdealities))


class _Checks:
    """Validation against a run's state (used by :meth:`Action.resolve` and again when applied)."""

    controller: ControlLaw
    plant: Any
    signature: PlantSignature
    n_r: int
    n_c: int
    dt: float
    nonideal_configured: tuple[str, ...]
    nonideal_on: dict[str, bool]
    supervisor_owns_saturation: bool
    param_names: tuple[str, ...]
    t: float

    def check_law(self, law: object) -> None:
        if not isinstance(law, ControlLaw):
            raise LabError(f"a controller must be a pendulab.control law; got {type(law).__name__}")
        try:
            R = law.realize(self.signature)
        except PendulabError as exc:
            raise LabError(f"the new controller cannot run on {self.plant.name}: {exc}") from None
        if R.n_r != self.n_r:
            raise LabError(
                f"the new controller has {R.n_r} reference channel(s), the running one {self.n_r}: "
                "a live change must keep them (reset the session to change the structure)"
            )
        if R.n_c != self.n_c:
            raise LabError(
                f"the new controller has {R.n_c} internal state(s), the running one {self.n_c}: the run's "
                "record has a fixed layout, so reset the session to change the controller's structure"
            )
        if R.discrete:
            try:
                sample_ratio(R.sample_time, self.dt)
            except PendulabError as exc:
                raise LabError(str(exc)) from None
        elif self._measures():
            raise LabError(
                "measurement non-idealities are on, so the controller must be discrete: give it a "
                f"sample_time (a multiple of dt={self.dt:g} s)"
            )

    def _measures(self, on: Mapping[str, bool] | None = None) -> bool:
        state = self.nonideal_on if on is None else on
        return any(
            state.get(n, False) for n in ("quantization", "noise", "delay", "velocity_filter", "camera")
        )

    def coordinate_index(self, coordinate: str, what: str) -> int:
        coords = self.signature.coordinates
        if coordinate not in coords:
            raise LabError(
                f"{what}: {coordinate!r} is not a coordinate of {self.plant.name}"
                f"{did_you_mean(coordinate, coords)}"
            )
        return coords.index(coordinate)

    def velocity_index(self, coordinate: str, what: str) -> int:
        q = self.coordinate_index(coordinate, what)
        v = self.signature.qd_index[q] if q < len(self.signature.qd_index) else None
        if v is None:
            raise LabError(f"{what}: coordinate {coordinate!r} has no velocity state to change")
        return int(v)

    def check_parameter(self, name: str, value: float) -> None:
        if name not in self.param_names:
            raise LabError(
                f"parameter {name!r} is not a parameter of {self.plant.name}"
                f"{did_you_mean(name, self.param_names)}"
            )
        try:
            self.plant.with_params(**{name: float(value)})
        except (PendulabError, TypeError, ValueError) as exc:
            raise LabError(f"parameter {name}={value!r}: {exc}") from None

    def check_nonideal(self, which: str, on: bool) -> None:
        allowed = ("all", *self.nonideal_configured)
        if which == "saturation" and self.supervisor_owns_saturation:
            raise LabError(
                "saturation is the supervisor's actuator limit and stays on; use Supervisor.off() or a "
                "Supervisor without input_limit to run without it"
            )
        if which not in allowed:
            extra = "" if self.nonideal_configured else " (the scenario configures none)"
            raise LabError(f"non-ideality {which!r} cannot be switched{did_you_mean(which, allowed)}{extra}")
        state = dict(self.nonideal_on)
        for n in self.nonideal_configured if which == "all" else (which,):
            state[n] = on
        if self._measures(state) and not self.controller.discrete:
            raise LabError(
                f"switching {which!r} on needs a discrete controller (measurement non-idealities act at "
                "sample instants); give the controller a sample_time"
            )


@dataclass
class _Context(_Checks):
    """A consistent copy of what actions are validated against, taken under the session lock."""

    controller: ControlLaw
    plant: Any
    signature: PlantSignature
    n_r: int
    n_c: int
    dt: float
    nonideal_configured: tuple[str, ...]
    nonideal_on: dict[str, bool]
    supervisor_owns_saturation: bool
    param_names: tuple[str, ...]
    t: float


# -- recording off the simulation thread -----------------------------------------------------------
class BackgroundWriter:
    """A :class:`RunWriter` fed through a FIFO by a thread of its own (same methods).

    SQLite latency — a WAL checkpoint, the lock held by another session's commit — then never stalls
    the simulation thread.  Order is kept (samples, events and actions in the order produced);
    :meth:`close` waits until everything is in the store.  A failure to write is kept in
    :attr:`error` (the session then stops the run with that reason) instead of being lost.
    """

    def __init__(self, writer: RunWriter) -> None:
        self._w = writer
        self.run_id = writer.run_id
        self.closed = False
        self.error: str | None = None
        self._q: queue.SimpleQueue[tuple[str, tuple[Any, ...]] | None] = queue.SimpleQueue()
        self._th = threading.Thread(target=self._work, name=f"lab-writer-{writer.run_id}", daemon=True)
        self._th.start()

    def append(self, rows: np.ndarray) -> None:
        self._q.put(("append", (rows,)))

    def event(self, ev: Event) -> None:
        self._q.put(("event", (ev,)))

    def action(self, step: int, t: float, name: str, payload: Mapping[str, Any]) -> None:
        self._q.put(("action", (step, t, name, payload)))

    def close(self, status: str = "finished", reason: str | None = None) -> None:
        """Write what is queued, mark the run ended, and wait for it (idempotent)."""
        if self.closed:
            return
        self.closed = True
        if self.error is not None:
            reason = (
                f"{reason}; recording failed: {self.error}" if reason else f"recording failed: {self.error}"
            )
        self._q.put(("close", (status, reason)))
        self._q.put(None)
        self._th.join()

    def _work(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            name, args = item
            if self.error is not None and name != "close":
                continue
            try:
                getattr(self._w, name)(*args)
            except Exception as exc:  # noqa: BLE001 - reported through .error, the run stops on it
                self.error = f"{type(exc).__name__}: {exc}"


# -- the unpaced core -------------------------------------------------------------------------------
class Ticket:
    """Handle of a submitted action: :meth:`wait` returns the :class:`AppliedAction` once applied."""

    def __init__(self, action: act.Action) -> None:
        self.action = action
        self._done = threading.Event()
        self.applied: act.AppliedAction | None = None
        self.error: str | None = None

    def _resolve(self, applied: act.AppliedAction | None, error: str | None = None) -> None:
        self.applied, self.error = applied, error
        self._done.set()

    @property
    def done(self) -> bool:
        return self._done.is_set()

    def wait(self, timeout: float | None = None) -> act.AppliedAction:
        """Block until applied (LabError if rejected when applied, dropped by a reset, or timeout)."""
        if not self._done.wait(timeout):
            raise LabError(
                f"action {self.action.name!r} not applied within {timeout} s (is the session paused?)"
            )
        if self.applied is None:
            raise LabError(f"action {self.action.name!r} was not applied: {self.error}")
        return self.applied


class LabRun(_Checks):
    """One run of a :class:`LabScenario` under the lab's rules, advanced on demand (no pacing).

    Owns the Simulator, the switchable controller, the scheduled actions, the supervisor's
    saturation count and the run's record (a :class:`RunWriter`, or rows kept in memory when there
    is none).  Not thread-safe by itself: :class:`LabSession` serializes access with its lock.
    """

    def __init__(
        self, scenario: LabScenario, *, seed: int, writer: RunWriter | BackgroundWriter | None = None
    ) -> None:
        self.scenario = scenario
        self.seed = int(seed)
        self.plant = scenario.plant
        self.dt = scenario.dt
        sup = scenario.sup
        self.supervisor = sup
        self.mode = sup.mode
        inner = OpenLoop() if scenario.law is None else copy.deepcopy(scenario.law)
        self.law = _LabLaw(inner)
        ni = scenario.nonideal or NonIdealities()
        self._ni_base = ni
        self.supervisor_owns_saturation = sup.input_limit is not None
        configured = []
        for f in _NONIDEAL_FIELDS:
            v = getattr(ni, f)
            if v is None or v == ():
                continue
            if f == "saturation" and self.supervisor_owns_saturation:
                continue
            configured.append(f)
        self.nonideal_configured = tuple(configured)
        self.nonideal_on = {f: True for f in configured}
        self.sim = Simulator(
            self.plant,
            self.law,
            x0=scenario.x0,
            reference=scenario.reference,
            disturbances=scenario.disturbances,
            nonideal=self._effective_nonideal(),
            limits=sup.engine_limits(),
            dt=scenario.dt,
            substeps=scenario.substeps,
            seed=self.seed,
            max_events=len(self.plant.state_names) * (CHUNK_CAP + 1) + 8,
        )
        self.signature = self.sim.sig
        self.param_names = tuple(self.sim.param_names)
        R = self.sim.R
        self.n_r, self.n_c = int(R.n_r), int(R.n_c)
        self.layout = Layout(
            tuple(self.plant.state_names),
            tuple(self.plant.state_units),
            tuple(self.plant.input_names),
            self.n_r,
            self.n_c,
        )
        ref = scenario.reference
        if ref is None:
            chans: list[sg.Signal] = [sg.constant(0.0) for _ in range(self.n_r)]
        elif isinstance(ref, (sg.Signal, int, float, np.floating, np.integer)):
            chans = [ref if isinstance(ref, sg.Signal) else sg.constant(float(ref))]
        else:
            chans = [r if isinstance(r, sg.Signal) else sg.constant(float(r)) for r in ref]
        self._ref = chans
        self._pulses: list[tuple[tuple[int, sg.Signal], float]] = []
        self.writer = writer
        self._rows: list[np.ndarray] = []
        self.sat = SaturationCounter(sup.input_limit)
        self.status = "running"  # running | finished | tripped | stopped | non-finite
        self.reason: str | None = None
        self.events: list[Event] = []
        self.new_events: list[Event] = []
        self.events_lost = 0
        self._pending: list[tuple[int, int, act.Action, Ticket | None]] = []
        self._seq = 0
        self._last_step = 0
        self.applied: list[act.AppliedAction] = []
        self.rejected: list[tuple[int, str, str]] = []
        self.last_row: np.ndarray | None = None
        self.n_final = scenario.n_final
        self.closed = False

    # -- state ------------------------------------------------------------------------------------
    @property
    def controller(self) -> ControlLaw:  # type: ignore[override]
        return self.law.inner

    @property
    def k(self) -> int:
        return self.sim.k

    @property
    def t(self) -> float:  # type: ignore[override]
        return self.sim.k * self.dt

    @property
    def running(self) -> bool:
        return self.status == "running"

    def context(self) -> _Context:
        return _Context(
            controller=copy.deepcopy(self.law.inner),
            plant=self.plant,
            signature=self.signature,
            n_r=self.n_r,
            n_c=self.n_c,
            dt=self.dt,
            nonideal_configured=self.nonideal_configured,
            nonideal_on=dict(self.nonideal_on),
            supervisor_owns_saturation=self.supervisor_owns_saturation,
            param_names=self.param_names,
            t=self.t,
        )

    def _effective_nonideal(self) -> NonIdealities:
        on = getattr(self, "nonideal_on", {})
        changes: dict[str, Any] = {}
        for f in getattr(self, "nonideal_configured", ()):
            if not on.get(f, True):
                changes[f] = () if f == "friction" else None
        ni = dataclasses.replace(self._ni_base, **changes)
        sat = self.supervisor.saturation()
        if sat is not None:
            ni = dataclasses.replace(ni, saturation=sat)
        return ni

    def next_sample(self, k: int) -> int:
        """The first controller sample instant ≥ k (k itself for a continuous law)."""
        T = self.law.sample_time
        if T is None:
            return int(k)
        m = sample_ratio(T, self.dt)
        return int(-(-k // m) * m)

    # -- operations used by the actions --------------------------------------------------------------
    def replace_controller(self, law: ControlLaw) -> None:
        self.law.inner = law
        self.law.bump()

    def set_controller_enabled(self, on: bool) -> None:
        self.law.enabled = bool(on)
        self.law.bump()

    def set_reference_channel(self, channel: int, signal: sg.Signal) -> None:
        chans = list(self._ref)
        chans[channel] = signal
        self.sim.set_reference(chans)
        self._ref = chans

    def poke(self, coordinate: str, delta_v: float) -> None:
        self.velocity_index(coordinate, "poke")
        self.sim.poke(coordinate, delta_v)

    def add_pulse(self, coordinate: str, amplitude: float, t0: float, t1: float) -> None:
        q = self.coordinate_index(coordinate, "pulse")
        forces = list(self.sim.forces)
        # pulses that are over contribute exactly 0.0 from now on: drop them to keep the loop short
        for item, end in list(self._pulses):
            if end <= self.t:
                forces.remove(item)
                self._pulses.remove((item, end))
        item = (q, sg.pulse(amplitude, t0, t1))
        forces.append(item)
        self._pulses.append((item, t1))
        self.sim.set_forces(forces)

    def set_parameter(self, name: str, value: float) -> None:
        self.check_parameter(name, value)
        self.sim.set_parameter(name, value)
        self.plant = self.plant.with_params(**{name: float(value)})

    def set_nonideal(self, which: str, on: bool) -> None:
        self.check_nonideal(which, on)
        for n in self.nonideal_configured if which == "all" else (which,):
            self.nonideal_on[n] = bool(on)
        self.sim.set_nonideal(self._effective_nonideal())

    def set_supervisor_mode(self, mode: str) -> None:
        self.mode = check_mode(mode)
        self.sim.set_limits(self.supervisor.engine_limits(self.mode))

    # -- scheduling -------------------------------------------------------------------------------
    def schedule(self, action: act.Action, step: int, ticket: Ticket | None = None) -> None:
        """Apply ``action`` when the run reaches ``step`` (in submission order within a step)."""
        if step < self.k:
            raise LabError(f"action {action.name!r} at step {step} is in the past (now at step {self.k})")
        self._pending.append((int(step), self._seq, action, ticket))
        self._seq += 1
        self._pending.sort(key=lambda p: (p[0], p[1]))
        self._last_step = max(self._last_step, int(step))

    def schedule_next(self, action: act.Action, ticket: Ticket | None = None) -> int:
        """Schedule at the next controller sample (never before an action already scheduled)."""
        step = max(self.next_sample(self.k), self._last_step)
        self.schedule(action, step, ticket)
        return step

    def drop_pending(self, why: str) -> None:
        for _, _, _, ticket in self._pending:
            if ticket is not None:
                ticket._resolve(None, why)
        self._pending.clear()

    def _apply_due(self) -> None:
        while self._pending and self._pending[0][0] <= self.k and self.running:
            step, _, action, ticket = self._pending.pop(0)
            try:
                payload = action.apply(self)
            except PendulabError as exc:
                msg = str(exc)
                self.rejected.append((self.k, action.name, msg))
                self._event(Event(self.t, "rejected", action.name, float("nan"), f"action rejected: {msg}"))
                if ticket is not None:
                    ticket._resolve(None, msg)
                continue
            rec = act.AppliedAction(self.k, self.t, action.name, payload)
            self.applied.append(rec)
            if self.writer is not None:
                self.writer.action(rec.step, rec.t, rec.name, payload)
            if ticket is not None:
                ticket._resolve(rec)

    # -- advancing --------------------------------------------------------------------------------
    def advance_to(self, target: int) -> None:
        """Advance to step ``target`` (or until the run ends), applying due actions on the way."""
        if self.n_final is not None:
            target = min(target, self.n_final)
        while self.running and self.k < target:
            self._apply_due()
            if not self.running:
                break
            nxt = target
            for step, *_ in self._pending:
                if step > self.k:
                    nxt = min(nxt, step)
                    break
            self._advance(min(nxt - self.k, CHUNK_CAP))
            if isinstance(self.writer, BackgroundWriter) and self.writer.error is not None:
                self.finish("error", "recording failed")  # every run is recorded: no record, no run
        self._apply_due()  # actions due at the step reached take effect now (before any later sample)
        if self.running and self.n_final is not None and self.k >= self.n_final:
            self.finish("finished", f"reached T = {self.scenario.t_final:g} s")

    def _advance(self, n: int) -> None:
        sim = self.sim
        rewind = self.sat.input_limit is not None and self.sat.input_limit.max_saturated is not None
        snap = sim.snapshot() if rewind and self.mode == "trip" else None
        sim.advance(n)
        rows = sim.take_rows()
        trip_row = None if rows is None else self.sat.trip_row(rows["uc"], self.mode)
        if trip_row is not None and snap is not None:
            # stop exactly after the sample that reached the count: re-run the chunk up to it
            sim.restore(snap)
            sim.advance(trip_row + 1)
            rows = sim.take_rows()
        evs, lost = sim.take_events()
        if rows is not None:
            self.sat.add(rows["uc"])
            self._emit(rows)
        for ev in evs:
            self._event(ev)
        if lost:
            self.events_lost += lost
            self._event(Event(self.t, "mark", "events", float(lost), f"{lost} events did not fit the buffer"))
        reasons = []
        if sim.status != "running":
            stops = [e for e in evs if e.kind in ("stop", "non-finite")]
            reasons.append(str(stops[-1].reason) if stops else f"engine status {sim.status}")
        if trip_row is not None:
            il = self.sat.input_limit
            assert il is not None
            msg = f"{il.reason}: {self.sat.count} saturated samples (max_saturated = {il.max_saturated})"
            self._event(Event(self.t, "stop", self.layout.input_names[0], float(self.sat.count), msg))
            reasons.append(msg)
        if reasons:
            status = "non-finite" if sim.status == "non-finite" else "tripped"
            self.finish(status, "; ".join(reasons))

    def _emit(self, rows: Mapping[str, np.ndarray]) -> None:
        t = rows["k"] * self.dt
        mat = np.hstack([t[:, None], *(rows[k] for k in REC_KEYS)])
        self.last_row = mat[-1].copy()
        if self.writer is not None:
            self.writer.append(mat)
        else:
            self._rows.append(mat)

    def _event(self, ev: Event) -> None:
        self.events.append(ev)
        self.new_events.append(ev)
        if self.writer is not None and not self.writer.closed:
            self.writer.event(ev)

    def finish(self, status: str = "stopped", reason: str | None = None) -> None:
        """End the run: record the current instant as the last sample and close the record."""
        if self.closed:
            return
        self.closed = True
        if self.status == "running":
            self.status = status
            self.reason = reason
        final = self.sim.trajectory()
        self._emit(
            {
                "k": np.array([self.sim.k]),
                "x": final.x,
                "uc": final.u_cmd,
                "ua": final.u,
                "y": final.y,
                "r": final.r,
                "xc": final.xc,
            }
        )
        self.drop_pending(f"the run ended ({self.status}: {self.reason})")
        if self.writer is not None:
            self.writer.close(self.status, self.reason)

    def trajectory(self) -> Trajectory:
        """The run's samples (only when it keeps them in memory, i.e. without a writer)."""
        if self.writer is not None:
            raise LabError("this run is recorded in the store: load it with RunStore.load(run_id)")
        data = np.concatenate(self._rows) if self._rows else np.empty((0, self.layout.n_cols))
        parts: dict[str, np.ndarray] = {}
        col = 0
        for name, width in self.layout.widths.items():
            parts[name] = data[:, col : col + width]
            col += width
        return Trajectory(
            t=parts["t"][:, 0].copy(),
            x=parts["x"],
            u_cmd=parts["u_cmd"],
            u=parts["u"],
            y=parts["y"],
            r=parts["r"],
            xc=parts["xc"],
            events=list(self.events),
            status=self.status if self.reason is None else f"{self.status}: {self.reason}",
            state_names=self.layout.state_names,
            state_units=self.layout.state_units,
            input_names=self.layout.input_names,
            metadata={"seed": self.seed, "actions": [dataclasses.asdict(a) for a in self.applied]},
        )


# -- frames and subscriptions ------------------------------------------------------------------------
@dataclass(frozen=True)
class Frame:
    """What a display needs, published once per chunk.

    ``t`` (s) and ``step`` of the latest recorded sample; ``x`` the state, ``u_cmd`` the controller's
    command, ``u`` the applied input (after the actuator limit), ``r`` the reference, as in a
    :class:`Trajectory` row; ``events`` since the previous frame; ``rate`` the achieved real-time
    factor and ``cpu`` the simulation thread's CPU time per wall second, both over about the last
    second; ``saturated`` the supervisor's count of saturated samples; ``overruns`` how many times
    the session fell more than ``max_lag`` behind and dropped the backlog; ``wall`` the publishing
    instant (``time.monotonic()``, s).
    """

    seq: int
    wall: float
    t: float
    step: int
    x: tuple[float, ...]
    u_cmd: tuple[float, ...]
    u: tuple[float, ...]
    r: tuple[float, ...]
    state: str
    reason: str | None
    events: tuple[Event, ...]
    rate: float
    rate_requested: float
    cpu: float
    saturated: int
    controller_enabled: bool
    supervisor_mode: str
    run_id: int | None
    overruns: int = 0
    state_names: tuple[str, ...] = field(repr=False, default=())


class Subscription:
    """A subscriber's bounded frame buffer (newest kept; :attr:`dropped` counts the frames lost)."""

    def __init__(
        self,
        maxsize: int,
        rate: float | None,
        loop: asyncio.AbstractEventLoop | None,
        tolerance: float = 0.0,
    ) -> None:
        if not isinstance(maxsize, int) or maxsize < 1:
            raise LabError(f"subscription maxsize={maxsize!r} must be an integer >= 1")
        if rate is not None:
            rate = _check_frame_rate(rate)
        self.maxsize = maxsize
        self.rate = rate
        self._buf: collections.deque[Frame] = collections.deque()
        self._cv = threading.Condition()
        self._loop = loop
        self._aevent: asyncio.Event | None = None
        self._wake_pending = False
        self._last_wall = -math.inf
        self._tol = float(tolerance)  # half a publishing period: decimation robust to jitter
        self.dropped = 0
        self.delivered = 0
        self.errors = 0
        self.last_error: str | None = None
        self.closed = False

    def _offer(self, frame: Frame, final: bool = False) -> None:
        with self._cv:
            if self.closed:
                return
            if (
                self.rate is not None
                and not final
                and frame.wall - self._last_wall < 1.0 / self.rate - self._tol
            ):
                return
            self._last_wall = frame.wall
            if len(self._buf) >= self.maxsize:
                self._buf.popleft()
                self.dropped += 1
            self._buf.append(frame)
            self.delivered += 1
            self._cv.notify_all()
            loop, wake = self._loop, not self._wake_pending
            if loop is not None and wake:
                self._wake_pending = True
        if loop is not None and wake:
            try:
                loop.call_soon_threadsafe(self._wake)
            except RuntimeError:  # the loop is closed: nobody reads this subscription any more
                self.close()

    def _wake(self) -> None:
        if self._aevent is not None:
            self._aevent.set()

    def get(self, timeout: float | None = None) -> Frame | None:
        """The oldest buffered frame, waiting up to ``timeout`` s; None on timeout or when closed."""
        with self._cv:
            if not self._buf and not self.closed:
                self._cv.wait(timeout)
            return self._buf.popleft() if self._buf else None

    def drain(self) -> list[Frame]:
        """Every buffered frame, oldest first, without waiting."""
        with self._cv:
            out = list(self._buf)
            self._buf.clear()
            return out

    def close(self) -> None:
        with self._cv:
            self.closed = True
            self._cv.notify_all()
        if self._loop is not None:
            try:
                self._loop.call_soon_threadsafe(self._wake)
            except RuntimeError:
                pass

    async def aget(self) -> Frame | None:
        """Await the next frame from an asyncio loop (None once the subscription is closed)."""
        if self._aevent is None:
            self._aevent = asyncio.Event()
            self._loop = asyncio.get_running_loop()
        while True:
            with self._cv:
                if self._buf:
                    return self._buf.popleft()
                if self.closed:
                    return None
                self._aevent.clear()
                self._wake_pending = False
            await self._aevent.wait()

    def __aiter__(self) -> Subscription:
        return self

    async def __anext__(self) -> Frame:
        f = await self.aget()
        if f is None:
            raise StopAsyncIteration
        return f

    def __iter__(self) -> Iterator[Frame]:
        while True:
            f = self.get(timeout=0.5)
            if f is not None:
                yield f
            elif self.closed:
                return


# -- the session -------------------------------------------------------------------------------------
STATES = ("idle", "running", "paused", "stopped", "closed")


class LabSession:
    """A scenario running in real time (see the module docstring).

    Parameters
    ----------
    scenario : the :class:`LabScenario`.
    store : the :class:`RunStore` every run is recorded in (default: the per-user store).
    rate : real-time factor in [0.1, 10].  frame_rate : chunks and frames per wall second (Hz).
    max_lag : wall time (s) the session may fall behind before it drops the backlog.
    name : recorded with each run.

    States: ``idle`` → (start) → ``running`` ⇄ (pause/resume) ``paused``; a trip, T reached or
    :meth:`stop` → ``stopped``; :meth:`reset` → a new run, ``idle``; :meth:`close` → ``closed``.
    """

    def __init__(
        self,
        scenario: LabScenario,
        *,
        store: RunStore | None = None,
        rate: float = 1.0,
        frame_rate: float = 60.0,
        max_lag: float = 0.25,
        name: str = "",
    ) -> None:
        if not isinstance(scenario, LabScenario):
            raise LabError(f"scenario must be a LabScenario; got {type(scenario).__name__}")
        self.scenario = scenario
        self.store = store if store is not None else RunStore()
        self.rate = _check_rate(rate)
        self.frame_rate = _check_frame_rate(frame_rate)
        ml = float(max_lag)
        if not (math.isfinite(ml) and 0.0 < ml <= 10.0):
            raise LabError(f"max_lag={max_lag!r} s must be in (0, 10]")
        self.max_lag = ml
        self.name = name
        self._lock = threading.RLock()
        self._cv = threading.Condition(self._lock)
        self._state = "idle"
        self._queue: list[tuple[act.Action, Ticket]] = []
        self._subs: list[Subscription] = []
        self._dispatchers: list[threading.Thread] = []
        self._worker: threading.Thread | None = None
        self._frame_seq = 0
        self.overruns = 0
        self.errors: list[str] = []
        self._window: collections.deque[tuple[float, int, float]] = collections.deque()
        self._anchor: tuple[float, int] = (0.0, 0)
        self._run = self._new_run()

    # -- runs --------------------------------------------------------------------------------------
    def _new_run(self) -> LabRun:
        sc = self.scenario
        seed = sc.seed
        if seed is None:
            seed = int(np.random.SeedSequence().generate_state(1, np.uint64)[0] >> np.uint64(1))
        return LabRun(sc, seed=int(seed))

    def _ensure_writer(self) -> None:
        run = self._run
        if run.writer is not None or run.closed:
            return
        sc = self.scenario
        run.writer = BackgroundWriter(
            self.store.create(
                plant=sc.plant.name,
                layout=run.layout,
                dt=sc.dt,
                preset=getattr(sc.plant, "preset", None),
                parameters=dict(zip(run.param_names, (float(v) for v in run.sim.p))),
                controller=repr(run.controller),
                scenario=sc.describe(),
                metadata={
                    "seed": run.seed,
                    "rate": self.rate,
                    "frame_rate": self.frame_rate,
                    "substeps": run.sim.substeps,
                    "session": self.name,
                    "supervisor": sc.sup.describe(),
                },
                name=self.name or sc.name or sc.plant.name,
            )
        )

    # -- properties ---------------------------------------------------------------------------------
    @property
    def state(self) -> str:
        return self._state

    @property
    def run(self) -> LabRun:
        """The current run (read under your own care: the simulation thread changes it)."""
        return self._run

    @property
    def run_id(self) -> int | None:
        w = self._run.writer
        return None if w is None else w.run_id

    @property
    def reason(self) -> str | None:
        return self._run.reason

    @property
    def t(self) -> float:
        return self._run.t

    @property
    def step_index(self) -> int:
        return self._run.k

    @property
    def saturated(self) -> int:
        return self._run.sat.count

    def applied_actions(self) -> list[act.AppliedAction]:
        with self._lock:
            return list(self._run.applied)

    # -- life cycle --------------------------------------------------------------------------------
    def _require(self, *allowed: str, what: str) -> None:
        if self._state not in allowed:
            extra = f" ({self._run.status}: {self._run.reason})" if self._state == "stopped" else ""
            hint = "; reset() starts a new run" if self._state == "stopped" else ""
            raise LabError(
                f"cannot {what}: the session is {self._state}{extra}; allowed when {', '.join(allowed)}{hint}"
            )

    def start(self) -> None:
        """Run in real time from the current instant (from idle or paused)."""
        with self._lock:
            self._require("idle", "paused", what="start")
            self._ensure_writer()
            self._state = "running"
            self._reanchor()
            if self._worker is None:
                self._worker = threading.Thread(
                    target=self._loop, name=f"lab-{self.name or id(self)}", daemon=True
                )
                self._worker.start()
            self._cv.notify_all()

    resume = start

    def pause(self) -> None:
        with self._lock:
            self._require("running", what="pause")
            self._state = "paused"
            self._cv.notify_all()
        self._publish(final=True)

    def step(self, n_steps: int | None = None) -> Frame:
        """Advance a paused or idle session by one controller sample (or ``n_steps`` steps of dt)."""
        with self._lock:
            self._require("idle", "paused", what="single-step")
            if n_steps is not None and (
                not isinstance(n_steps, (int, np.integer)) or isinstance(n_steps, bool) or n_steps < 1
            ):
                raise LabError(
                    f"n_steps={n_steps!r} must be an integer >= 1 (or None for one controller sample)"
                )
            self._ensure_writer()
            run = self._run
            self._take_queue()
            k = run.k
            if n_steps is None:
                nxt = run.next_sample(k + 1)
                target = nxt if nxt > k else k + 1
            else:
                target = k + int(n_steps)
            run.advance_to(target)
            self._state = "paused" if run.running else "stopped"
        return self._publish(final=True)

    def stop(self, reason: str = "stopped by the user") -> None:
        """End the current run (recorded as stopped with ``reason``)."""
        with self._lock:
            self._require("idle", "running", "paused", what="stop")
            self._end("stopped", reason)
        self._publish(final=True)

    def _end(self, status: str, reason: str) -> None:
        self._run.finish(status, reason)
        for _, ticket in self._queue:
            ticket._resolve(None, f"the run ended ({reason})")
        self._queue.clear()
        self._state = "stopped"
        self._cv.notify_all()

    def reset(self) -> None:
        """End the current run (if still going) and prepare a new one from the scenario (idle)."""
        with self._lock:
            self._require("idle", "running", "paused", "stopped", what="reset")
            if not self._run.closed:
                self._end("stopped", "reset")
            self._run = self._new_run()
            self._state = "idle"
            self._window.clear()
            self._cv.notify_all()
        self._publish(final=True)

    def close(self) -> None:
        """Stop the run, end the threads and the subscriptions (idempotent)."""
        with self._lock:
            if self._state == "closed":
                return
            if not self._run.closed and (self._run.writer is not None or self._state != "idle"):
                self._end("stopped", "session closed")
            self._state = "closed"
            self._cv.notify_all()
            worker = self._worker
        if worker is not None and worker is not threading.current_thread():
            worker.join(timeout=5.0)
        for s in list(self._subs):
            s.close()
        for d in self._dispatchers:
            d.join(timeout=2.0)

    def __enter__(self) -> LabSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def wait(self, timeout: float | None = None) -> str:
        """Block until the session is no longer running (trip, T reached, stop); returns the state."""
        end = None if timeout is None else time.monotonic() + timeout
        with self._cv:
            while self._state == "running":
                rem = None if end is None else end - time.monotonic()
                if rem is not None and rem <= 0:
                    break
                self._cv.wait(rem if rem is not None else 0.5)
            return self._state

    # -- pacing ---------------------------------------------------------------------------------------
    def set_rate(self, rate: float) -> None:
        """Change the real-time factor (0.1 … 10); takes effect at the next chunk."""
        r = _check_rate(rate)
        with self._lock:
            self.rate = r
            self._reanchor()

    def _reanchor(self) -> None:
        self._anchor = (time.monotonic(), self._run.k)
        self._window.clear()

    def _loop(self) -> None:
        period = 1.0 / self.frame_rate
        next_tick = time.monotonic()
        while True:
            with self._cv:
                while self._state not in ("running", "closed"):
                    self._cv.wait()
                    next_tick = time.monotonic()
                if self._state == "closed":
                    return
                try:
                    self._tick()
                except Exception as exc:  # noqa: BLE001 - an engine failure must end the run, not the process
                    msg = f"{type(exc).__name__}: {exc}"
                    self.errors.append(msg)
                    if not self._run.closed:
                        self._run.finish("error", msg)
                    self._state = "stopped"
                    self._cv.notify_all()
            self._publish(final=self._state != "running")
            # frames keep their 1/frame_rate schedule: a late tick is made up by the next ones
            # (the frame count stays at frame_rate per second) unless more than max_lag behind
            next_tick += period
            now = time.monotonic()
            if next_tick < now - self.max_lag:
                next_tick = now
            with self._cv:
                if self._state == "running" and next_tick > now:
                    self._cv.wait(next_tick - now)

    def _take_queue(self) -> None:
        run = self._run
        for a, ticket in self._queue:
            run.schedule_next(a, ticket)
        self._queue.clear()

    def _tick(self) -> None:
        run = self._run
        self._take_queue()
        now = time.monotonic()
        w0, k0 = self._anchor
        target = k0 + int(math.floor((now - w0) * self.rate / run.dt + 1e-9))
        lag_steps = max(1, int(math.ceil(self.max_lag * self.rate / run.dt)))
        if target - run.k > lag_steps:
            self.overruns += 1
            target = run.k + lag_steps
            self._anchor = (now, target)
        if target > run.k:
            run.advance_to(target)
        if not run.running:
            self._state = "stopped"
            self._cv.notify_all()
        self._window.append((time.monotonic(), run.k, time.thread_time()))
        while len(self._window) > 2 and self._window[-1][0] - self._window[1][0] >= 1.0:
            self._window.popleft()

    # -- frames -------------------------------------------------------------------------------------
    def _stats(self) -> tuple[float, float]:
        win = self._window
        if len(win) < 2 or win[-1][0] <= win[0][0]:
            return float("nan"), float("nan")
        (w0, k0, c0), (w1, k1, c1) = win[0], win[-1]
        return (k1 - k0) * self._run.dt / (w1 - w0), (c1 - c0) / (w1 - w0)

    def _frame(self) -> Frame:
        run = self._run
        row = run.last_row
        lay = run.layout
        if row is None:
            x = tuple(float(v) for v in run.sim.x)
            uc = ua = (0.0,) * len(lay.input_names)
            r: tuple[float, ...] = (0.0,) * lay.n_r
            t, step = run.t, run.k
        else:
            w = lay.widths
            o = np.cumsum([0, *w.values()])
            idx = dict(zip(w, zip(o[:-1], o[1:])))
            t = float(row[0])
            step = int(round(t / run.dt))
            x = tuple(float(v) for v in row[idx["x"][0] : idx["x"][1]])
            uc = tuple(float(v) for v in row[idx["u_cmd"][0] : idx["u_cmd"][1]])
            ua = tuple(float(v) for v in row[idx["u"][0] : idx["u"][1]])
            r = tuple(float(v) for v in row[idx["r"][0] : idx["r"][1]])
        evs = tuple(run.new_events)
        run.new_events.clear()
        rate, cpu = self._stats()
        self._frame_seq += 1
        return Frame(
            seq=self._frame_seq,
            wall=time.monotonic(),
            t=t,
            step=step,
            x=x,
            u_cmd=uc,
            u=ua,
            r=r,
            state=self._state,
            reason=run.reason,
            events=evs,
            rate=rate,
            rate_requested=self.rate,
            cpu=cpu,
            saturated=run.sat.count,
            controller_enabled=run.law.enabled,
            supervisor_mode=run.mode,
            run_id=self.run_id,
            overruns=self.overruns,
            state_names=lay.state_names,
        )

    def _publish(self, final: bool = False) -> Frame:
        with self._lock:
            frame = self._frame()
            subs = list(self._subs)
        for s in subs:
            s._offer(frame, final)
        return frame

    def snapshot(self) -> Frame:
        """The current frame, without publishing it (events since the last frame stay queued)."""
        with self._lock:
            run = self._run
            keep = list(run.new_events)
            frame = self._frame()
            run.new_events[:0] = keep
            return frame

    def subscribe(
        self,
        callback: Callable[[Frame], Any] | None = None,
        *,
        rate: float | None = None,
        maxsize: int = 8,
        loop: asyncio.AbstractEventLoop | None = None,
    ) -> Subscription:
        """A new subscriber receiving frames at up to ``rate`` Hz (default: every frame).

        With ``callback``, a dispatcher thread calls it for each frame (exceptions are counted in
        ``errors``, never propagated into the simulation).  Otherwise read the subscription with
        ``get()``/``drain()`` or ``async for`` (pass ``loop`` or first await from that loop).
        """
        if callback is not None and not callable(callback):
            raise LabError(f"callback={callback!r} must be callable")
        sub = Subscription(maxsize, rate, loop, tolerance=0.5 / self.frame_rate)
        with self._lock:
            if self._state == "closed":
                raise LabError("cannot subscribe: the session is closed")
            self._subs.append(sub)
        if callback is not None:

            def dispatch() -> None:
                for frame in sub:
                    try:
                        callback(frame)
                    except Exception as exc:  # noqa: BLE001 - a subscriber's bug must not stop the lab
                        sub.errors += 1
                        sub.last_error = f"{type(exc).__name__}: {exc}"

            th = threading.Thread(target=dispatch, name="lab-subscriber", daemon=True)
            th.start()
            self._dispatchers.append(th)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        with self._lock:
            if sub in self._subs:
                self._subs.remove(sub)
        sub.close()

    # -- actions ------------------------------------------------------------------------------------
    def submit(self, action: act.Action | str, /, **payload: Any) -> Ticket:
        """Validate an action (an :class:`Action` or a name with its fields) and queue it.

        Raises LabError for an unknown name, bad values, or a stopped/closed session; the session is
        unchanged then.  The action takes effect at the next controller sample; the returned
        :class:`Ticket` tells when (``ticket.wait()``).
        """
        if isinstance(action, act.Action):
            if payload:
                raise LabError("give either an Action or a name with fields, not both")
            a = action
        else:
            a = act.make_action(action, payload)
        with self._lock:
            self._require("idle", "running", "paused", what=f"apply {a.name!r}")
            run = self._run
            ctx = run.context()
        resolved = a.resolve(ctx)  # outside the lock: a re-design may take a while
        ticket = Ticket(resolved)
        with self._lock:
            self._require("idle", "running", "paused", what=f"apply {a.name!r}")
            if self._run is not run:
                raise LabError(f"the session was reset while {a.name!r} was being prepared; submit it again")
            self._queue.append((resolved, ticket))
        return ticket

    def set_gains(self, **gains: Any) -> Ticket:
        """``set_gains`` on the running controller, e.g. ``set_gains(K=[[...]])`` or ``Kp=300``."""
        return self.submit(act.SetGains(gains))

    def redesign(self, method: str, **spec: Any) -> Ticket:
        """Re-design with ``method`` (:data:`~pendulab.lab.actions.DESIGNS`) from ``spec``; swap it in."""
        return self.submit(act.Redesign(method, spec))

    def set_reference(
        self, value: float | None = None, *, mode: str = "constant", channel: int = 0, **params: float
    ) -> Ticket:
        """The reference: ``set_reference(0.1)`` (the slider) or ``mode="sine", amplitude=a, frequency=f``."""
        if value is not None:
            params = {"value": value, **params}
        return self.submit(act.SetReference(mode, params, channel))

    def poke(self, coordinate: str, delta_v: float) -> Ticket:
        return self.submit(act.Poke(coordinate, delta_v))

    def pulse(self, coordinate: str, amplitude: float, duration: float) -> Ticket:
        return self.submit(act.Pulse(coordinate, amplitude, duration))

    def set_parameter(self, name: str, value: float) -> Ticket:
        return self.submit(act.SetParameter(name, value))

    def set_nonideal(self, which: str, on: bool) -> Ticket:
        return self.submit(act.SetNonIdeal(which, on))

    def set_controller_enabled(self, enabled: bool) -> Ticket:
        """Controller on, or off (free fall: u = 0)."""
        return self.submit(act.SetControllerEnabled(enabled))

    def set_supervisor_mode(self, mode: str) -> Ticket:
        return self.submit(act.SetSupervisorMode(mode))

    # -- measurements -----------------------------------------------------------------------------
    def stats(self) -> dict[str, float]:
        """Achieved real-time factor and CPU load over the last ~second, overruns, steps."""
        with self._lock:
            rate, cpu = self._stats()
            return {
                "rate": rate,
                "rate_requested": self.rate,
                "cpu": cpu,
                "overruns": float(self.overruns),
                "step": float(self._run.k),
                "t": self._run.t,
            }


__all__ = [
    "BackgroundWriter",
    "FRAME_RATE_RANGE",
    "RATE_RANGE",
    "Frame",
    "LabRun",
    "LabScenario",
    "LabSession",
    "Subscription",
    "Ticket",
]
