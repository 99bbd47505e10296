"""N concurrent lab sessions at 1 kHz and 1× real time, recorded at full rate: what a classroom gets.

Target (issue 14): ≥ 50 concurrent sessions on a 2-core machine at a real-time factor of
1.00 ± 0.02, 60 frames/s each, recording lag ≤ 1 s, ``close()`` of any session ≤ 1 s.  Each session
is the thesis's inverted pendulum (ip02-sip, LQR of eq. 11.39 at T = dt = 1 ms, quantized encoders,
supervisor on), opened through one :class:`~pendulab.lab.SessionManager` — as the browser lab's
server does — and recorded into one shared RunStore file, with one frame subscriber; one consumer
thread in the server drains every subscription at 60 Hz, as a websocket server would.  A poke
every simulated second (each session's own clock) keeps the pendulum moving.

``--workers W …``: the manager's worker processes (0: every session in the server process; 2: one
worker per core on a 2-core machine, the default of SessionManager).  ``--processes P`` is the
older spelling: 1 means ``--workers 0``, P ≥ 2 means ``--workers P``.

Per (W, N) — each in a fresh server process, so that memory figures are its own — it prints and
writes as JSON (``--json PATH``): the achieved real-time factor of the slowest and the fastest
session over the window, CPU (server and workers together; per session as a fraction of one
core), frames received per session per second (mean and the slowest session), dropped frames,
overruns (a session more than 0.25 s behind dropping its backlog), the largest recording lag seen
(s of simulated time not yet committed), the peak resident memory (server + workers), the slowest
``close()``, and the rows missing from the store (rows counted against the steps simulated).

Baseline, same run: the simulation alone — one session's run advanced flat out in the lab's
60-Hz-sized chunks with no pacing, frames or store — as CPU per simulated second; ``ovh`` is the
CPU of a served session over it.

``--profile``: where the time of one 17-step chunk goes (µs of CPU): the engine's call, the lab's
bookkeeping around it, the hand-off to the recorder, building and publishing the frame, and —
from N served sessions — the session thread's whole loop, the recorder's commit and, with workers,
the server's cost per frame received.

``--soak MINUTES``: ``--sessions`` (default 20) for that long with a poke every second and a gain
change every 5 s per session, both in the session's simulated time (a slow machine runs the same
experiment, only less of it); memory (server + workers) sampled every 10 s; reports the growth
after the first minute (target ≤ 10 %), overruns, and checks that every run is complete in the
store (rows = steps simulated + 1, ended); sessions that tripped on the way are listed with why.

Run: ``.venv/bin/python benchmarks/lab_load.py [--sessions 20 50] [--workers 0 2]
[--seconds 10] [--json out.json]``, ``--profile``, or ``--soak 10``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

K_THESIS = [[-44.72, 200.80, -49.77, 27.38]]
K_SOFT = [[-20.0, 120.0, -30.0, 16.0]]  # a second stabilizing gain for the soak's gain changes
TICK = os.sysconf("SC_CLK_TCK")


def _scenario(seed: int) -> Any:
    from pendulab.control import StateFeedback
    from pendulab.lab import LabScenario
    from pendulab.plants import get_plant
    from pendulab.sim.nonideal import NonIdealities, Quantization

    K = np.array(K_THESIS)
    ni = NonIdealities(quantization=Quantization({"x_c": 2.27e-5, "alpha": 1.53e-3}))
    law = StateFeedback(K, N=K[:, [0]], sample_time=1e-3)
    return LabScenario(get_plant("ip02-sip"), law, x0=(0.0, 0.02, 0.0, 0.0), nonideal=ni, seed=seed)


def _status(pid: int | str, key: str) -> float:
    """A memory figure of process ``pid`` from /proc (MB): VmRSS (now) or VmHWM (peak)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def _proc_cpu(pid: int) -> float:
    """CPU seconds (user + system) process ``pid`` has used."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def _thread_cpu(th: threading.Thread | None) -> float:
    """CPU seconds thread ``th`` has used (0 if it is gone)."""
    if th is None or th.ident is None:
        return 0.0
    try:
        return time.clock_gettime(time.pthread_getcpuclockid(th.ident))
    except OSError:
        return 0.0


def baseline(seconds: float = 3.0) -> float:
    """CPU seconds per simulated second of one session's run, advanced flat out in 17-step chunks."""
    from pendulab.lab import LabRun

    run = LabRun(_scenario(0), seed=0)
    run.keep_rows = False
    run.advance_to(100)
    k0, c0 = run.k, time.thread_time()
    while time.thread_time() - c0 < seconds:
        run.advance_to(run.k + 17)
    return (time.thread_time() - c0) / ((run.k - k0) * 1e-3)


def _on_running(sessions: list[Any], fn: Any) -> None:
    """``fn(s)`` for every session still running (one that tripped — a pendulum knocked over by
    the pokes — is left as it is and reported at the end)."""
    from pendulab.errors import LabError

    for s in sessions:
        if s.state == "running":
            try:
                fn(s)
            except LabError:  # it stopped in between
                pass


class _Schedule:
    """Pokes and gain changes in each session's simulated time: a poke on the pendulum every
    ``poke_every`` simulated s, and (``gain_every``) the gains switched between the thesis's LQR
    and a softer one — the same experiment for every session on any machine (a slow machine
    advances the sessions more slowly; on the wall clock it would poke them more often per
    simulated second and knock more of them over).  Read from each session's last frame (no
    round trip), polled every ``poll`` s of wall time: an action lands at the next controller
    sample after the poll that sees its instant passed (at 1x, within ``poll`` s of simulated time
    of it).  Sessions no longer running are left alone."""

    def __init__(self, sessions: list[Any], poke_every: float = 1.0, gain_every: float | None = None) -> None:
        self.sessions = sessions
        self.poke_every, self.gain_every = poke_every, gain_every
        n = len(sessions)
        self.next_poke = [poke_every] * n
        self.next_gain = [gain_every or float("inf")] * n
        self.flips = [False] * n
        self.pokes = [0] * n
        self.gain_changes = [0] * n
        self.sim_t = [0.0] * n  # each session's simulated time at its last action

    def due(self) -> None:
        """Apply what is due in each running session's simulated time (at most one of each kind
        per poll: a session that skipped instants — a backlog dropped — is not poked in a burst)."""
        from pendulab.errors import LabError

        for i, s in enumerate(self.sessions):
            f = s.last_frame
            if f is None or f.state != "running":
                continue
            try:
                if f.t >= self.next_poke[i]:
                    s.poke("alpha", 0.2)
                    self.pokes[i] += 1
                    self.next_poke[i] = (f.t // self.poke_every + 1) * self.poke_every
                    self.sim_t[i] = f.t
                if self.gain_every is not None and f.t >= self.next_gain[i]:
                    K = np.array(K_SOFT if not self.flips[i] else K_THESIS)
                    s.set_gains(K=K, N=K[:, [0]])
                    self.flips[i] = not self.flips[i]
                    self.gain_changes[i] += 1
                    self.next_gain[i] = (f.t // self.gain_every + 1) * self.gain_every
                    self.sim_t[i] = f.t
            except LabError:  # it stopped in between
                pass

    def summary(self) -> dict[str, Any]:
        """Actions applied, and per simulated second (the same on any machine, up to the poll)."""
        per_s = [p / t for p, t in zip(self.pokes, self.sim_t) if t > 0]
        return {
            "pokes": sum(self.pokes),
            "gain_changes": sum(self.gain_changes),
            "pokes_per_simulated_s_min": min(per_s, default=float("nan")),
            "pokes_per_simulated_s_max": max(per_s, default=float("nan")),
        }


class _Consumer:
    """One thread draining every subscription at 60 Hz (a websocket server's sender)."""

    def __init__(self, subs: list[Any]) -> None:
        self.subs = subs
        self.received = [0] * len(subs)
        self.stop = threading.Event()
        self.th = threading.Thread(target=self._run, daemon=True)
        self.th.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            t0 = time.monotonic()
            for i, sub in enumerate(self.subs):
                self.received[i] += len(sub.drain())
            self.stop.wait(max(0.0, 1 / 60 - (time.monotonic() - t0)))


class _Server:
    """A SessionManager with n sessions of the SIP, subscribed and drained (what a lab server runs)."""

    def __init__(self, n: int, workers: int, store_path: str, prefix: str = "load") -> None:
        from pendulab.lab import RunStore, SessionManager

        self.store = RunStore(store_path)
        self.manager = SessionManager(self.store, workers=workers, max_sessions=max(n, 1), idle_timeout=None)
        self.sessions = [self.manager.open(_scenario(i), name=f"{prefix}-{i}") for i in range(n)]
        self.subs = [s.subscribe(maxsize=16) for s in self.sessions]
        self.consumer = _Consumer(self.subs)

    def pids(self) -> list[int]:
        return [w["pid"] for w in self.manager.stats()["workers"]]

    def cpu(self) -> float:
        """CPU seconds of the server process and its workers so far."""
        return time.process_time() + sum(_proc_cpu(p) for p in self.pids())

    def rss(self, key: str = "VmRSS") -> float:
        """Resident memory (MB) of the server and its workers: now (VmRSS) or peak (VmHWM)."""
        return _status("self", key) + sum(_status(p, key) for p in self.pids())

    def lag(self) -> float:
        return max((f.recording_lag for s in self.sessions if (f := s.last_frame) is not None), default=0.0)

    def close(self) -> tuple[float, int]:
        """Close every session (the slowest close in s) and count the rows missing from the store."""
        closes = []
        for s in self.sessions:
            c = time.monotonic()
            s.close()
            closes.append(time.monotonic() - c)
        self.consumer.stop.set()
        missing = sum((s.step_index + 1) - self.store.info(s.run_id)["n_rows"] for s in self.sessions)
        self.manager.shutdown()
        self.store.close()
        return max(closes), missing


def _run_group(n: int, seconds: float, workers: int, store_path: str) -> dict[str, Any]:
    """Serve n sessions with ``workers`` worker processes; returns the measurements of the window."""
    srv = _Server(n, workers, store_path)
    sessions, subs, consumer = srv.sessions, srv.subs, srv.consumer
    for s in sessions:
        s.start()
    time.sleep(3.0)  # warm-up: threads started, first commits
    w0, c0 = time.monotonic(), srv.cpu()
    t0 = [s.t for s in sessions]
    r0 = list(consumer.received)
    d0 = [sub.dropped for sub in subs]
    o0 = [s.overruns for s in sessions]
    max_lag = 0.0
    pokes = _Schedule(sessions)
    load = os.getloadavg()[0]
    while time.monotonic() < w0 + seconds:
        time.sleep(0.02)
        max_lag = max(max_lag, srv.lag())
        pokes.due()
    w1, c1 = time.monotonic(), srv.cpu()
    t1 = [s.t for s in sessions]
    states = [s.state for s in sessions]
    out = {
        "rates": [(b - a) / (w1 - w0) for a, b in zip(t0, t1)],
        "cpu": (c1 - c0) / (w1 - w0),
        "frames": [(consumer.received[i] - r0[i]) / (w1 - w0) for i in range(n)],
        "dropped": sum(sub.dropped - d for sub, d in zip(subs, d0)),
        "overruns": sum(s.overruns - o for s, o in zip(sessions, o0)),
        "stopped": sum(st != "running" for st in states),
        "max_lag": max_lag,
        "rss_peak": srv.rss("VmHWM"),
        "load_average": 0.5 * (load + os.getloadavg()[0]),
    }
    out["close_max"], out["rows_missing"] = srv.close()
    return out


def _child(args: tuple[int, float, int, str]) -> dict[str, Any]:
    return _run_group(*args)


def _fresh(fn: Any, *args: Any) -> Any:
    """``fn(*args)`` in a fresh process (its own memory figures; nothing warm from the last row)."""
    with mp.get_context("spawn").Pool(1, maxtasksperchild=1) as pool:
        return pool.apply(fn, args)


def measure(n: int, seconds: float, workers: int, store_path: str) -> dict[str, Any]:
    p = _fresh(_child, (n, seconds, workers, store_path))
    return {
        "sessions": n,
        "workers": workers,
        "load_average": p["load_average"],
        "rate_min": min(p["rates"]),
        "rate_max": max(p["rates"]),
        "cpu_total": p["cpu"],
        "cpu_per_session": p["cpu"] / n,
        "fps_mean": statistics.fmean(p["frames"]),
        "fps_min": min(p["frames"]),
        "dropped": p["dropped"],
        "overruns": p["overruns"],
        "max_recording_lag_s": p["max_lag"],
        "peak_rss_mb": p["rss_peak"],
        "max_close_s": p["close_max"],
        "rows_missing": p["rows_missing"],
        "stopped": p["stopped"],
    }


def met(m: dict[str, Any]) -> bool:
    worst = max(abs(m["rate_min"] - 1.0), abs(m["rate_max"] - 1.0))
    return (
        worst <= 0.02 and m["stopped"] == 0 and m["max_recording_lag_s"] <= 1.0 and m["max_close_s"] <= 1.0
        and m["fps_min"] >= 57.0 and m["overruns"] == 0 and m["rows_missing"] == 0
    )


# -- where the time of a chunk goes ---------------------------------------------------------------------
def _per_call(fn: Any, n: int = 2000, repeat: int = 3) -> float:
    """Best of ``repeat`` means of the thread CPU time of ``fn()`` (µs)."""
    fn()
    best = float("inf")
    for _ in range(repeat):
        c0 = time.thread_time()
        for _ in range(n):
            fn()
        best = min(best, (time.thread_time() - c0) / n)
    return 1e6 * best


def _profile_chunk(store_path: str) -> dict[str, float]:
    """µs of CPU per 17-step chunk of one run, stage by stage, in a hot loop (no pacing)."""
    from pendulab.lab import LabRun, LabSession, RunStore

    run = LabRun(_scenario(0), seed=0)
    run.keep_rows = False
    sim = run.sim
    run.advance_to(100)
    engine = _per_call(lambda: (sim.advance(17), sim.take_rows(), sim.take_events()))
    bare = _per_call(lambda: run.advance_to(run.k + 17))
    store = RunStore(store_path)
    s = LabSession(_scenario(1), store=store, rate=10.0)
    s._ensure_writer()
    rec = s.run
    w = rec.writer
    assert w is not None

    def recorded() -> None:
        rec.advance_to(rec.k + 17)
        w.wait_room(17, timeout=5.0)  # as the session does: never more than the lag bound

    recorded_us = _per_call(recorded)
    frame = _per_call(s._frame)
    sub = s.subscribe(maxsize=16)
    publish = _per_call(lambda: (s._publish(), sub.drain()))
    s.close()
    store.close()
    return {
        "engine (advance + take_rows + take_events)": engine,
        "lab run bookkeeping (actions, supervisor count, row assembly)": bare - engine,
        "hand-off to the recorder": recorded_us - bare,
        "frame built": frame,
        "frame published to 1 subscriber and drained": publish - frame,
        "total in a hot loop": recorded_us + publish,
    }


def _profile_served(n: int, workers: int, seconds: float, store_path: str) -> dict[str, float]:
    """µs of CPU per session chunk from n served sessions: by thread (in-process) or by process."""
    srv = _Server(n, workers, store_path, prefix="prof")
    for s in srv.sessions:
        s.start()
    time.sleep(3.0)

    def threads() -> dict[str, float]:
        out = {"pacer thread (the sessions' chunks and frames)": 0.0, "recorder thread": 0.0,
               "consumer thread": _thread_cpu(srv.consumer.th)}
        if workers == 0:
            out["recorder thread"] = _thread_cpu(srv.store.recorder._thread)
            out["pacer thread (the sessions' chunks and frames)"] = _thread_cpu(srv.manager.pacer._thread)
        else:
            out["server: reader threads (frames in, fan-out)"] = sum(
                _thread_cpu(w._reader) for w in srv.manager._workers
            )
            for w in srv.manager._workers:
                for name, used in w.stats()["thread_cpu"].items():
                    key = f"workers: {name}"
                    out[key] = out.get(key, 0.0) + used
        return out

    w0, c0, p0, th0 = time.monotonic(), srv.cpu(), time.process_time(), threads()
    k0 = sum(s.step_index for s in srv.sessions)
    time.sleep(seconds)
    w1, c1, p1, th1 = time.monotonic(), srv.cpu(), time.process_time(), threads()
    chunks = (w1 - w0) * 60.0 * n
    steps = sum(s.step_index for s in srv.sessions) - k0
    out = {f"{k}": 1e6 * (th1[k] - th0[k]) / chunks for k in th1 if th1[k] or th0[k]}
    out["server process"] = 1e6 * (p1 - p0) / chunks
    out["all processes"] = 1e6 * (c1 - c0) / chunks
    out["rate (steps per s per session / 1000)"] = steps / (w1 - w0) / n / 1000.0
    srv.close()
    return out


def profile(n: int, workers: list[int], seconds: float, d: str) -> dict[str, Any]:
    hot = _fresh(_profile_chunk, str(Path(d) / "chunk.sqlite"))
    print("one 17-step chunk of the SIP, recorded, in a hot loop (µs of CPU, best of 3 x 2000):")
    for k, v in hot.items():
        print(f"  {v:8.1f}  {k}")
    out: dict[str, Any] = {"hot_loop_us": hot, "served": {}}
    for w in workers:
        srv = _fresh(_profile_served, n, w, seconds, str(Path(d) / f"served-{w}.sqlite"))
        where = "in the server process" if w == 0 else f"in {w} worker processes"
        print(f"{n} sessions served {where}, per session chunk (µs of CPU; 60 chunks/s each):")
        for k, v in srv.items():
            print(f"  {v:8.3f}  {k}" if k.startswith("rate") else f"  {v:8.1f}  {k}")
        out["served"][str(w)] = srv
    return out


# -- the soak --------------------------------------------------------------------------------------------
def soak(n: int, minutes: float, workers: int, store_path: str) -> dict[str, Any]:
    """n sessions for ``minutes`` with pokes and gain changes; memory, overruns, completeness."""
    srv = _Server(n, workers, store_path, prefix="soak")
    sessions, subs = srv.sessions, srv.subs
    for s in sessions:
        s.start()
    w0 = time.monotonic()
    end = w0 + 60.0 * minutes
    mem: list[tuple[float, float]] = []
    next_mem = w0
    actions = _Schedule(sessions, poke_every=1.0, gain_every=5.0)
    max_lag = 0.0
    loads = []
    while (now := time.monotonic()) < end:
        time.sleep(0.02)
        max_lag = max(max_lag, srv.lag())
        actions.due()
        if now >= next_mem:
            mem.append((now - w0, srv.rss()))
            loads.append(os.getloadavg()[0])
            next_mem += 10.0
            print(f"  t = {now - w0:5.0f} s  RSS {mem[-1][1]:6.1f} MB  max lag {max_lag:.3f} s  "
                  f"overruns {sum(s.overruns for s in sessions)}  load {loads[-1]:.1f}", flush=True)
    mem.append((time.monotonic() - w0, srv.rss()))
    running = sum(s.state == "running" for s in sessions)
    overruns = sum(s.overruns for s in sessions)
    dropped = sum(sub.dropped for sub in subs)
    rates = [s.last_frame.rate for s in sessions if s.last_frame is not None]
    ended_early = [(s.run_id, s.reason) for s in sessions if s.state != "running"]
    _on_running(sessions, lambda s: s.stop())
    srv.consumer.stop.set()
    incomplete = []
    for s in sessions:  # every run ended in the store (stopped, or tripped) with all its rows
        info = srv.store.info(s.run_id)
        if info["n_rows"] != s.step_index + 1 or info["status"] == "running":
            incomplete.append((s.run_id, info["n_rows"], s.step_index + 1, info["status"]))
    srv.close()
    after = [m for t, m in mem if t >= 60.0]
    base = after[0] if after else mem[0][1]
    return {
        "sessions": n,
        "workers": workers,
        "minutes": minutes,
        "rss_mb": [[round(t, 1), round(m, 1)] for t, m in mem],
        "rss_growth_after_first_minute": (max(after) - base) / base if after else float("nan"),
        "overruns": overruns,
        "dropped": dropped,
        "rate_min_at_end": min(rates, default=float("nan")),
        "max_recording_lag_s": max_lag,
        "running_at_end": running,
        **actions.summary(),
        "load_average_min": min(loads, default=float("nan")),
        "load_average_max": max(loads, default=float("nan")),
        "ended_early": ended_early,
        "incomplete_runs": incomplete,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, nargs="+", default=None)
    ap.add_argument("--seconds", type=float, default=10.0, help="measurement window per N (s)")
    ap.add_argument("--workers", type=int, nargs="+", default=None,
                    help="worker processes of the server (0: sessions in the server process)")
    ap.add_argument("--processes", type=int, nargs="+", default=None,
                    help="older spelling: 1 = --workers 0, P >= 2 = --workers P")
    ap.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    ap.add_argument("--soak", type=float, default=None, metavar="MINUTES", help="the soak test")
    ap.add_argument("--profile", action="store_true", help="where the time of a chunk goes")
    a = ap.parse_args()
    ncpu = os.cpu_count() or 1
    if a.workers is not None:
        workers = a.workers
    elif a.processes is not None:
        workers = [0 if p <= 1 else p for p in a.processes]
    else:
        workers = [0, ncpu]
    print(f"{ncpu} CPUs; load average {os.getloadavg()[0]:.2f}")
    base = baseline()
    print(f"baseline (same run): the simulation alone costs {1e3 * base:.2f} ms CPU per simulated second")
    out: dict[str, Any] = {"cpus": ncpu, "load_average": os.getloadavg()[0], "baseline_cpu_per_sim_s": base}
    with tempfile.TemporaryDirectory() as d:
        if a.profile:
            out["profile"] = profile((a.sessions or [20])[0], workers, a.seconds, d)
        elif a.soak is not None:
            n = (a.sessions or [20])[0]
            w = workers[-1]
            print(f"soak: {n} sessions for {a.soak:g} min, {w} worker processes")
            r = _fresh(soak, n, a.soak, w, str(Path(d) / "soak.sqlite"))
            print(json.dumps({k: v for k, v in r.items() if k != "rss_mb"}, indent=1))
            out["soak"] = r
        else:
            rows = []
            print(f"window {a.seconds:g} s per row; target: rate 1.00 +- 0.02, >= 57 frames/s, lag <= 1 s, "
                  "close <= 1 s, no overrun, nothing missing")
            print(f"{'wrk':>3} {'N':>4} {'load':>5} {'rate min':>9} {'rate max':>9} {'CPU':>6} "
                  f"{'CPU/ses':>8} "
                  f"{'ovh':>5} {'fps':>6} {'fps min':>7} {'drop':>5} {'ovrn':>5} {'lag s':>6} "
                  f"{'RSS MB':>7} {'close s':>7}")
            for w in workers:
                for n in a.sessions or [1, 10, 20, 30, 50]:
                    m = measure(n, a.seconds, w, str(Path(d) / f"runs-{w}-{n}.sqlite"))
                    m["overhead_vs_baseline"] = m["cpu_per_session"] / base
                    m["met"] = met(m)
                    rows.append(m)
                    print(f"{w:>3} {n:>4} {m['load_average']:>5.1f} {m['rate_min']:>9.4f} "
                          f"{m['rate_max']:>9.4f} "
                          f"{100 * m['cpu_total']:>5.0f}% {100 * m['cpu_per_session']:>7.2f}% "
                          f"{m['overhead_vs_baseline']:>4.0f}x {m['fps_mean']:>6.1f} {m['fps_min']:>7.1f} "
                          f"{m['dropped']:>5d} {m['overruns']:>5d} {m['max_recording_lag_s']:>6.3f} "
                          f"{m['peak_rss_mb']:>7.0f} {m['max_close_s']:>7.3f}  "
                          f"{'met' if m['met'] else 'MISSED'}"
                          + (f" ({m['stopped']} stopped)" if m["stopped"] else "")
                          + (f" ({m['rows_missing']} rows missing)" if m["rows_missing"] else ""),
                          flush=True)
            out["rows"] = rows
    if a.json is not None:
        a.json.write_text(json.dumps(out, indent=1))
        print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
