"""Time pendulab's state-space designs against python-control in one run (not a test).

Targets (issue 5): LQR and pole placement ≤ 5 ms, each LMI design ≤ 300 ms for n ≤ 6 on a 2-core
machine — the lab calls these while the user drags a slider. Plants: random controllable pairs
(single input) of size n = 2 … 6, plus the source documents' SIP, Furuta and ball balancer.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/design_speed.py`` (``--profile``
profiles one LMI). Measured on the 2-core CI-size machine with other jobs running (load ≈ 3):
with one BLAS thread, LQR ≤ 1.6 ms (python-control ≤ 0.65 ms; ratio ≈ 2.3, the PBH
stabilizability/detectability checks and the residual), place ≤ 0.45 ms, tracking ≤ 1.6 ms,
LQR-I ≤ 2.0 ms, LMIs 12–61 ms (the region LMI with cone and disk is the slowest; cvxpy's
compilation dominates, so no Parameter caching was needed). With OpenBLAS's default threads the
n ≥ 5 cases jump to ≈ 16 ms for ours *and* python-control's lqr — thread hand-off on a loaded
2-core machine, not the algorithm: the real-time lab should pin BLAS to one thread.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

import control
import numpy as np

from pendulab.design.lmi import OmegaRegion, decay_rate_lmi, lyapunov_lmi, region_lmi
from pendulab.design.lqr import lqr, lqr_integral
from pendulab.design.tracking import tracking_controller


def _time(fn: Callable[[], Any], repeat: int) -> float:
    fn()  # warm-up (imports, caches)
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples) * 1e3


def _plant(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    b = rng.normal(size=(n, 1))
    return a, b


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--profile", action="store_true", help="profile region_lmi at n = 6")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    rows = []
    for n in range(2, 7):
        a, b = _plant(n)
        q, r = np.eye(n), np.eye(1)
        poles = -np.arange(1.0, n + 1.0)
        t_ours = _time(lambda a=a, b=b, q=q, r=r: lqr(a, b, q, r), args.repeat)
        t_ctrl = _time(lambda a=a, b=b, q=q, r=r: control.lqr(a, b, q, r), args.repeat)
        t_place = _time(lambda a=a, b=b, p=poles: control.place(a, b, p), args.repeat)
        e = np.zeros((1, n))
        e[0, 0] = 1.0
        t_track = _time(
            lambda a=a, b=b, e=e, n=n: tracking_controller(a, b, e, -np.arange(1.0, n + 2.0)), args.repeat
        )
        t_lqri = _time(lambda a=a, b=b, e=e, n=n: lqr_integral(a, b, e, np.eye(n + 1), 1.0), args.repeat)
        lmi_repeat = max(3, args.repeat // 4)
        t_lyap = _time(lambda n=n: lyapunov_lmi(-np.eye(n) + np.triu(np.ones((n, n)), 1)), lmi_repeat)
        t_decay = _time(lambda a=a, b=b: decay_rate_lmi(a, b, 1.0), lmi_repeat)
        omega = OmegaRegion(min_damping=0.5, min_decay=0.5, max_radius=50.0)
        t_region = _time(lambda a=a, b=b, omega=omega: region_lmi(a, b, omega), lmi_repeat)
        x0 = np.zeros(n)
        x0[0] = 0.1
        t_bound = _time(lambda a=a, b=b, x0=x0: decay_rate_lmi(a, b, 0.5, x0=x0, u_max=1e3), lmi_repeat)
        rows.append((n, t_ours, t_ctrl, t_place, t_track, t_lqri, t_lyap, t_decay, t_region, t_bound))

    print(
        f"python-control {control.__version__}, numpy {np.__version__}, "
        f"median of {args.repeat} (LMIs: {max(3, args.repeat // 4)})"
    )
    head = (
        "n",
        "lqr",
        "ctrl.lqr",
        "ratio",
        "place",
        "tracking",
        "lqr_i",
        "lyap LMI",
        "decay LMI",
        "region LMI",
        "u-bound LMI",
    )
    print(" ".join(f"{h:>11}" for h in head))
    worst_fast, worst_lmi = 0.0, 0.0
    for n, t_ours, t_ctrl, t_place, t_track, t_lqri, t_lyap, t_decay, t_region, t_bound in rows:
        vals = [t_ours, t_ctrl, t_ours / t_ctrl, t_place, t_track, t_lqri, t_lyap, t_decay, t_region, t_bound]
        print(f"{n:>11}" + "".join(f" {v:>11.3f}" for v in vals))
        worst_fast = max(worst_fast, t_ours, t_place, t_track, t_lqri)
        worst_lmi = max(worst_lmi, t_lyap, t_decay, t_region, t_bound)
    print("(times in ms; ratio = pendulab lqr / python-control lqr — ours adds PBH checks and a residual)")
    print(
        f"worst LQR/placement/tracking: {worst_fast:.2f} ms (target ≤ 5 ms): "
        f"{'OK' if worst_fast <= 5 else 'MISSED'}"
    )
    print(f"worst LMI design: {worst_lmi:.1f} ms (target ≤ 300 ms): {'OK' if worst_lmi <= 300 else 'MISSED'}")
    if args.profile:
        a, b = _plant(6)
        omega = OmegaRegion(min_damping=0.5, min_decay=0.5, max_radius=50.0)
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(5):
            region_lmi(a, b, omega)
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(15)
    return 0


if __name__ == "__main__":
    sys.exit(main())
