"""Speed of maps: 200 × 200 grids of 5-s runs (issue 15, item 6: ≤ 10 s locally).  Prints, writes JSON.

Workloads, each a whole ``grid_map`` on the local executor (threads, one per core), wall time:

- **initial states** — the SIP + LQR region of attraction (examples/maps/sip_lqr_region_of_attraction
  .toml: α0 × α̇0, metrics stable and tripped): runs of one law, in long lanes of the batch kernel;
- **parameters** — the same scenario over Mp × Bp (stable, tripped);
- **gains** — the IP02 cart's PV law over Kp × Kv (examples/maps/pv_kp_kv.toml: overshoot, peak
  and settling time, every sample recorded): a law per point, in the lanes of the batch kernel,
  each point with its own automatic sub-steps.

Same-run baseline: ``monte_carlo`` of the SIP scenario (5-s runs, Mp ±10 %), simulated seconds per
wall second.  ``--points`` changes the grid's side (default 200); a grid smaller than 200 × 200 is
extrapolated to 40,000 runs at the same rate (marked "extrapolated").

Usage:  python benchmarks/map_speed.py [--json out.json] [--points 200] [--gain-points 200]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    from pendulab.scenario import build, load_scenario
    from pendulab.sim.batch import monte_carlo
    from pendulab.study.grid import parse_axis
    from pendulab.study.maps import grid_map

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default="benchmarks/map_speed.json")
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--gain-points", type=int, default=200)
    args = ap.parse_args()
    n, g = args.points, args.gain_points

    def built(name: str) -> tuple[Any, dict[str, Any]]:
        b = build(load_scenario(ROOT / "examples" / name))
        return b, {k: v for k, v in b.simulator_kwargs.items() if k != "seed"}

    sip, sip_kw = built("thesis_sip_lqr.toml")
    pv, pv_kw = built("thesis_pv_position_step.toml")
    # warm-up: load the kernels
    grid_map(sip.plant, sip.controller, x=parse_axis("x0:alpha=-0.1:0.1:4"),
             y=parse_axis("x0:alpha_dot=-1:1:4"), t_final=0.1, metrics=("tripped",), progress=False, **sip_kw)
    grid_map(pv.plant, pv.controller, x=parse_axis("gain:Kp=100:200:2"), y=parse_axis("gain:Kv=2:3:2"),
             t_final=0.1, metrics=("overshoot",), progress=False, **pv_kw)
    t = time.perf_counter()
    mc = monte_carlo(sip.plant, sip.controller, distributions={"Mp": ("relative_uniform", 0.1, 0.0)},
                     n_runs=2000, t_final=5.0, **sip_kw)
    base = 2000 * 5.0 / (time.perf_counter() - t)
    del mc
    cases = {
        "initial states (SIP LQR, α0 × α̇0)": (sip, sip_kw, f"x0:alpha=-0.45:0.45:{n}",
                                               f"x0:alpha_dot=-4:4:{n}", ("stable", "tripped"), 5.0, n),
        "parameters (SIP LQR, Mp × Bp)": (sip, sip_kw, f"param:Mp=0.15:0.35:{n}", f"param:Bp=0.001:0.01:{n}",
                                          ("stable", "tripped"), 5.0, n),
        "gains (cart PV, Kp × Kv)": (pv, pv_kw, f"gain:Kp=50:600:{g}", f"gain:Kv=1:15:{g}",
                                     ("overshoot", "peak_time", "settling_time"), 5.0, g),
    }
    rows: dict[str, dict[str, Any]] = {}
    print(f"load average {os.getloadavg()[0]:.1f}; baseline monte_carlo (SIP, 5-s runs): {base:,.0f} sim-s/s")
    print(f"{'map':<36} {'grid':>9} {'wall (s)':>9} {'sim-s/s':>9} {'200×200 (s)':>12} {'vs MC':>6}")
    for name, (b, kw, xs, ys, metrics, T, side) in cases.items():
        t = time.perf_counter()
        grid_map(b.plant, b.controller, x=parse_axis(xs), y=parse_axis(ys), t_final=T, metrics=metrics,
                 progress=False, **kw)
        wall = time.perf_counter() - t
        rate = side * side * T / wall
        full = 40_000 * T / rate
        rows[name] = {"grid": [side, side], "t_final": T, "wall_s": wall, "sim_s_per_s": rate,
                      "grid_200x200_s": full, "extrapolated": side != 200, "vs_monte_carlo": rate / base}
        print(f"{name:<36} {f'{side}×{side}':>9} {wall:9.2f} {rate:9,.0f} {full:12.1f}"
              f"{'*' if side != 200 else ' '}{rate / base:6.2f}")
    print("* extrapolated from the smaller grid at the same rate")
    with open(args.json, "w") as fh:
        json.dump({"load_average": os.getloadavg(), "baseline_monte_carlo_sim_s_per_s": base, "maps": rows},
                  fh, indent=2)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
