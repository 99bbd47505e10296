"""``pendulab sweep SCENARIO.toml --samples N --vary NAME=SPEC ... [--seed S] [--executor local|dask]
[--scheduler ADDRESS] [--out runs.parquet] [--json]``.

A Monte Carlo study (:func:`pendulab.study.sweep`): the scenario's controller is designed once on
the nominal plant, then N runs draw the varied plant parameters — how robust is the design to the
rig's uncertain masses and frictions?  The runs go in blocks to this machine's cores or to a Dask
cluster (the same numbers either way); a progress bar goes to stderr on a terminal.
"""

from __future__ import annotations

import argparse
import math
import re
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import PendulabError, did_you_mean
from .common import add_progress_arguments, preparing, print_json, progress_of

HELP = """examples:
  pendulab sweep examples/thesis_sip_lqr.toml --samples 200 --vary Mp=±10% --vary Beq=±20%
  pendulab sweep examples/furuta_lqri_step.toml --samples 100 --vary m2=0.10:0.15 --seed 1 --json
  pendulab sweep examples/slides_dc_motor_integral_b10.toml --samples 50 --vary "b=N(1.0,0.2)"
  pendulab sweep examples/thesis_sip_lqr.toml --samples 2000 --vary Mp=±10% --out sip.parquet

On Dask: add --executor dask (a LocalCluster of --workers N processes on this machine), or
--executor dask --scheduler tcp://HOST:8786 (a running cluster; see docs/scaling.md).

--vary NAME=SPEC draws the plant parameter NAME for every run:
  ±10%        nominal·(1 + U(−0.1, 0.1))     (also +-10%)
  ±0.01       nominal + U(−0.01, 0.01)       (same unit as the parameter)
  0.2:0.3     U(0.2, 0.3)
  N(m,s)      normal with mean m and standard deviation s
"""

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="Monte Carlo batch of a scenario over plant-parameter distributions",
        description="Run a scenario N times with plant parameters drawn from distributions (the "
        "controller designed once on the nominal plant) and summarize the outcomes.",
        epilog=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", metavar="SCENARIO.toml", help="scenario file")
    p.add_argument("--samples", type=int, required=True, metavar="N", help="number of runs (≥ 1)")
    p.add_argument("--vary", action="append", metavar="NAME=SPEC", help="parameter distribution (repeatable)")
    p.add_argument(
        "--seed", type=int, help="seed of the draws and the noise (default: the scenario's, else 0)"
    )
    p.add_argument("--duration", type=float, metavar="T", help="run for T seconds instead of the scenario's")
    add_progress_arguments(p)
    add_executor_arguments(p)
    p.add_argument("--out", metavar="FILE.parquet",
                   help="write one row per run (drawn parameters, status, final and peak |state|) to Parquet")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run)


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """--executor, --scheduler, --workers, --block (shared by sweep and map)."""
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="where the blocks of runs go: this machine's cores (local, default) or Dask")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask scheduler (tcp://host:8786); default: a LocalCluster on this machine")
    p.add_argument("--workers", type=int, metavar="N",
                   help="threads (local) or LocalCluster worker processes (dask); default one per core")
    p.add_argument("--block", type=int, metavar="N",
                   help="runs per block (task); default: about four blocks per worker")


def open_executor(args: argparse.Namespace) -> Any:
    """The executor the arguments name (checked before anything runs)."""
    from ..study import executor

    if args.scheduler is not None and args.executor != "dask":
        raise PendulabError("--scheduler needs --executor dask")
    if args.workers is not None and args.workers < 1:
        raise PendulabError(f"--workers {args.workers}: must be an integer >= 1")
    if args.block is not None and args.block < 1:
        raise PendulabError(f"--block {args.block}: must be an integer >= 1")
    return executor(args.executor, address=args.scheduler, workers=args.workers)


def parse_vary(item: str, nominal: dict[str, float]) -> tuple[str, tuple[str, float, float], str]:
    """``"Mp=±10%"`` → ("Mp", ("relative_uniform", 0.1, 0.0), "±10%")."""
    if "=" not in item:
        raise PendulabError(f"--vary {item!r}: expected NAME=SPEC, e.g. --vary Mp=±10%")
    name, _, spec = (s.strip() for s in item.partition("="))
    if name not in nominal:
        raise PendulabError(f"--vary {item!r}: unknown parameter {name!r}{did_you_mean(name, list(nominal))}")
    s = spec.replace(" ", "").replace("+-", "±").replace("+/-", "±")
    nom = nominal[name]
    m = re.fullmatch(rf"±({_NUM})(%?)", s)
    if m:
        a = float(m.group(1))
        if not (math.isfinite(a) and a > 0):
            raise PendulabError(f"--vary {item!r}: the spread must be > 0")
        if m.group(2):
            if a >= 100:
                raise PendulabError(f"--vary {item!r}: a relative spread must be < 100 %")
            return name, ("relative_uniform", a / 100.0, 0.0), spec
        return name, ("uniform", nom - a, nom + a), spec
    m = re.fullmatch(rf"({_NUM}):({_NUM})", s)
    if m:
        lo, hi = float(m.group(1)), float(m.group(2))
        if not lo < hi:
            raise PendulabError(f"--vary {item!r}: the range needs low < high")
        return name, ("uniform", lo, hi), spec
    m = re.fullmatch(rf"N\(({_NUM}),({_NUM})\)", s)
    if m:
        mean, std = float(m.group(1)), float(m.group(2))
        if not std > 0:
            raise PendulabError(f"--vary {item!r}: the standard deviation must be > 0")
        return name, ("normal", mean, std), spec
    raise PendulabError(
        f"--vary {item!r}: cannot read {spec!r}; allowed: ±P% (relative), ±A (absolute), LO:HI (uniform), "
        "N(mean,std) (normal)"
    )


def run(args: argparse.Namespace) -> int:
    with preparing("sweep", args) as line, ExitStack() as stack:  # until the sweep's own bar
        from ..scenario import build, load_scenario
        from ..study import sweep
        from ..study.store import check_target

        line.say("sweep: reading the scenario")
        scn = load_scenario(Path(args.scenario))
        if args.samples < 1:
            raise PendulabError(f"--samples {args.samples}: must be an integer ≥ 1")
        if args.seed is not None and not 0 <= args.seed < 2**63:
            raise PendulabError(f"--seed {args.seed}: must be an integer in [0, 2**63) (as a scenario's "
                                "seed)")
        if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
            raise PendulabError(f"--duration {args.duration!r}: must be a finite time > 0 s")
        from ..scenario.build import check

        nominal = check(scn).params.as_dict()  # the --vary specifications are checked before any design
        varied = [parse_vary(v, nominal) for v in (args.vary or [])]
        names = [v[0] for v in varied]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise PendulabError(f"--vary: {', '.join(sorted(dup))} given more than once")
        noisy = scn.nonideal is not None and bool(scn.nonideal.noise)
        if not varied and not noisy:
            raise PendulabError(
                "sweep: nothing varies between runs; give --vary NAME=SPEC (see 'pendulab sweep --help')"
            )
        if args.out is not None:
            check_target(args.out)
        line.say("sweep: designing the controller")
        built = build(scn)
        seed = args.seed if args.seed is not None else (scn.seed if scn.seed is not None else 0)
        kwargs = dict(built.simulator_kwargs)
        kwargs.pop("seed", None)
        t_final = built.t_final if args.duration is None else float(args.duration)
        describe = {"scenario": str(args.scenario), "title": scn.title,
                    "varied": {n: {"spec": spec, "distribution": list(d)} for n, d, spec in varied}}
        line.say(f"sweep: starting the {args.executor} executor")
        ex = stack.enter_context(open_executor(args))
        line.say(f"sweep: drawing {args.samples:,} parameter sets")
        result = sweep(
            built.plant, built.controller, distributions={n: d for n, d, _ in varied}, n_runs=args.samples,
            t_final=t_final, seed=seed, executor=ex, block=args.block, out=args.out,
            progress=progress_of(args), describe=describe, on_start=line.close, **kwargs,
        )
    doc = _document(scn, built, result, varied, args, seed, t_final)
    if args.out is not None:
        doc["out"] = str(args.out)
    if args.json:
        print_json(doc)
    else:
        _print(doc)
    return 0


def _quantiles(a: np.ndarray) -> dict[str, float]:
    q = np.nanpercentile(a, [5, 50, 95]) if np.any(np.isfinite(a)) else [math.nan] * 3
    return {"p05": float(q[0]), "median": float(q[1]), "p95": float(q[2])}


def _document(
    scn: Any, built: Any, res: Any, varied: list[Any], args: argparse.Namespace, seed: int, t_final: float
) -> dict[str, Any]:
    s = res.summary()
    states = list(res.state_names)
    return {
        "scenario": str(args.scenario),
        "title": scn.title,
        "plant": built.plant.name,
        "n_runs": s["n_runs"],
        "t_final": t_final,
        "seed": seed,
        "varied": {
            name: {
                "spec": spec,
                "distribution": list(dist),
                "nominal": built.plant.params.as_dict()[name],
                "min": float(np.min(res.params[name])),
                "max": float(np.max(res.params[name])),
                "mean": float(np.mean(res.params[name])),
            }
            for name, dist, spec in varied
        },
        "fraction_within_limits": s["fraction_within_limits"],
        "fraction_stopped": s["fraction_stopped"],
        "fraction_diverged": s["fraction_diverged"],
        "states": [
            {"name": n, "peak_abs": _quantiles(res.peak_abs_x[:, i]), "final": _quantiles(res.x_final[:, i])}
            for i, n in enumerate(states)
        ],
        "runs": [
            {
                "params": {k: float(v[i]) for k, v in res.params.items()},
                "status": str(res.status[i]),
                "t_end": float(res.t_end[i]),
                "n_events": int(res.n_events[i]),
                "x_final": dict(zip(states, res.x_final[i].tolist())),
            }
            for i in range(s["n_runs"])
        ],
    }


def _print(doc: dict[str, Any]) -> None:
    print(
        f"Monte Carlo: {doc['n_runs']} runs of {doc['title'] or doc['scenario']} "
        f"({doc['t_final']:g} s each, seed {doc['seed']})"
    )
    for name, v in doc["varied"].items():
        print(f"  {name} {v['spec']} (nominal {v['nominal']:.6g}): drawn {v['min']:.6g} … {v['max']:.6g}")
    if "out" in doc:
        print(f"runs written to {doc['out']}")
    print(
        f"completed within limits: {100 * doc['fraction_within_limits']:.1f} %   "
        f"stopped by a limit: {100 * doc['fraction_stopped']:.1f} %   "
        f"diverged: {100 * doc['fraction_diverged']:.1f} %"
    )
    width = max(len(s["name"]) for s in doc["states"])
    head = (
        f"  {'state':<{width}}  {'peak|x| p05':>12} {'median':>12} {'p95':>12}   {'final p05':>12} "
        f"{'median':>12} {'p95':>12}"
    )
    print("\n" + head)
    for s in doc["states"]:
        pk, fn = s["peak_abs"], s["final"]
        print(
            f"  {s['name']:<{width}}  {pk['p05']:>12.5g} {pk['median']:>12.5g} {pk['p95']:>12.5g}   "
            f"{fn['p05']:>12.5g} {fn['median']:>12.5g} {fn['p95']:>12.5g}"
        )
