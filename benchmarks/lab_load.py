"""N concurrent lab sessions at 1 kHz and 1× real time: achieved rate and CPU per session (not a test).

Target (issue 7): ≥ 20 concurrent sessions at a real-time factor of 1.00 ± 0.02, frames at 60 Hz,
on a 2-core machine.  Each session is the thesis's inverted pendulum (ip02-sip, LQR of eq. 11.39 at
T = dt = 1 ms, quantized encoders, supervisor on), recorded at full rate into one shared RunStore,
with one frame subscriber; one consumer thread per process drains every subscription at 60 Hz, as a
websocket server would.  A poke every second keeps the pendulum moving.

Per N it prints: the achieved real-time factor of the slowest and the mean session over the
measurement window (Δt_sim / Δt_wall), the CPU time per session (fraction of one core, from the
process CPU clock), the frames received per session per second, dropped frames and overruns.

Sessions in one process share the interpreter lock (the compiled engine loop does not release it),
so one process uses at most one core; ``--processes 2`` spreads the sessions over two processes to
use both cores of the target machine.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/lab_load.py [--seconds 5] [--processes 1 2]``

Measured on the 2-core CI-size machine shared with other jobs (load average 1.9, 8 s windows):
one process, N = 1/5/10/20/30 sessions: slowest session 1.0000/1.0000/0.9998/0.9997/0.9996,
fastest ≤ 1.0021, CPU 5.6/3.3/2.4/2.0/2.4 % of a core per session, 60.0 frames/s each, no frame
dropped, no overrun — the target (≥ 20 sessions at 1.00 ± 0.02, 60 Hz) is met with 30 sessions in
one process at 73 % of one core.  Two processes: the same within 0.002.  At load average 4–5 from
other jobs, 30 sessions showed a few overruns (a session more than 0.25 s behind drops the backlog).
"""

from __future__ import annotations

import argparse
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


def _sessions(n: int, store_path: str, seed0: int) -> tuple[list[Any], Any]:
    from pendulab.control import StateFeedback
    from pendulab.lab import LabScenario, LabSession, RunStore
    from pendulab.plants import get_plant
    from pendulab.sim.nonideal import NonIdealities, Quantization

    store = RunStore(store_path)
    plant = get_plant("ip02-sip")
    K = np.array(K_THESIS)
    ni = NonIdealities(quantization=Quantization({"x_c": 2.27e-5, "alpha": 1.53e-3}))
    out = []
    for i in range(n):
        law = StateFeedback(K, N=K[:, [0]], sample_time=1e-3)
        sc = LabScenario(plant, law, x0=(0.0, 0.02, 0.0, 0.0), nonideal=ni, seed=seed0 + i)
        out.append(LabSession(sc, store=store, rate=1.0, frame_rate=60.0, name=f"load-{seed0 + i}"))
    return out, store


def _run_group(n: int, seconds: float, store_path: str, seed0: int, start_at: float = 0.0) -> dict[str, Any]:
    """Run n sessions in this process from wall time ``start_at``; returns per-session measurements."""
    sessions, store = _sessions(n, store_path, seed0)
    late = time.time() - start_at
    if start_at and late > 0:
        print(f"  (process with {n} sessions ready {late:.1f} s after the common start)", flush=True)
    time.sleep(max(0.0, start_at - time.time()))
    subs = [s.subscribe(maxsize=16) for s in sessions]
    received = [0] * n
    stop = threading.Event()

    def consumer() -> None:
        while not stop.is_set():
            t0 = time.monotonic()
            for i, sub in enumerate(subs):
                received[i] += len(sub.drain())
            stop.wait(max(0.0, 1 / 60 - (time.monotonic() - t0)))

    th = threading.Thread(target=consumer, daemon=True)
    th.start()
    for s in sessions:
        s.start()
    time.sleep(2.0)  # warm-up: threads started, first store transactions
    w0, c0 = time.monotonic(), time.process_time()
    t0 = [s.t for s in sessions]
    r0 = list(received)
    d0 = [sub.dropped for sub in subs]
    o0 = [s.overruns for s in sessions]
    next_poke = w0 + 1.0
    while time.monotonic() < w0 + seconds:
        time.sleep(max(0.0, min(next_poke, w0 + seconds) - time.monotonic()))
        if time.monotonic() >= next_poke:
            for s in sessions:
                s.poke("alpha", 0.2)
            next_poke += 1.0
    w1, c1 = time.monotonic(), time.process_time()
    t1 = [s.t for s in sessions]
    states = [s.state for s in sessions]
    rates = [(b - a) / (w1 - w0) for a, b in zip(t0, t1)]
    out = {
        "rates": rates,
        "cpu": (c1 - c0) / (w1 - w0),
        "frames": [(received[i] - r0[i]) / (w1 - w0) for i in range(n)],
        "dropped": sum(sub.dropped - d for sub, d in zip(subs, d0)),
        "overruns": sum(s.overruns - o for s, o in zip(sessions, o0)),
        "stopped": sum(st != "running" for st in states),
    }
    stop.set()
    for s in sessions:
        s.close()
    store.close()
    return out


def _child(args: tuple[int, float, str, int, float]) -> dict[str, Any]:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    return _run_group(*args)


def measure(n: int, seconds: float, processes: int, store_path: str) -> dict[str, Any]:
    if processes == 1:
        parts = [_run_group(n, seconds, store_path, 0)]
    else:
        shares = [n // processes + (1 if i < n % processes else 0) for i in range(processes)]
        ctx = mp.get_context("spawn")
        with ctx.Pool(processes) as pool:
            # every process starts its sessions at the same wall time, after all have set up
            start_at = time.time() + 8.0 + 0.3 * n
            jobs = [(k, seconds, store_path, 1000 * i, start_at) for i, k in enumerate(shares) if k]
            parts = pool.map(_child, jobs)
    rates = [r for p in parts for r in p["rates"]]
    frames = [f for p in parts for f in p["frames"]]
    return {
        "n": n,
        "min_rate": min(rates),
        "max_rate": max(rates),
        "cpu_per_session": sum(p["cpu"] for p in parts) / n,
        "cpu_total": sum(p["cpu"] for p in parts),
        "fps": statistics.fmean(frames),
        "dropped": sum(p["dropped"] for p in parts),
        "overruns": sum(p["overruns"] for p in parts),
        "stopped": sum(p["stopped"] for p in parts),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, nargs="+", default=[1, 5, 10, 20, 30])
    ap.add_argument("--seconds", type=float, default=5.0, help="measurement window per N (s)")
    ap.add_argument("--processes", type=int, nargs="+", default=[1, 2])
    a = ap.parse_args()
    print(f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.2f}; window {a.seconds:g} s per row")
    with tempfile.TemporaryDirectory() as d:
        for procs in a.processes:
            print(f"\n{procs} process(es)")
            print(f"{'N':>4} {'min rate':>9} {'max rate':>9} {'CPU/session':>12} {'CPU total':>10} "
                  f"{'frames/s':>9} {'dropped':>8} {'overruns':>9}  target 1.00 +- 0.02")
            for n in a.sessions:
                path = str(Path(d) / f"runs-{procs}-{n}.sqlite")
                m = measure(n, a.seconds, procs, path)
                worst = max(abs(m["min_rate"] - 1.0), abs(m["max_rate"] - 1.0))
                ok = worst <= 0.02 and m["stopped"] == 0
                cols = (
                    f"{n:>4} {m['min_rate']:>9.4f} {m['max_rate']:>9.4f} "
                    f"{100 * m['cpu_per_session']:>11.1f}% "
                    f"{100 * m['cpu_total']:>9.0f}% {m['fps']:>9.1f} {m['dropped']:>8d} {m['overruns']:>9d}"
                )
                stopped = f" ({m['stopped']} stopped)" if m["stopped"] else ""
                print(f"{cols}  {'met' if ok else 'MISSED'}{stopped}")

if __name__ == "__main__":
    main()
