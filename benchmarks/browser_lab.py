"""Browser lab under load: frames/s received by N headless clients, server CPU, gain-change latency.

Starts ``pendulab lab`` on a free port (its own run store in a temporary folder) and the system
Chromium (Playwright), opens N tabs on the SIP lab (``thesis_sip_lqr``, 1 kHz, 60 frames/s), starts
every session, and counts for ``--seconds`` s per tab:

* frames received per second (min and mean over the tabs) beside the frames each session
  *published* in the same seconds (the same-run baseline: a tab can at best receive those);
* the longest gap between two received frames (a stall a student would see) and the achieved
  real-time factor of the sessions (from the frames);
* the server's CPU (cores, from /proc) and memory, and the browser's CPU;

then, with 10 tabs running (the issue's load), the latency from a gain change typed in a page
(the keydown of Enter in the K·alpha field) to the first frame whose count of applied actions
includes it, median and p95 over ``--changes`` changes.

    python benchmarks/browser_lab.py [--clients 1 5 10 20] [--seconds 10] [--json PATH]

Run it under ``flock /work/coord/bench.lock`` on the shared machine. Targets on the 2-core
machine (issue #12): ≥ 50 frames/s for one client, ≥ 25 frames/s each for 10, latency p95 ≤ 100 ms.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SCENARIO = "thesis_sip_lqr"
TICK = os.sysconf("SC_CLK_TCK")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _cpu_seconds(pids: list[int]) -> float:
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / TICK
    return total


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def _children(pid: int) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int(p.joinpath("stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                out.append(int(p.name))
                out.extend(_children(int(p.name)))
    return out


def start_server(
    tmp: Path, max_sessions: int, warm: str = "all"
) -> tuple[subprocess.Popen[str], str, Path]:
    port = _free_port()
    log = tmp / "server.log"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST", "NICEGUI"))}
    env.update(PENDULAB_DATA_DIR=str(tmp / "data"), PYTHONUNBUFFERED="1")
    cmd = [
        sys.executable,
        "-m",
        "pendulab",
        "lab",
        "--port",
        str(port),
        "--warm",
        warm,
        "--max-sessions",
        str(max_sessions),
    ]
    proc = subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT, text=True, env=env)
    deadline = time.monotonic() + 900
    while "pendulab lab: serving" not in log.read_text():
        if proc.poll() is not None or time.monotonic() > deadline:
            raise SystemExit(f"the lab server did not start:\n{log.read_text()}")
        time.sleep(0.2)
    return proc, f"http://127.0.0.1:{port}", log


def open_tabs(browser: Any, url: str, n: int) -> list[Any]:
    pages = []
    for _ in range(n):
        ctx = browser.new_context(viewport={"width": 1280, "height": 900})
        pg = ctx.new_page()
        pg.goto(f"{url}/lab?scenario={SCENARIO}")
        pg.wait_for_function("window.pendulabLab && window.pendulabLab.frames >= 1", timeout=180000)
        pages.append(pg)
    for pg in pages:
        pg.get_by_role("button", name="Start").click()
    for pg in pages:
        pg.wait_for_function("window.pendulabLab.last.st === 'running'", timeout=180000)
    return pages


def measure_row(
    pages: list[Any], seconds: float, server_pids: list[int], browser_pids: list[int], server_pid: int
) -> dict[str, Any]:
    time.sleep(1.0)  # settle
    probe = (
        "[window.pendulabLab.frames, window.pendulabLab.last.seq, performance.now(), performance.timeOrigin]"
    )
    first = [pg.evaluate(f"window.pendulabLab.maxGap = 0, {probe}") for pg in pages]
    server_pids = [server_pid, *_children(server_pid)]
    browser_pids = [q for q in _children(os.getpid()) if q not in server_pids]  # driver, browser, renderers
    c0, b0, w0 = _cpu_seconds(server_pids), _cpu_seconds(browser_pids), time.monotonic()
    rss0 = _rss_mb(server_pid)
    load0 = os.getloadavg()[0]
    time.sleep(seconds)
    c1, b1, w1 = _cpu_seconds(server_pids), _cpu_seconds(browser_pids), time.monotonic()
    load1 = os.getloadavg()[0]
    last = []
    for pg in pages:  # a tab that reloaded needs its view again first
        pg.wait_for_function("window.pendulabLab && window.pendulabLab.last", timeout=60000)
        last.append(pg.evaluate(f"{probe}.concat([window.pendulabLab.maxGap, window.pendulabLab.last.rate])"))
    fps, pub, gaps, rates = [], [], [], []
    reloads = 0
    for (f0, s0, t0, o0), (f1, s1, t1, o1, gap, rate) in zip(first, last):
        if o1 != o0:  # the page reloaded (NiceGUI does after a failed reconnect): count from its start
            reloads += 1
            f0, s0, t0 = 0, s1 - f1, 0.0
        dt = (t1 - t0) / 1000.0
        fps.append((f1 - f0) / dt)
        pub.append((s1 - s0) / dt)
        gaps.append(gap)
        rates.append(rate if rate is not None else float("nan"))
    wall = w1 - w0
    return {
        "clients": len(pages),
        "load_average": round(0.5 * (load0 + load1), 2),
        "fps_min": round(min(fps), 1),
        "fps_mean": round(statistics.fmean(fps), 1),
        "published_fps_mean": round(statistics.fmean(pub), 1),
        "server_cpu": round((c1 - c0) / wall, 3),
        "browser_cpu": round((b1 - b0) / wall, 3),
        "max_frame_gap_ms": round(max(gaps), 1),
        "realtime_min": round(min(rates), 3),
        "server_rss_mb": round(_rss_mb(server_pid), 1),
        "server_rss_growth_mb": round(_rss_mb(server_pid) - rss0, 1),
        "page_reloads": reloads,
    }


def measure_latency(pg: Any, changes: int) -> list[float]:
    from playwright.sync_api import Error as PlaywrightError

    pg.evaluate(
        """() => document.addEventListener('keydown', (e) => {
             const lab = window.pendulabLab;
             if (e.key === 'Enter') lab.mark = {at: performance.now(), na: lab.last.na};
           }, true)"""
    )
    field = pg.get_by_label("K · alpha", exact=True)
    out = []
    for k in range(changes):
        field.fill("150" if k % 2 == 0 else "200.805")
        n = pg.evaluate("window.pendulabLab.latencies.length")
        field.press("Enter")
        try:
            pg.wait_for_function(f"window.pendulabLab.latencies.length > {n}", timeout=60000)
        except PlaywrightError:  # never applied within a minute: counted as such
            out.append(float("inf"))
            continue
        out.append(
            float(pg.evaluate("window.pendulabLab.latencies[window.pendulabLab.latencies.length - 1]"))
        )
        time.sleep(0.15)
    return out


def first_frames(browser: Any, url: str, catalog: Any) -> dict[str, float]:
    """Seconds from navigation to the first frame of one example of every plant (a fresh tab)."""
    out: dict[str, float] = {}
    for plant in catalog.plants():
        name = next(e.name for e in catalog if e.plant == plant)
        ctx = browser.new_context()
        pg = ctx.new_page()
        pg.goto(f"{url}/lab?scenario={name}")
        pg.wait_for_function("window.pendulabLab && window.pendulabLab.firstFrameAt !== null", timeout=60000)
        out[plant] = round(float(pg.evaluate("window.pendulabLab.firstFrameAt")) / 1000.0, 3)
        ctx.close()
    return out


def close_tabs(pages: list[Any]) -> None:
    for pg in pages:
        pg.context.close()
    time.sleep(13.0)  # NiceGUI's reconnect grace (10 s), then the sessions close


def percentile(values: list[float], q: float) -> float:
    v = sorted(values)
    k = (len(v) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--clients", type=int, nargs="+", default=[1, 5, 10, 20])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--changes", type=int, default=40, help="gain changes for the latency (default 40)")
    ap.add_argument(
        "--latency-clients", type=int, default=10, help="tabs running during the latency test"
    )
    ap.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = ap.parse_args(argv)
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(chromium).exists():
        raise SystemExit("chromium is not installed (apt-get install chromium)")
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import sync_playwright

    load_start = os.getloadavg()[0]
    print(f"{os.cpu_count()} CPUs; load average {load_start:.2f}", flush=True)
    tmp = Path(tempfile.mkdtemp(prefix="pendulab-bench-"))
    from pendulab.web.scenarios import Catalog

    catalog = Catalog()
    proc, url, log = start_server(tmp, max_sessions=max(args.clients + [args.latency_clients]) + 5)
    rows: list[dict[str, Any]] = []
    latencies: list[float] = []
    lat_load = float("nan")
    first: dict[str, float] = {}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=FLAGS)
            browser_pid = [
                q for q in _children(os.getpid()) if "chrom" in Path(f"/proc/{q}/cmdline").read_text()
            ]
            server_pids = [proc.pid, *_children(proc.pid)]
            # right after the address was printed: every library plant's first frame
            first = first_frames(browser, url, catalog)
            print("first frame after opening a plant's lab page (s): "
                  + ", ".join(f"{k} {v:.2f}" for k, v in first.items()), flush=True)
            print(
                f"{'clients':>7} {'load':>5} {'fps min':>8} {'fps mean':>9} {'published':>9} "
                f"{'server CPU':>10} {'browser CPU':>11} {'max gap':>8} {'RT min':>7} {'RSS MB':>7}"
            )
            for n in args.clients:
                try:
                    pages = open_tabs(browser, url, n)
                    row = measure_row(pages, args.seconds, server_pids, browser_pid, proc.pid)
                except PlaywrightError as exc:  # what a user would see: tabs that never came up
                    first_line = str(exc).splitlines()[0]
                    rows.append({"clients": n, "error": first_line})
                    print(f"{n:>7} failed: {first_line}", flush=True)
                    for ctx in browser.contexts:
                        ctx.close()
                    time.sleep(13.0)
                    continue
                rows.append(row)
                print(
                    f"{n:>7} {row['load_average']:>5.1f} {row['fps_min']:>8.1f} {row['fps_mean']:>9.1f} "
                    f"{row['published_fps_mean']:>9.1f} {row['server_cpu']:>10.2f} "
                    f"{row['browser_cpu']:>11.2f} {row['max_frame_gap_ms']:>6.0f}ms "
                    f"{row['realtime_min']:>7.3f} {row['server_rss_mb']:>7.0f}",
                    flush=True,
                )
                close_tabs(pages)
            pages = open_tabs(browser, url, args.latency_clients)
            lat_load0 = os.getloadavg()[0]
            latencies = measure_latency(pages[0], args.changes)
            lat_load = 0.5 * (lat_load0 + os.getloadavg()[0])
            close_tabs(pages)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(10)
    med, p95 = statistics.median(latencies), percentile(latencies, 0.95)
    lost = sum(not math.isfinite(v) for v in latencies)
    print(
        f"gain change → effect in the frames, {args.latency_clients} tabs running, {len(latencies)} changes "
        f"(load {lat_load:.1f}): median {med:.1f} ms, p95 {p95:.1f} ms (max {max(latencies):.1f} ms)"
        + (f"; {lost} never took effect within a minute" if lost else "")
    )
    print(
        "baseline: 'published' is what the sessions sent in the same seconds (60 frames/s each); "
        "targets: ≥ 50 fps for 1 client, ≥ 25 fps each for 10, p95 ≤ 100 ms"
    )
    if "Traceback" in log.read_text():
        print("warning: the server logged a traceback:\n" + log.read_text()[-2000:])
    def ms(v: float) -> float | None:  # JSON has no infinity: a change that never took effect is null
        return round(v, 1) if math.isfinite(v) else None

    out = {
        "load_average_start": round(load_start, 2),
        "rows": rows,
        "latency_median_ms": ms(med),
        "latency_p95_ms": ms(p95),
        "latency_max_ms": ms(max(latencies)),
        "latency_never_applied": lost,
        "latency_load_average": round(lat_load, 2),
        "latency_clients": args.latency_clients,
        "seconds": args.seconds,
        "scenario": SCENARIO,
        "first_frame_s": first,
    }
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
