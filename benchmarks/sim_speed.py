"""Speed of pendulab's engine against its peers, in one run.  Prints a table, writes JSON.

Workload (issue 3): IP02 SIP nonlinear (long pendulum, cart without the weight), LQR of thesis
eq. 11.38–11.39, α(0) = 0.1 rad, 10 s, states sampled at 1 kHz.  Peers: python-control's
``input_output_response`` (RK45, rtol 1e-6, t_eval at 1 kHz) and ``scipy.integrate.solve_ivp``
(RK45, rtol 1e-9) on a Python right-hand side.  Accuracy: max |x − x_ref| against DOP853 at
rtol = atol = 1e-12.  Also: a Monte Carlo batch of 1000 runs (±10 % on the pendulum and cart masses
Mp, Mc; every run integrated at 1 kHz, peak |x| over every step, final state and events kept, no
rows stored), three times; and the lab path (discrete controller at 1 ms with saturation,
quantization, noise and the velocity filter, advanced in chunks of 1/60 s), CPU time per simulated
second.  The first call's cost is reported twice: with this machine's caches (loading the compiled
kernel) and, in a subprocess with empty caches, cold (generating and compiling the plant's code).

The floor: a hand-specialized scalar numba loop of the same workload (the SIP's equations written
out with scalars, u = −K x, RK4, peak |x|) is timed in the same run, for one run and for the Monte
Carlo on as many threads as the engine uses, the two alternating (30 single runs and 5 Monte Carlo
batches each; best and median ratios printed).  It is a fair peer: for one run it returns what the
user gets from the engine — fresh arrays of t, x and u at every step (x is y here, and u the
command: no saturation in this workload, nor in the engine's run) — and for the Monte Carlo what
the batch keeps, the final state and peak |x| (no rows); the targets (issue 15) are the
engine's single run within 1.5× of it, its overhead around the compiled loop ≤ 0.5 ms (a
one-step simulate: set-up, one step, the Trajectory), and its Monte Carlo ≥ 2× the hand loop's
throughput.  Peak memory (max RSS) is reported: growing with the run count would be a leak.

Usage:  python benchmarks/sim_speed.py [--json out.json] [--runs 1000] [--no-cold]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

T0 = time.perf_counter()
import control  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from pendulab.control import StateFeedback  # noqa: E402
from pendulab.plants import get_plant  # noqa: E402
from pendulab.sim import NonIdealities, Simulator, simulate  # noqa: E402
from pendulab.sim import nonideal as ni  # noqa: E402
from pendulab.sim.batch import monte_carlo  # noqa: E402

THESIS_K = np.array([[-44.72, 200.80, -49.77, 27.38]])  # thesis eq. 11.39
T_FINAL, DT = 10.0, 1e-3
X0 = np.array([0.0, 0.1, 0.0, 0.0])


# -- the hand-specialized scalar loop (the floor a compiled loop can reach) ----------------------
# The SIP's equations M(α) q̈ = f written out with scalars, u = −K x, classical RK4 at dt, no
# signals, no non-idealities: what an engineer would write by hand for exactly this workload.  The
# coefficients d_0 … d_15 are the plant's parameter-only subexpressions (``derive``), so both loops
# integrate the same model; main() checks that they agree to 1e-9.


def _make_hand_run(record: bool):  # type: ignore[no-untyped-def]
    """The hand loop, with (one run: what the user gets) or without (Monte Carlo) the rows."""

    @njit(nogil=True, error_model="numpy")
    def hand_run(x0, K, d, dt, n, X, U):  # type: ignore[no-untyped-def]
        """One run: X[k], U[k] = state and input at step k (n + 1 rows, if recording); returns
        the final state and peak |x| (4,)."""
        x, a, v, w = x0[0], x0[1], x0[2], x0[3]
        k0, k1, k2, k3 = K[0], K[1], K[2], K[3]
        d0, d1, d2, d3, d4, d5, d6, d7 = d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7]
        pk = np.abs(x0)
        for k in range(n):
            # stage 1..4: (ẋ, α̇, ẍ, α̈) at (x, a, v, w) with u = −K x
            sx, sa, sv, sw = x, a, v, w
            acc_x, acc_a, acc_v, acc_w = 0.0, 0.0, 0.0, 0.0
            for st in range(4):
                u = -(k0 * sx + k1 * sa + k2 * sv + k3 * sw)
                if record and st == 0:
                    X[k, 0], X[k, 1], X[k, 2], X[k, 3] = x, a, v, w
                    U[k, 0] = u
                c0 = d1 * math.cos(sa)
                s1 = math.sin(sa)
                f0 = s1 * d1 * (sw * sw) + d3 * sv + d4 * u + d5 * sv
                f1 = s1 * d7 + d6 * sw
                l_ = c0 / d0
                a11 = d2 - l_ * c0
                b1 = f1 - l_ * f0
                aw = b1 / a11
                av = (f0 - c0 * aw) / d0
                wt = 1.0 if (st == 0 or st == 3) else 2.0
                acc_x += wt * sv
                acc_a += wt * sw
                acc_v += wt * av
                acc_w += wt * aw
                h = 0.5 * dt if st < 2 else dt
                if st < 3:
                    sx, sa, sv, sw = x + h * sv, a + h * sw, v + h * av, w + h * aw
            x += dt / 6.0 * acc_x
            a += dt / 6.0 * acc_a
            v += dt / 6.0 * acc_v
            w += dt / 6.0 * acc_w
            pk[0] = max(pk[0], abs(x))
            pk[1] = max(pk[1], abs(a))
            pk[2] = max(pk[2], abs(v))
            pk[3] = max(pk[3], abs(w))
        if record:
            X[n, 0], X[n, 1], X[n, 2], X[n, 3] = x, a, v, w
            U[n, 0] = -(k0 * x + k1 * a + k2 * v + k3 * w)
        return np.array([x, a, v, w]), pk

    return hand_run


hand_run = _make_hand_run(True)
_hand_final = _make_hand_run(False)
_NO_ROWS = np.empty((0, 4))


def hand_simulate(x0, K, d, dt, n):  # type: ignore[no-untyped-def]
    """One run as the user gets it: fresh arrays of t, x and u at every step (n + 1 rows)."""
    X = np.empty((n + 1, 4))
    U = np.empty((n + 1, 1))
    hand_run(x0, K, d, dt, n, X, U)
    return np.arange(n + 1) * dt, X, U


@njit(nogil=True, error_model="numpy")
def _hand_block(x0, K, D, dt, n, XF, PK, lo, hi):  # type: ignore[no-untyped-def]
    for i in range(lo, hi):
        XF[i], PK[i] = _hand_final(x0, K, D[i], dt, n, _NO_ROWS, _NO_ROWS)


def hand_monte_carlo(x0, K, D, dt, n, workers):  # type: ignore[no-untyped-def]
    """The hand loop over the rows of D (each run's coefficients), on ``workers`` threads."""
    m = D.shape[0]
    XF = np.empty((m, 4))
    PK = np.empty((m, 4))
    cuts = np.linspace(0, m, workers + 1).astype(int)
    with ThreadPoolExecutor(workers) as pool:
        list(pool.map(lambda j: _hand_block(x0, K, D, dt, n, XF, PK, cuts[j], cuts[j + 1]), range(workers)))
    return XF, PK


def interleaved(fa, fb, n):  # type: ignore[no-untyped-def]
    """Times of fa and fb called alternately n times each (so both see the same machine), and
    their last results."""
    ta, tb, ra, rb = [], [], None, None
    for _ in range(n):
        t = time.perf_counter()
        ra = fa()
        ta.append(time.perf_counter() - t)
        t = time.perf_counter()
        rb = fb()
        tb.append(time.perf_counter() - t)
    return np.array(ta), np.array(tb), ra, rb


def best_of(fn, n):  # type: ignore[no-untyped-def]
    ts = []
    out = None
    for _ in range(n):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out


COLD = """
import time
t = time.perf_counter()
import numpy as np
from pendulab.control import StateFeedback
from pendulab.plants import get_plant
from pendulab.sim import simulate
plant = get_plant("ip02-sip", preset="long")
simulate(plant, StateFeedback(np.array([[-44.72, 200.80, -49.77, 27.38]])), x0=[0, 0.1, 0, 0], t_final=1e-3)
print(time.perf_counter() - t)
"""


def cold_first_call() -> float:
    """Seconds from import to the first simulated step with empty numba and pendulab caches."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": f"{tmp}/numba", "PENDULAB_CACHE_DIR": f"{tmp}/codegen"}
        out = subprocess.run(
            [sys.executable, "-c", COLD], env=env, capture_output=True, text=True, check=True
        )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", default="benchmarks/sim_speed.json")
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--no-cold", action="store_true", help="skip the cold first-call measurement")
    args = ap.parse_args()
    plant = get_plant("ip02-sip", preset="long")
    lin = plant.linearize()
    # sign: pendulab uses u = −K x; pick the sign that makes A − B K Hurwitz
    signs = {s: np.linalg.eigvals(lin.A - lin.B @ (s * THESIS_K)).real.max() for s in (1.0, -1.0)}
    sign = min(signs, key=signs.get)  # type: ignore[arg-type]
    K = sign * THESIS_K
    t_eval = np.arange(round(T_FINAL / DT) + 1) * DT
    c = plant.compiled

    t_import = time.perf_counter() - T0
    t = time.perf_counter()
    law = StateFeedback(K)
    simulate(plant, law, x0=X0, t_final=DT)  # first call: loads/compiles the kernel
    t_warm = time.perf_counter() - t

    ref = simulate(plant, law, x0=X0, t_final=T_FINAL, method="reference")
    rows = []

    # the hand-specialized scalar loop: same model (the plant's derived coefficients), same K;
    # the two alternate, 30 runs each (an engine's first few runs after its first call are up to
    # 2x slower while the allocator and caches settle; the hand loop's are not)
    n_p0 = len(c.param_names)
    d_nom = np.ascontiguousarray(np.asarray(c.p)[n_p0:])
    Kv = np.ascontiguousarray(K[0])
    hand_simulate(X0, Kv, d_nom, DT, 1)  # compile
    te, th, tr, (_, X_hand, U_hand) = interleaved(
        lambda: simulate(plant, law, x0=X0, t_final=T_FINAL),
        lambda: hand_simulate(X0, Kv, d_nom, DT, round(T_FINAL / DT)),
        30,
    )
    t_ours, t_hand = float(te.min()), float(th.min())
    single_median_ratio = float(np.median(te) / np.median(th))
    rows.append(("pendulab RK4 (dt=1 ms)", t_ours, np.abs(tr.x - ref.x).max()))
    hand_err = float(max(np.abs(X_hand - tr.x).max(), np.abs(U_hand - tr.u).max()))
    rows.append(("hand-specialized scalar numba loop (the floor)", t_hand, np.abs(X_hand - ref.x).max()))
    t_over, _ = best_of(lambda: simulate(plant, law, x0=X0, t_final=DT), 20)

    def py_rhs(t, x):  # type: ignore[no-untyped-def]
        dx = np.empty(4)
        c.rhs(np.ascontiguousarray(x), np.ascontiguousarray(-K @ x), np.zeros(c.n_q), c.p, dx)
        return dx

    def f_io(t, x, u, params):  # type: ignore[no-untyped-def]
        return plant.rhs(x, u)

    sys_nl = control.nlsys(f_io, None, inputs=1, outputs=4, states=4, name="sip")
    ctrl = control.nlsys(None, lambda t, x, u, params: -K @ u, inputs=4, outputs=1, name="lqr")
    cl = control.interconnect(
        [sys_nl, ctrl],
        connections=[["sip.u[0]", "lqr.y[0]"], *[[f"lqr.u[{i}]", f"sip.y[{i}]"] for i in range(4)]],
        inplist=[],
        outlist=[f"sip.y[{i}]" for i in range(4)],
        states=4,
    )

    def run_ct():  # type: ignore[no-untyped-def]
        return control.input_output_response(
            cl, t_eval, 0, X0, solve_ivp_method="RK45", solve_ivp_kwargs={"rtol": 1e-6}, t_eval=t_eval
        )

    t_ct, r_ct = best_of(run_ct, 2)
    rows.append(
        ("control.input_output_response (RK45, rtol 1e-6)", t_ct, np.abs(r_ct.states.T - ref.x).max())
    )

    def run_si():  # type: ignore[no-untyped-def]
        return solve_ivp(py_rhs, (0, T_FINAL), X0, method="RK45", rtol=1e-9, atol=1e-12, t_eval=t_eval)

    t_si, r_si = best_of(run_si, 2)
    rows.append(("scipy solve_ivp RK45 rtol 1e-9, Python rhs", t_si, np.abs(r_si.y.T - ref.x).max()))

    # lab path: discrete law at 1 ms, saturation, encoders, noise, velocity filter; 1/60 s chunks
    chain = NonIdealities(
        saturation=ni.Saturation(10.0),
        quantization=ni.Quantization({"x_c": ni.encoder_step(4096, 0.01482), "alpha": ni.encoder_step(4096)}),
        noise=ni.Noise({"x_c": 1e-5, "alpha": 1e-4}),
        velocity_filter=ni.VelocityFilter(["x_c", "alpha"]),
    )
    lab_law = StateFeedback(K, sample_time=DT)
    sim = Simulator(plant, lab_law, x0=X0, nonideal=chain, seed=1)
    sim.advance(17)
    sim = Simulator(plant, lab_law, x0=X0, nonideal=chain, seed=1)
    steps = [17 if i % 3 else 16 for i in range(600)]  # 600 chunks of 1/60 s = 10 s
    # The lab steps a session in its own thread: its CPU is that thread's time (measured before
    # the parallel Monte Carlo, whose worker threads would otherwise be counted while they idle).
    cpu0 = time.thread_time()
    w0 = time.perf_counter()
    for n in steps:
        sim.advance(n)
    lab_cpu = (time.thread_time() - cpu0) / (sum(steps) * DT)
    lab_wall = (time.perf_counter() - w0) / (sum(steps) * DT)

    # Monte Carlo: 1000 runs, ±10 % on the masses; it and the hand loop's alternate, five times each
    dists = {"Mp": ("relative_uniform", 0.1, 0.0), "Mc": ("relative_uniform", 0.1, 0.0)}

    def engine_mc():  # type: ignore[no-untyped-def]
        return monte_carlo(
            plant, law, distributions=dists, n_runs=args.runs, t_final=T_FINAL, x0=X0, progress=False
        )

    mc = engine_mc()  # (a warm-up; its drawn parameters are every call's: the same seed)
    # the hand loop's Monte Carlo: the same drawn parameters, as many threads as the engine uses
    P = np.tile(np.asarray(c.p), (args.runs, 1))
    for name, vals in mc.params.items():
        P[:, c.param_names.index(name)] = vals
    for row in P:
        c.derive(row)
    D = np.ascontiguousarray(P[:, n_p0:])
    workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    hand_monte_carlo(X0, Kv, D[:2], DT, 10, workers)  # compile
    mc_times, hand_times, mc, (hxf, _) = interleaved(
        engine_mc, lambda: hand_monte_carlo(X0, Kv, D, DT, round(T_FINAL / DT), workers), 5
    )
    t_mc = float(mc_times.min())
    mc_rate = args.runs * T_FINAL / t_mc
    mc_rates = sorted(args.runs * T_FINAL / tt for tt in mc_times)
    hand_rate = args.runs * T_FINAL / float(hand_times.min())
    hand_rates = sorted(args.runs * T_FINAL / tt for tt in hand_times)
    mc_median_ratio = float(np.median(hand_times) / np.median(mc_times))
    mc_vs_hand = float(np.abs(hxf - mc.x_final).max())
    t_cold = None if args.no_cold else cold_first_call()

    print(f"IP02 SIP + LQR (u = -K x with K = {sign:+.0f} x thesis eq. 11.39), 10 s, states at 1 kHz")
    cold = "not measured" if t_cold is None else f"{t_cold:.1f} s (empty caches: generate and compile)"
    print(f"cores: {os.cpu_count()}; import {t_import:.2f} s; first call {t_warm:.2f} s; cold {cold}")
    print(f"{'method':52s} {'wall [s]':>10s} {'vs ours':>9s} {'max|dx| vs DOP853':>18s}")
    for name, tt, err in rows:
        print(f"{name:52s} {tt:10.4f} {tt / t_ours:8.1f}x {err:18.2e}")
    print(f"speed-up vs input_output_response: {t_ct / t_ours:.0f}x (target >= 150x)")
    print(
        f"single run vs the hand loop (30 each, alternating): best {t_ours / t_hand:.2f}x its time, "
        f"median {single_median_ratio:.2f}x (target <= 1.5x; the two agree to "
        f"{hand_err:.1e}); overhead around the loop (a one-step simulate): {t_over * 1e3:.3f} ms "
        "(target <= 0.5 ms)"
    )
    print(
        f"Monte Carlo {args.runs} runs x 10 s: best {t_mc:.2f} s wall = {mc_rate:,.0f} sim s/s, "
        f"five runs {', '.join(f'{r:,.0f}' for r in mc_rates)} (target >= 20,000);"
        f" within limits {mc.summary()['fraction_within_limits']:.3f}"
    )
    print(
        f"hand loop Monte Carlo on {workers} threads (alternating with the engine's): best "
        f"{hand_rate:,.0f} sim s/s, five runs {', '.join(f'{r:,.0f}' for r in hand_rates)}; engine / "
        f"hand = {mc_rate / hand_rate:.2f}x best, {mc_median_ratio:.2f}x median "
        f"(target >= 2x; final states agree to {mc_vs_hand:.1e})"
    )
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory (max RSS): {rss:.0f} MiB")
    print(
        f"lab path (1 ms discrete law + non-idealities, 1/60 s chunks): {lab_cpu * 1e3:.3f} ms CPU/sim s"
        f" ({lab_wall * 1e3:.3f} ms wall) (target <= 1 ms)"
    )
    out = {
        "workload": "ip02-sip long, LQR thesis eq. 11.39, alpha0=0.1 rad, 10 s, 1 kHz",
        "K_sign_vs_thesis": sign,
        "cores": os.cpu_count(),
        "import_s": t_import,
        "first_call_s": t_warm,
        "first_call_cold_s": t_cold,
        "single": [
            {"method": n, "wall_s": tt, "ratio_to_ours": tt / t_ours, "max_state_error": float(e)}
            for n, tt, e in rows
        ],
        "speedup_vs_input_output_response": t_ct / t_ours,
        "hand_loop": {
            "single_wall_s": t_hand,
            "single_ratio_engine_to_hand": t_ours / t_hand,
            "single_ratio_engine_to_hand_median": single_median_ratio,
            "single_runs_each": int(te.size),
            "single_max_state_difference": hand_err,
            "monte_carlo_sim_s_per_wall_s": hand_rate,
            "monte_carlo_sim_s_per_wall_s_all": hand_rates,
            "monte_carlo_threads": workers,
            "monte_carlo_ratio_engine_to_hand": mc_rate / hand_rate,
            "monte_carlo_ratio_engine_to_hand_median": mc_median_ratio,
            "monte_carlo_max_final_state_difference": mc_vs_hand,
        },
        "overhead_one_step_simulate_s": t_over,
        "peak_rss_mib": rss,
        "monte_carlo": {
            "runs": args.runs,
            "wall_s": t_mc,
            "sim_s_per_wall_s": mc_rate,
            "sim_s_per_wall_s_all": mc_rates,
            "summary": mc.summary(),
        },
        "lab_path_cpu_ms_per_sim_s": lab_cpu * 1e3,
        "lab_path_wall_ms_per_sim_s": lab_wall * 1e3,
        "accuracy_ok": all(e <= 1e-5 for _, _, e in rows) and math.isfinite(t_ours),
    }
    with open(args.json, "w") as fh:
        json.dump(out, fh, indent=2, default=str)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
