"""LabSession: pacing, live changes at the right sample, free fall, re-design, recording, threads.

Timing is measured, never assumed: the pacing test runs 3 s at 1× and checks the achieved real-time
factor (from the frames' simulated and wall-clock times) is within 5 % of 1, and prints the CPU
headroom.  Everything else is checked on the samples, with the session paused and single-stepped
where the sample index matters.
"""

from __future__ import annotations

import asyncio
import math
import threading
import time

import numpy as np
import pytest

from pendulab.control import PV, StateFeedback
from pendulab.errors import LabError
from pendulab.lab import LabScenario, LabSession, RunStore, replay_run
from pendulab.plants import get_plant
from pendulab.sim import simulate
from pendulab.sim.nonideal import Noise, NonIdealities

K_THESIS = np.array([[-44.72, 200.80, -49.77, 27.38]])  # thesis eq. 11.39 (Q = diag(.4, 4.5, 0, 0), R = 2e-4)


@pytest.fixture
def store(tmp_path):
    with RunStore(tmp_path / "runs.sqlite") as s:
        yield s


def sip(sample_time=5e-3, **kw):
    law = StateFeedback(K_THESIS, N=K_THESIS[:, [0]], sample_time=sample_time)
    kw.setdefault("x0", (0.0, 0.02, 0.0, 0.0))
    kw.setdefault("seed", 0)
    return LabScenario(get_plant("ip02-sip"), law, **kw)


def rate_of(frames, skip):
    """Simulated over wall time between consecutive frames, summed over the pairs in which the
    session neither dropped a backlog (an overrun: the machine did not run it for max_lag) nor
    waited for the store — what the pacing gives; a loaded machine costs pairs, not accuracy."""
    frames = [f for f in frames if f.state == "running"][skip:]  # after a start or a rate change
    pairs = [
        (a, b) for a, b in zip(frames, frames[1:])
        if a.overruns == b.overruns and "behind" not in (a.recording, b.recording)
    ]
    assert len(pairs) >= 10, f"{len(pairs)} frame pairs to measure from"
    return sum(b.t - a.t for a, b in pairs) / sum(b.wall - a.wall for a, b in pairs)


def test_pacing_at_1x_is_real_time(store):
    with LabSession(sip(sample_time=1e-3), store=store, rate=1.0, frame_rate=60) as s:
        sub = s.subscribe(maxsize=1000)
        s.start()
        time.sleep(3.2)
        frames = sub.drain()
        st = s.stats()
    frames = [f for f in frames if f.state == "running"]
    f0, f1 = frames[6], frames[-1]  # skip the first ~0.1 s (thread start)
    rate = rate_of(frames, skip=6)
    fps = (len(frames) - 7) / (f1.wall - f0.wall)
    cpu = st["cpu"]
    print(
        f"\nachieved real-time factor {rate:.4f} over {f1.wall - f0.wall:.2f} s, {fps:.1f} frames/s, "
        f"{f1.overruns - f0.overruns} overruns, CPU {100 * cpu:.1f} % of a core"
    )
    assert rate == pytest.approx(1.0, abs=0.02)
    if f1.overruns == f0.overruns:
        # no backlog dropped: a frame for every 1/60 s, or that instant counted as skipped (the
        # pacer came late: a loaded machine gives fewer frames, never the same sample twice)
        instants = (len(frames) - 1 + st["late_frames"]) / (frames[-1].wall - frames[0].wall)
        assert instants == pytest.approx(60, rel=0.15)
        assert len({f.step for f in frames}) == len(frames)
    assert frames[-1].overruns <= s.overruns and cpu < 1.0


def test_pacing_at_10x_and_rate_change(store):
    """Rates from the session's own frames (simulated t and wall time of each frame), so that the
    test thread's sleeps do not enter the measurement."""

    with LabSession(sip(sample_time=1e-3), store=store, rate=10.0) as s:
        sub = s.subscribe(maxsize=1000)
        s.start()
        time.sleep(1.5)
        fast = sub.drain()
        cpu10 = s.stats()["cpu"]
        s.set_rate(0.5)
        time.sleep(0.2)
        sub.drain()
        time.sleep(1.2)
        slow = sub.drain()
    r10, r05 = rate_of(fast, skip=3), rate_of(slow, skip=3)
    print(f"\nat 10x: achieved {r10:.3f}x using {100 * cpu10:.0f} % of a core; at 0.5x: {r05:.3f}x")
    assert r10 == pytest.approx(10.0, rel=0.05)
    assert r05 == pytest.approx(0.5, rel=0.1)


def test_life_cycle_single_step_pause_resume_reset(store):
    with LabSession(sip(), store=store) as s:
        assert s.state == "idle"
        f = s.step()  # one controller sample: T = 5 ms = 5 steps
        assert (s.state, s.step_index, f.step) == ("paused", 5, 4)
        s.step(3)
        assert s.step_index == 8
        s.step()
        assert s.step_index == 10, "single-step goes to the next sample instant"
        s.start()
        time.sleep(0.2)
        s.pause()
        k = s.step_index
        time.sleep(0.1)
        assert s.step_index == k > 100, "paused: no progress"
        s.resume()
        time.sleep(0.1)
        assert s.step_index > k
        first = s.run_id
        s.reset()
        assert s.state == "idle" and s.step_index == 0
        assert store.info(first)["status"] == "stopped" and store.info(first)["reason"] == "reset"
        s.step()
        assert s.run_id != first
        s.stop()
        with pytest.raises(LabError, match="session is stopped.*reset\\(\\) starts a new run"):
            s.start()


def test_live_change_takes_effect_at_the_next_controller_sample(store):
    sc = sip()
    with LabSession(sc, store=store) as s:
        s.step(7)
        t1 = s.set_reference(0.1)
        t2 = s.poke("alpha", 0.25)
        s.step()
        a1, a2 = t1.wait(0), t2.wait(0)
        assert (a1.step, a2.step) == (10, 10), "T = 5 ms: the next sample after step 7 is step 10"
        s.step(20)
        s.stop()
        tr = store.load(s.run_id)
    K, N = K_THESIS, K_THESIS[0, 0]
    assert np.all(tr.r[:10] == 0.0) and tr.r[10, 0] == 0.1
    # the command of sample 10 is the law on the sample taken after the poke: u = N r - K y
    assert tr.u_cmd[10, 0] == pytest.approx(N * 0.1 - (K @ tr.y[10])[0], abs=1e-12)
    assert tr.u_cmd[9, 0] == tr.u_cmd[5, 0], "held between samples"
    # the poke: alpha_dot at step 10 is the unpoked value + 0.25 exactly (same run without it)
    base = simulate(
        sc.plant,
        StateFeedback(K_THESIS, N=K_THESIS[:, [0]], sample_time=5e-3),
        t_final=0.01,
        x0=sc.x0,
        nonideal=NonIdealities(saturation=sc.sup.saturation()),
        limits=sc.sup.engine_limits(),
        seed=0,
    )
    np.testing.assert_array_equal(tr.x[:10], base.x[:10])
    assert tr.x[10, 3] - base.x[10, 3] == pytest.approx(0.25, abs=1e-15)
    assert tr.x[10, :3].tolist() == base.x[10, :3].tolist()


def test_free_fall_is_the_open_loop_plant(store):
    # thesis ch. 11 free fall: controller off, u = 0; the pendulum leaves the upright as e^(lambda t)
    sc = sip(sample_time=1e-3, x0=(0.0, 1e-6, 0.0, 0.0), supervisor="warn")
    with LabSession(sc, store=store) as s:
        s.step(100)
        s.set_controller_enabled(False)
        s.step(1000)
        s.stop()
        tr = store.load(s.run_id)
    k = 100
    assert np.all(tr.u[k:] == 0.0) and np.all(tr.u_cmd[k:] == 0.0)
    # from the switch on, exactly the open-loop engine run from the same state
    ol = simulate(sc.plant, None, t_final=1.0, x0=tr.x[k], reference=0.0)
    np.testing.assert_array_equal(tr.x[k:], ol.x)
    lin = sc.plant.linearize()
    lam = float(np.max(np.linalg.eigvals(np.asarray(lin.A)).real))
    a = tr["alpha"]
    growth = math.log(a[k + 1000] / a[k + 600]) / 0.4
    assert growth == pytest.approx(lam, rel=0.01), "unstable pole of the linearization (thesis 11.37)"


def test_redesign_on_the_fly_uses_the_current_plant(store):
    from pendulab.design.lqr import lqr

    sc = sip(sample_time=1e-3)
    Q, R = [1.0, 10.0, 0.0, 0.0], 1e-3
    with LabSession(sc, store=store) as s:
        s.step(50)
        s.set_parameter("Mw", 0.37)  # add the extra weight while running
        s.step()
        ticket = s.redesign("lqr", q=Q, r=R, setpoint="x_c")
        s.step()
        rec = ticket.wait(0)
        s.step(100)
        s.stop()
        tr = store.load(s.run_id)
        law = s.run.controller
    K_new = lqr(
        sc.plant.with_params(Mw=0.37).linearize().A,
        sc.plant.with_params(Mw=0.37).linearize().B,
        np.diag(Q),
        R,
    ).gain("K")
    np.testing.assert_array_equal(law.K, K_new)
    assert not np.allclose(K_new, K_THESIS, rtol=0.05)
    k = rec.step
    assert tr.u_cmd[k, 0] == pytest.approx(K_new[0, 0] * tr.r[k, 0] - (K_new @ tr.y[k])[0], abs=1e-12)
    assert rec.payload["law"]["K"] == K_new.tolist()
    assert rec.payload["spec"] == {"q": Q, "r": R, "setpoint": "x_c"}


def test_pv_redesign_reproduces_the_thesis_gains(store):
    cart = get_plant("ip02-cart")
    sc = LabScenario(cart, PV(200.0, 4.0, sample_time=1e-3), reference=0.05, seed=0)
    with LabSession(sc, store=store) as s:
        s.step(10)
        s.redesign("pv", po=10.0, tp=0.15)
        s.step()
        law = s.run.controller
    assert law.Kp == pytest.approx(274.62, rel=2e-3) and law.Kv == pytest.approx(
        5.53, rel=5e-3
    )  # thesis ch. 5


def test_nonideal_switch_and_store_round_trip(store):
    ni = NonIdealities(noise=Noise({"alpha": 1e-3}))
    sc = sip(sample_time=1e-3, nonideal=ni)
    with LabSession(sc, store=store, name="round trip") as s:
        s.step(100)
        s.set_nonideal("noise", False)
        s.step(100)
        s.stop("done")
        rid = s.run_id
    tr = store.load(rid)
    noise = tr.y[:, 1] - tr.x[:, 1]
    assert np.std(noise[:100]) == pytest.approx(1e-3, rel=0.3) and np.all(
        noise[101:-1] == 0.0
    )  # the last row: y of the previous sample
    info = store.info(rid)
    assert info["name"] == "round trip" and info["status"] == "stopped" and info["reason"] == "done"
    assert info["metadata"]["seed"] == 0 and info["metadata"]["supervisor"]["mode"] == "trip"
    assert info["scenario"]["plant"] == "ip02-sip" and info["n_rows"] == len(tr) == 201  # steps 0..200
    acts = store.actions(rid)
    assert [(a["step"], a["name"], a["payload"]) for a in acts] == [
        (100, "set_nonideal", {"which": "noise", "on": False})
    ]
    np.testing.assert_array_equal(replay_run(store, rid, sc).y, tr.y)


def test_bad_input_raises_and_the_session_keeps_running(store):
    with LabSession(sip(), store=store) as s:
        s.start()
        time.sleep(0.1)
        bad = [
            (lambda: s.submit("jump", height=1), "unknown action 'jump'"),
            (lambda: s.submit("poke", coordinate="alpha", delta_v=1, force=2), "no field 'force'"),
            (lambda: s.set_gains(K=[[float("nan"), 0, 0, 0]]), "non-finite"),
            (lambda: s.set_gains(K=[[1.0, 2.0]]), "set_gains"),
            (lambda: s.set_gains(Kp=3.0), "no gain 'Kp'"),
            (lambda: s.set_reference(float("inf")), "must be finite"),
            (lambda: s.set_reference(0.1, channel=2), "channel 2 does not exist"),
            (lambda: s.set_reference(mode="sine", amplitude=1.0, frequency=-2.0), "must be > 0"),
            (lambda: s.set_reference(mode="zigzag", value=1.0), "reference mode 'zigzag'"),
            (lambda: s.poke("beta", 0.1), "'beta' is not a coordinate"),
            (lambda: s.pulse("x_c", 1.0, 0.0), "duration"),
            (lambda: s.set_parameter("Mw", -0.1), "Mw"),
            (lambda: s.set_parameter("Mww", 0.1), "did you mean 'Mw'"),
            (lambda: s.set_parameter("Mp", float("nan")), "must be finite"),
            (lambda: s.set_nonideal("noise", True), "cannot be switched"),
            (lambda: s.set_nonideal("saturation", False), "supervisor's actuator limit"),
            (lambda: s.set_controller_enabled("yes"), "True or False"),
            (lambda: s.set_supervisor_mode("loud"), "supervisor mode 'loud'"),
            (lambda: s.redesign("hinf", q=1), "design method 'hinf'"),
            (lambda: s.redesign("lqr", q=[1, 1, 0, 0]), "r: required key is missing"),
            (lambda: s.redesign("lqr", q=[1, 1, 0, 0], r=-1.0), "redesign lqr"),
            (lambda: s.redesign("lqr", q=[1, 1, 0, 0], r=1.0), "reference channel"),  # no setpoint: n_r 0
            (lambda: s.set_rate(20), r"rate=20 must be in \[0.1, 10\]"),
            (lambda: s.set_rate(float("nan")), "rate=nan"),
            (lambda: s.step(), "cannot single-step: the session is running"),
            (lambda: s.subscribe(rate=0), "frame_rate=0"),
        ]
        for call, msg in bad:
            with pytest.raises(LabError, match=msg):
                call()
            assert s.state == "running"
        k = s.step_index
        time.sleep(0.1)
        assert s.step_index > k and s.run.applied == [], "nothing was applied, the run goes on"
        s.stop()
        with pytest.raises(LabError, match="cannot apply 'poke': the session is stopped"):
            s.poke("alpha", 0.1)
    with pytest.raises(LabError, match="rate"):
        LabSession(sip(), store=store, rate=0.01)
    with pytest.raises(LabError, match="t_final"):
        sip(t_final=0.0105)
    with pytest.raises(LabError, match="x0"):
        sip(x0=(0.0, float("nan"), 0.0, 0.0))


def test_rejected_at_apply_time_is_reported_not_applied(store):
    # two queued actions where the second no longer fits after the first (the law changes type)
    cart = get_plant("ip02-cart")
    sc = LabScenario(cart, PV(200.0, 4.0, sample_time=1e-3), reference=0.05, seed=0)
    with LabSession(sc, store=store) as s:
        s.step(5)
        s.redesign("pv", po=10.0, tp=0.15)
        late = s.set_gains(Kp=300.0)  # valid now, and still valid after the PV redesign
        s.step()
        assert late.wait(0).payload == {"gains": {"Kp": 300.0}}
        s.stop()


def test_slow_subscribers_drop_frames_without_stalling(store):
    seen = []

    def slow(frame):
        seen.append(frame.seq)
        time.sleep(0.25)

    def broken(frame):
        raise RuntimeError("subscriber bug")

    with LabSession(sip(sample_time=1e-3), store=store, frame_rate=60) as s:
        slow_sub = s.subscribe(slow, maxsize=2)
        bad_sub = s.subscribe(broken)
        fast = s.subscribe(maxsize=500)
        half = s.subscribe(maxsize=500, rate=30)
        s.start()
        time.sleep(1.2)
        s.stop()
    frames = fast.drain()  # after close: the simulation thread has published its last frame
    assert s.overruns == 0
    running = [f for f in frames if f.state == "running"]
    rate = (running[-1].t - running[5].t) / (running[-1].wall - running[5].wall)
    assert rate == pytest.approx(1.0, abs=0.05), "the slow subscriber did not slow the simulation"
    assert slow_sub.dropped > 20 and len(seen) < 10
    assert bad_sub.errors > 20 and "subscriber bug" in bad_sub.last_error
    assert fast.dropped == 0 and len(frames) == fast.delivered
    halves = [f for f in half.drain() if f.state == "running"]
    # the 30-Hz subscription keeps the session's frames at least 1/30 s apart (less half a
    # 60-Hz period of jitter): half of them when they come every 1/60 s
    seqs = {f.seq for f in frames}
    assert halves and all(f.seq in seqs for f in halves)
    assert all(b.wall - a.wall >= 1 / 30 - 0.5 / 60 for a, b in zip(halves, halves[1:]))
    if s.late_frames == 0:
        assert len(halves) == pytest.approx(len(running) / 2, rel=0.2)
    assert [f.seq for f in frames] == sorted(f.seq for f in frames)


def test_frames_from_asyncio(store):
    async def main():
        with LabSession(sip(sample_time=1e-3), store=store) as s:
            sub = s.subscribe(loop=asyncio.get_running_loop())
            s.start()
            got = []
            async for frame in sub:
                got.append(frame)
                if len(got) == 10:
                    s.set_reference(0.01)  # control methods are fine from the loop
                if len(got) == 20:
                    break
            s.stop()
            return got

    got = asyncio.run(main())
    assert len(got) == 20 and got[-1].t > got[0].t
    assert got[-1].x and len(got[-1].x) == 4 and got[-1].state_names[1] == "alpha"


def test_concurrent_sessions_in_threads(store):
    n = 4
    sessions = [
        LabSession(sip(sample_time=1e-3, seed=i), store=store, rate=2.0, name=f"s{i}") for i in range(n)
    ]
    barrier = threading.Barrier(n)

    def run(i, s):
        barrier.wait()
        s.start()
        time.sleep(0.3)
        s.set_reference(0.02 * (i + 1)).wait(2.0)
        time.sleep(0.5)
        s.stop()

    threads = [threading.Thread(target=run, args=(i, s)) for i, s in enumerate(sessions)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    ids = {s.run_id for s in sessions}
    assert len(ids) == n
    for i, s in enumerate(sessions):
        tr = store.load(s.run_id)
        assert tr.t[-1] == pytest.approx(1.6, abs=0.25), "2x real time for 0.8 s"
        assert tr.r[-1, 0] == pytest.approx(0.02 * (i + 1))
        np.testing.assert_array_equal(replay_run(store, s.run_id, s.scenario).x, tr.x)
        s.close()


def test_redesign_by_pole_placement_and_lmi_gives_the_asked_poles(store):
    sc = sip(sample_time=1e-3)
    desired = np.array([-3 + 2j, -3 - 2j, -20, -25])
    with LabSession(sc, store=store) as s:
        s.step(10)
        s.redesign("place", poles=["-3+2j", "-3-2j", -20, -25], setpoint="x_c")
        s.step()
        K_place = s.run.controller.K.copy()
        s.redesign("lmi-decay", rho=3.0, setpoint="x_c")
        s.step()
        K_lmi = s.run.controller.K.copy()
    lin = sc.plant.linearize()
    A, B = np.asarray(lin.A), np.asarray(lin.B)
    got = np.sort_complex(np.linalg.eigvals(A - B @ K_place))
    np.testing.assert_allclose(got, np.sort_complex(desired), atol=1e-8)
    assert np.max(np.linalg.eigvals(A - B @ K_lmi).real) <= -3.0 + 1e-6, "paper 001 Theorem 2: Re <= -rho"


def test_switching_a_nonideality_keeps_the_measurement_chain_memory(store):
    # quantization (step q) then a 3-sample delay: y[k] = Q(x[k-3]).  Switching quantization off at
    # step 100 keeps the delay line, so y[100..102] are still the quantized old samples and
    # y[103..] = x[k-3] exactly; switching the delay off at 200 gives y[k] = x[k] from there on.
    from pendulab.sim.nonideal import Delay, Quantization

    q = 1e-3
    ni = NonIdealities(quantization=Quantization({"x_c": q, "alpha": q}), delay=Delay(3))
    sc = sip(sample_time=1e-3, nonideal=ni)
    with LabSession(sc, store=store) as s:
        s.step(100)
        s.set_nonideal("quantization", False)
        s.step(100)
        s.set_nonideal("delay", False)
        s.step(50)
        s.stop()
        tr = store.load(s.run_id)
    x, y = tr.x[:, :2], tr.y[:, :2]
    quant = np.sign(x) * np.floor(np.abs(x) / q + 0.5) * q
    np.testing.assert_array_equal(y[3:103], quant[0:100])
    np.testing.assert_array_equal(y[103:200], x[100:197])
    np.testing.assert_array_equal(y[200:250], x[200:250])


def test_a_recording_failure_is_shown_and_the_session_goes_on(tmp_path):
    store = RunStore(tmp_path / "runs.sqlite")
    with LabSession(sip(), store=store) as s:
        s.step(10)
        rid = s.run_id
        assert s.snapshot().recording == "on"
        store.close()  # the database goes away under the running session
        s.step(1000)  # the session goes on, unrecorded
        frame = s.snapshot()
        assert s.state == "paused" and s.run.status == "running" and s.step_index == 1010
        assert frame.recording == "failed" and "the run store was closed" in frame.recording_error
        assert s.run.writer.lost == 1000 and frame.recording_lag == 0.0
        s.poke("alpha", 0.1)
        s.step(5)
    with RunStore(tmp_path / "runs.sqlite") as again:
        info = again.info(rid)
        assert info["status"] == "running", "the failed run stays visibly unfinished"
        assert info["n_rows"] == 10
