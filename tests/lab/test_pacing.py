"""The pacing of a LabSession on a clock the test moves: catch-up after a stall, frames without news.

Deterministic, not timed: the session's clock (``time.monotonic`` / ``time.thread_time`` as
:mod:`pendulab.lab.session` reads them) is a fake one the test advances, and a manual pacer serves
the session whenever it is due on that clock — so a stall of any length is reproduced exactly, and
a pacer that serves the session back to back (a worst case: no wall time passes between the
catch-up ticks) is too.
"""

from __future__ import annotations

import pytest
from labkit import K_THESIS, sip

import pendulab.lab.session as session_mod
from pendulab.control import StateFeedback
from pendulab.lab import LabScenario, LabSession
from pendulab.lab.pacer import Pacer
from pendulab.plants import get_plant


class FakeClock:
    """What the session reads of ``time``: a monotonic clock the test sets, a CPU clock."""

    def __init__(self) -> None:
        self.now = 1000.0
        self.cpu = 0.0

    def monotonic(self) -> float:
        return self.now

    def thread_time(self) -> float:
        return self.cpu


class ManualPacer(Pacer):
    """A pacer without a thread: the test serves the session when it is due (``serve_due``)."""

    def __init__(self, clock: FakeClock) -> None:
        super().__init__("manual")
        self._epoch = 0.0
        self.clock = clock
        self.due: float | None = None
        self.session: LabSession | None = None

    def add(self, session: LabSession, due: float | None = None) -> None:
        self.session, self.due = session, self.clock.now if due is None else due

    def serve_due(self, limit: int = 10_000) -> int:
        """Serve the session at the clock's instant as long as it is due (no time passes in
        between: what a pacer catching up does, at its fastest); returns the ticks served."""
        n = 0
        while self.due is not None and self.due <= self.clock.now:
            assert self.session is not None
            self.due, _ = self.session._serve(self.clock.cpu)
            n += 1
            assert n < limit, "the session never stopped being due"
        return n


@pytest.fixture
def paced(monkeypatch):
    clock = FakeClock()
    monkeypatch.setattr(session_mod, "time", clock)
    pacer = ManualPacer(clock)
    made = []

    def make(scenario=None, **kw):
        kw.setdefault("record", False)
        s = LabSession(scenario or sip(), pacer=pacer, **kw)
        made.append(s)
        return s, s.subscribe(maxsize=100_000)

    yield clock, pacer, make
    for s in made:
        s.close()


def run_frames(clock, pacer, sub, seconds, period):
    """Advance the clock in frame periods for ``seconds``, serving what is due; the frames."""
    for _ in range(round(seconds / period)):
        clock.now += period
        pacer.serve_due()
    return [f for f in sub.drain() if f.state == "running"]


def test_catch_up_after_a_stall_publishes_every_sample_once(paced):
    clock, pacer, make = paced
    s, sub = make(max_lag=0.5)
    period = 1.0 / s.frame_rate
    s.start()
    before = run_frames(clock, pacer, sub, 0.5, period)
    assert len(before) >= 29  # one frame per period while on time
    k_before = s.step_index
    clock.now += 0.3  # a stall of 0.3 s (< max_lag): the pacer wakes 18 frame periods late
    ticks = pacer.serve_due()
    after = run_frames(clock, pacer, sub, 0.5, period)
    frames = before + sub.drain() + after
    steps = [f.step for f in frames]
    assert len(set(steps)) == len(steps), "a sample was published more than once"
    assert steps == sorted(steps)
    # the missed frame instants were skipped, not made up: one tick served the whole stall ...
    assert ticks == 1
    assert s.late_frames >= 17  # the instants of the stall, counted
    # ... and the run is on the wall clock again (the stall is less than max_lag: no overrun)
    assert s.overruns == 0
    assert abs((s.step_index - k_before) - (0.3 + 0.5) * 1000) <= 17


def test_a_tick_with_nothing_new_publishes_no_frame(paced):
    clock, pacer, make = paced
    s, sub = make()
    s.start()
    run_frames(clock, pacer, sub, 0.2, 1.0 / s.frame_rate)
    n = s._frame_seq
    # served again at the same instant (the pacer's SLACK, a wake-up that came early): no step
    # to take, nothing to show — no frame
    s._next_tick = clock.now
    s._serve(clock.cpu)
    assert s._frame_seq == n and not sub.drain()
    # a millisecond later there is a sample to show, with the poke applied at it
    s.poke("alpha", 0.1)
    clock.now += 1.5e-3
    s._next_tick = clock.now
    s._serve(clock.cpu)
    got = sub.drain()
    assert len(got) == 1 and got[0].actions == 1 and got[0].step == s.step_index - 1


def test_slow_motion_publishes_a_frame_per_new_sample_only(paced):
    """At 0.1x a 5-ms step takes 50 ms of wall time, three frame periods at 60 Hz: two frames in
    three had no new sample (the same t published three times); now each frame has its own."""
    clock, pacer, make = paced
    law = StateFeedback(K_THESIS, N=K_THESIS[:, [0]], sample_time=5e-3)
    scn = LabScenario(get_plant("ip02-sip"), law, x0=(0.0, 0.02, 0.0, 0.0), dt=5e-3, seed=0)
    s, sub = make(scn, rate=0.1)
    s.start()
    frames = run_frames(clock, pacer, sub, 2.0, 1.0 / s.frame_rate)
    steps = [f.step for f in frames]
    assert len(set(steps)) == len(steps)
    assert len(frames) >= 38 and s.step_index >= 39  # 0.1x of 2 s = 40 steps of 5 ms


def test_a_frame_at_least_every_second_while_nothing_moves(paced):
    """A running session that cannot advance (its recorder at the lag bound) still shows it is
    alive: a frame a second, though nothing new happened."""
    clock, pacer, make = paced
    s, sub = make(rate=0.1)
    s.start()
    run_frames(clock, pacer, sub, 0.1, 1.0 / s.frame_rate)
    last = s.last_frame
    assert last is not None
    # freeze the run (as a recorder at its bound would): nothing advances for 3 s
    s._run.room = lambda: 0  # type: ignore[method-assign]
    frames = run_frames(clock, pacer, sub, 3.0, 1.0 / s.frame_rate)
    assert 2 <= len(frames) <= 4
    assert len({f.step for f in frames}) == 1
