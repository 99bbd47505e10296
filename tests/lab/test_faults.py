"""The lab under faults: kill -9 at full load, a full or read-only store, a file that is not a run
store, a diverging plant, a subscriber that never reads — each affects only what it must.

A real small file system (tmpfs) and a real read-only mount are used where this process may mount
(root with the capability, as on CI); the same faults are also simulated portably (SQLite's page
limit through ``RunStore(max_bytes=...)``, a read-only folder by permissions for a non-root user).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from labkit import sip, until

from pendulab.errors import LabError
from pendulab.lab import LabSession, RunStore


@contextlib.contextmanager
def tmpfs(where: Path, size: str):
    """A small tmpfs mounted at ``where`` (skip where this process may not mount)."""
    where.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small file system needs root")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


# -- a full store ---------------------------------------------------------------------------------
def _fill(store_full: RunStore, other: RunStore) -> None:
    """Two sessions on a store that fills up, one on another store: the full one's runs stop
    recording with the reason, every session goes on."""
    full = [LabSession(sip(seed=i), store=store_full, rate=10.0) for i in range(2)]
    fine = LabSession(sip(seed=9), store=other, rate=10.0)
    for s in (*full, fine):
        s.start()
    until(lambda: all(s.snapshot().recording == "failed" for s in full), "the full store fails")
    for s in full:
        f = s.snapshot()
        assert "full" in f.recording_error, f.recording_error
        assert s.state == "running" and f.recording_lag == 0.0
    t_fail = [s.t for s in full]
    until(lambda: all(s.t > t + 1.0 for s, t in zip(full, t_fail)), "the sessions go on")
    ids = [s.run_id for s in full]
    for s in full:
        s.poke("alpha", 0.1).wait(10)  # still accepts actions
        s.close()
    # recording (on a loaded machine its writer may be a moment "behind": no loss, it catches up)
    assert fine.snapshot().recording in ("on", "behind")
    fine.stop()
    assert len(other.load(fine.run_id)) == fine.step_index + 1, "the other store is unaffected"
    fine.close()
    for rid in ids:  # what was committed before the store filled up stays readable
        tr = store_full.load(rid)
        assert len(tr) > 0
        np.testing.assert_array_equal(tr.t, np.arange(len(tr)) * 1e-3)


def test_a_store_at_its_size_limit_stops_recording_and_the_sessions_go_on(tmp_path):
    with RunStore(tmp_path / "full.sqlite", max_bytes=400_000) as st:
        with RunStore(tmp_path / "b.sqlite") as other:
            _fill(st, other)


def test_a_full_file_system_stops_recording_and_the_sessions_go_on(tmp_path):
    with tmpfs(tmp_path / "small", "600k") as d:
        with RunStore(d / "runs.sqlite") as st, RunStore(tmp_path / "b.sqlite") as other:
            _fill(st, other)


def test_max_bytes_is_checked(tmp_path):
    for bad in (0, 100, -5, 1.5e6, True):
        with pytest.raises(LabError, match="max_bytes"):
            RunStore(tmp_path / "x.sqlite", max_bytes=bad)


# -- a read-only store ------------------------------------------------------------------------------
@contextlib.contextmanager
def read_only_folder(tmp_path: Path):
    """A folder holding a run store with one run, then made read-only."""
    if os.geteuid() == 0:
        with tmpfs(tmp_path / "ro", "4m") as d:
            with RunStore(d / "runs.sqlite") as st, LabSession(sip(), store=st) as s:
                s.step(50)
                s.stop()
            r = subprocess.run(["mount", "-o", "remount,ro", str(d)], capture_output=True, text=True)
            if r.returncode != 0:
                pytest.skip(f"cannot remount read-only: {r.stderr.strip()}")
            yield d
    else:
        d = tmp_path / "ro"
        d.mkdir()
        with RunStore(d / "runs.sqlite") as st, LabSession(sip(), store=st) as s:
            s.step(50)
            s.stop()
        for p in d.iterdir():
            p.chmod(0o444)
        d.chmod(0o555)
        try:
            yield d
        finally:
            d.chmod(0o755)


def test_a_read_only_store_is_read_and_sessions_run_unrecorded(tmp_path):
    with read_only_folder(tmp_path) as d:
        with RunStore(d / "runs.sqlite") as st:
            assert st.read_only is not None and "cannot be written" in st.read_only
            (old,) = st.runs()
            assert len(st.load(old.id)) == 51, "its runs can be read"
            with LabSession(sip(), store=st, rate=10.0) as s:
                s.start()
                until(lambda: s.t > 0.5, "the session runs")
                f = s.snapshot()
                assert f.recording == "failed" and "cannot be written" in f.recording_error
                assert s.state == "running" and s.run_id is None
            with pytest.raises(LabError, match="cannot be written"):
                st.create(plant="p", layout=None, dt=1e-3)
        with pytest.raises(LabError, match="cannot open the run store"):
            RunStore(d / "new.sqlite")


# -- files that are not run stores ------------------------------------------------------------------
def _digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_files_that_are_not_run_stores_are_refused_and_left_alone(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("these are not the runs you are looking for\n" * 100)
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as c:
        c.execute("CREATE TABLE customers (id INTEGER, name TEXT)")
        c.execute("INSERT INTO customers VALUES (1, 'Ada')")
    c.close()
    app = tmp_path / "app.sqlite"
    with sqlite3.connect(app) as c:
        c.execute("PRAGMA application_id = 1234")
        c.execute("CREATE TABLE t (x)")
    c.close()
    cases = [
        (text, "not an SQLite database"),
        (other, "not a pendulab run store \\(its tables: customers"),
        (app, "another program \\(application_id 0x4d2\\)"),
    ]
    for path, msg in cases:
        before = _digest(path)
        with pytest.raises(LabError, match=msg):
            RunStore(path)
        assert _digest(path) == before, f"{path.name} was changed"


def test_a_damaged_store_is_a_clear_error(tmp_path):
    path = tmp_path / "runs.sqlite"
    with RunStore(path) as st, LabSession(sip(), store=st) as s:
        s.step(3000)
        s.stop()
    data = bytearray(path.read_bytes())
    assert len(data) > 8192
    data[100:4096] = os.urandom(3996)  # the schema page: SQLite cannot read the file any more
    path.write_bytes(bytes(data))
    with pytest.raises(LabError, match="damaged|not a pendulab run store|not an SQLite database"):
        st2 = RunStore(path)
        st2.load(st2.runs()[0].id)


# -- a diverging plant --------------------------------------------------------------------------------
def test_a_diverging_session_stops_alone_with_an_event(tmp_path):
    with RunStore(tmp_path / "runs.sqlite") as st:
        # u = +300 x_c without saturation: the cart runs away and the state overflows in ~0.8 s
        bad = LabSession(sip(K=np.array([[-300.0, 0, 0, 0]]), x0=(0.01, 0, 0, 0), supervisor=None),
                         store=st, rate=5.0)
        good = [LabSession(sip(seed=i), store=st, rate=5.0) for i in range(3)]
        sub = bad.subscribe(maxsize=1000)
        for s in (bad, *good):
            s.start()
        assert bad.wait(60) == "stopped"
        assert bad.run.status == "non-finite" and "diverged" in bad.reason
        events = [e for f in sub.drain() for e in f.events]
        assert any(e.kind == "non-finite" for e in events)
        t_bad = [s.t for s in good]
        until(lambda: all(s.t > t + 0.5 for s, t in zip(good, t_bad)), "the others go on")
        assert all(s.state == "running" for s in good)
        rid = bad.run_id
        for s in (bad, *good):
            s.close()
        info = st.info(rid)
        assert info["status"] == "non-finite" and "diverged" in info["reason"]
        tr = st.load(rid)
        assert np.all(np.isfinite(tr.x[:-1])), "the rows before the divergence are all there"
        assert any(e.kind == "non-finite" for e in tr.events)


# -- a subscriber that never reads --------------------------------------------------------------------
def test_a_subscriber_that_never_reads_loses_frames_counted_and_nothing_else(tmp_path):
    with RunStore(tmp_path / "runs.sqlite") as st, LabSession(sip(), store=st, rate=2.0) as s:
        stuck = s.subscribe(maxsize=4)
        reader = s.subscribe(maxsize=10_000)
        s.start()
        until(lambda: s.t > 2.0, "two simulated seconds")
        s.pause()
        assert stuck.dropped > 0 and len(stuck.drain()) == 4
        assert stuck.delivered == stuck.dropped + 4
        frames = reader.drain()
        assert reader.dropped == 0 and len(frames) == reader.delivered
        assert [f.seq for f in frames] == list(range(frames[0].seq, frames[0].seq + len(frames)))
        assert s.overruns == 0


def test_a_callback_that_blocks_does_not_hold_the_session_or_its_close(tmp_path):
    import threading

    hold = threading.Event()
    with RunStore(tmp_path / "runs.sqlite") as st:
        s = LabSession(sip(), store=st, rate=5.0)
        sub = s.subscribe(lambda f: hold.wait(), maxsize=2)
        s.start()
        until(lambda: s.t > 1.0 and sub.dropped > 10, "frames are dropped for the blocked callback")
        t0 = time.monotonic()
        s.close()
        assert time.monotonic() - t0 < 5.0  # a deadline for a broken close, not a timing claim
        hold.set()
        assert len(st.load(s.run_id)) == s.step_index + 1


# -- kill -9 at full load -----------------------------------------------------------------------------
CHILD = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from pendulab.control import StateFeedback
    from pendulab.lab import LabScenario, LabSession, RunStore
    from pendulab.plants import get_plant
    from pendulab.sim.nonideal import NonIdealities, Quantization

    n = int(sys.argv[2])
    K = np.array([[-44.72, 200.80, -49.77, 27.38]])
    store = RunStore(sys.argv[1])
    ni = NonIdealities(quantization=Quantization({"x_c": 2.27e-5, "alpha": 1.53e-3}))
    sessions = []
    for i in range(n):
        law = StateFeedback(K, N=K[:, [0]], sample_time=1e-3)
        sc = LabScenario(get_plant("ip02-sip"), law, x0=(0.0, 0.02, 0.0, 0.0), nonideal=ni, seed=i)
        sessions.append(LabSession(sc, store=store, name=f"s{i}"))
    subs = [s.subscribe(maxsize=8) for s in sessions]
    for s in sessions:
        s.start()
    while True:
        for sub in subs:
            sub.drain()
        print(" ".join(f"{s.run_id}:{s.step_index}" for s in sessions), flush=True)
        time.sleep(0.02)
    """
)


def test_kill_9_at_full_load_leaves_every_run_readable_losing_at_most_a_second(tmp_path):
    path = tmp_path / "runs.sqlite"
    n = 50
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path), str(n)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout is not None
    steps: dict[int, int] = {}
    end = time.monotonic() + 180
    try:
        while time.monotonic() < end:
            line = proc.stdout.readline()
            if not line:
                break
            steps = {int(a): int(b) for a, b in (p.split(":") for p in line.split())}
            if len(steps) == n and min(steps.values()) >= 3000:  # every session ≥ 3 s in
                break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert len(steps) == n and min(steps.values()) >= 3000, steps
    with RunStore(path) as st:
        runs = {r.id: r for r in st.runs()}
        assert set(runs) == set(steps)
        for rid, k in steps.items():
            assert runs[rid].status == "running"  # it never closed
            tr = st.load(rid)
            assert k - len(tr) <= 1000, f"run {rid}: {k} steps simulated, {len(tr)} rows kept"
            np.testing.assert_array_equal(tr.t, np.arange(len(tr)) * 1e-3)
            assert np.all(np.isfinite(tr.x))
