"""Wall time of the quick CLI commands, as a user at a terminal meets them.  Prints a table, writes JSON.

Issue 15, item 1: every quick command answers within 1.0 s on warm caches — ``plants``, ``plants
show``, ``design`` of every classical method (each method's own example from the registry),
``simulate`` of a 10-s scenario without animation.  Each command is run as a whole process
(``.venv/bin/pendulab ...``, output to a pipe) in two modes, in one run:

- **daemon**: a warm background process answers (the default from a shell, see
  :mod:`pendulab.cli.daemon`); it is started in a private runtime folder and warmed (one run of
  each command) before the timing;
- **in-process**: ``PENDULAB_DAEMON=0``, the command imports everything itself (what the first
  command of a session costs, and every command where the daemon is off).

Baselines of the same run: ``python -c pass`` (the interpreter's start) and ``python -c "import
control"`` (python-control's import alone, which the in-process design commands pay).  Figures are
min / median / max over ``--repeat`` runs after one warm-up.  Also reported: how long a daemon
takes to be ready, its resident memory, the first command with no daemon running, and how
long Ctrl-C takes to end a long ``simulate`` (SIGINT to the program's exit, exit status 130) in
both modes.  Bytecode
caching is on for the children (``PYTHONDONTWRITEBYTECODE`` is removed), as on a user's machine.

Usage:  python benchmarks/cli_latency.py [--json out.json] [--repeat 5] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PENDULAB = str(Path(sys.executable).with_name("pendulab"))
TARGET_S = 1.0
NOT_CLASSICAL = {"lmi-decay", "lmi-region"}  # LMI designs (cvxpy): measured, not in the target


def commands() -> dict[str, list[str]]:
    """name → argv (without the program) of every command the target names."""
    from pendulab.design.registry import METHODS

    out = {
        "plants": ["plants"],
        "plants show ip02-sip": ["plants", "show", "ip02-sip"],
        "plants show furuta --json": ["plants", "show", "furuta", "--json"],
    }
    for m in METHODS.values():
        argv = shlex.split(m.example_cli)
        out[f"design {m.name}"] = argv[1:]
    out["simulate SIP LQR 10 s"] = ["simulate", str(ROOT / "examples" / "thesis_sip_lqr.toml"),
                                    "--duration", "10"]
    out["simulate PV 10 s --json"] = ["simulate", str(ROOT / "examples" / "thesis_pv_position_step.toml"),
                                      "--duration", "10", "--json"]
    return out


def timed(argv: list[str], env: dict[str, str]) -> float:
    """Wall seconds of one run of ``argv`` (output to pipes); a failure stops the benchmark."""
    t = time.perf_counter()
    r = subprocess.run(argv, env=env, capture_output=True)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"{shlex.join(argv)} failed ({r.returncode}): {r.stderr.decode()[-500:]}")
    return dt


#: a 2e7-step SIP run (shared with the tests that interrupt one)
LONG_RUN = ROOT / "tests" / "data" / "sip_long_run.toml"


def ctrl_c(env: dict[str, str], log: Path | None) -> float:
    """Seconds from SIGINT to the exit of ``pendulab simulate`` of a 2e7-step run, sent once the
    run is under way: 1 s after the daemon's child logged the command (daemon), or 6 s after the
    start (in-process: past its imports on a loaded machine; an earlier signal also exits 130)."""
    import signal

    scn = LONG_RUN
    before = log.read_text() if log is not None and log.exists() else ""
    proc = subprocess.Popen([PENDULAB, "simulate", str(scn)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 300
        if log is not None:
            while log.read_text().count("runs: simulate") <= before.count("runs: simulate"):
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise SystemExit("ctrl-c: the daemon did not take the simulation")
                time.sleep(0.02)
            time.sleep(1.0)
        else:
            time.sleep(6.0)
        if proc.poll() is not None:
            raise SystemExit("ctrl-c: the simulation ended before the signal")
        t = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        dt = time.perf_counter() - t
    finally:
        proc.kill()
    if proc.returncode != 130:
        raise SystemExit(f"ctrl-c: exit {proc.returncode}, not 130: {err.decode()[-300:]}")
    return dt


def stats(xs: list[float]) -> dict[str, float]:
    return {"min": min(xs), "median": statistics.median(xs), "max": max(xs)}


def rss_mib(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default="benchmarks/cli_latency.json")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", nargs="*", help="names (substrings) of the commands to time")
    args = ap.parse_args()
    cmds = commands()
    if args.only:
        cmds = {k: v for k, v in cmds.items() if any(o in k for o in args.only)}
    runtime = tempfile.mkdtemp(prefix="pdl-bench-")
    os.chmod(runtime, 0o700)
    base = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    on = {**base, "PENDULAB_RUNTIME_DIR": runtime, "PENDULAB_DAEMON": "1"}
    off = {**base, "PENDULAB_DAEMON": "0"}
    rows: dict[str, dict[str, Any]] = {}
    baselines: dict[str, dict[str, float]] = {}
    try:
        # the first command of a session: no daemon yet (it starts one afterwards)
        first = timed([PENDULAB, "plants", "show", "ip02-sip"], on)
        t = time.perf_counter()
        subprocess.run([PENDULAB, "daemon", "start"], env=on, check=True, capture_output=True)
        ready = time.perf_counter() - t
        for argv in cmds.values():  # warm-up: loads each plant's kernel into the daemon
            timed([PENDULAB, *argv], on)
        time.sleep(2.0)
        status = subprocess.run([PENDULAB, "daemon", "status"], env=on, capture_output=True, text=True)
        pid = int(status.stdout.split()[2].rstrip(":")) if status.stdout.startswith("daemon pid") else 0
        session = {"first_command_no_daemon_s": first, "daemon_start_to_ready_s": ready,
                   "daemon_rss_mib": rss_mib(pid) if pid else None}
        logs = list(Path(runtime).glob("d-*.log"))
        session["ctrl_c_s"] = {
            "daemon": stats([ctrl_c(on, logs[0] if logs else None) for _ in range(3)]),
            "in_process": stats([ctrl_c(off, None) for _ in range(3)]),
        }
        for name, argv in {"interpreter start": [sys.executable, "-c", "pass"],
                           "import control": [sys.executable, "-c", "import control"]}.items():
            timed(argv, off)
            baselines[name] = stats([timed(argv, off) for _ in range(args.repeat)])
        print(f"{'command':<28} {'daemon: min  median  max (s)':>30}  {'in-process: min  median  max':>30}")
        for name, argv in cmds.items():
            row: dict[str, Any] = {}
            for mode, env in (("daemon", on), ("in_process", off)):
                timed([PENDULAB, *argv], env)
                row[mode] = stats([timed([PENDULAB, *argv], env) for _ in range(args.repeat)])
            row["in_target"] = not (name.startswith("design ") and name.split()[1] in NOT_CLASSICAL)
            row["meets_target"] = row["daemon"]["median"] <= TARGET_S
            rows[name] = row
            d, p = row["daemon"], row["in_process"]
            note = "" if row["in_target"] else "   (not classical)"
            if row["in_target"] and not row["meets_target"]:
                note = f"   > {TARGET_S:g} s"
            print(f"{name:<28} {d['min']:10.3f} {d['median']:7.3f} {d['max']:7.3f}   "
                  f"{p['min']:10.3f} {p['median']:7.3f} {p['max']:7.3f}{note}")
    finally:
        subprocess.run([PENDULAB, "daemon", "stop"], env=on, capture_output=True)
        time.sleep(1.5)
        shutil.rmtree(runtime, ignore_errors=True)
    print(f"\nbaselines (median): python -c pass {baselines['interpreter start']['median']:.3f} s, "
          f"python -c 'import control' {baselines['import control']['median']:.3f} s")
    print(f"session: first command with no daemon {session['first_command_no_daemon_s']:.2f} s; daemon "
          f"ready {session['daemon_start_to_ready_s']:.2f} s after start, resident "
          f"{session['daemon_rss_mib']:.0f} MiB")
    cc = session["ctrl_c_s"]
    print(f"Ctrl-C in a long simulate, SIGINT to exit 130 (median of 3): daemon "
          f"{cc['daemon']['median']:.3f} s (max {cc['daemon']['max']:.3f}), in-process "
          f"{cc['in_process']['median']:.3f} s (max {cc['in_process']['max']:.3f})")
    in_target = {k: v for k, v in rows.items() if v["in_target"]}
    worst = max(in_target, key=lambda k: in_target[k]["daemon"]["median"])
    print(f"slowest in the target (daemon): {worst} {in_target[worst]['daemon']['median']:.3f} s median; "
          f"{sum(v['meets_target'] for v in in_target.values())} of {len(in_target)} within {TARGET_S:g} s")
    out = {"target_s": TARGET_S, "repeat": args.repeat, "load_average": os.getloadavg(),
           "session": session, "baselines": baselines, "commands": rows}
    with open(args.json, "w") as fh:
        json.dump(out, fh, indent=2)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
