"""The progress bar and ticker (shown only where a person watches), and ``pendulab warm``."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import time

import pytest

from pendulab.errors import PendulabError
from pendulab.progress import Bar, Ticker
from pendulab.warm import warm


def test_bar_counts_to_the_total_and_ends_the_line() -> None:
    out = io.StringIO()
    with Bar(40, "sweep", unit="runs", enabled=True, stream=out) as bar:
        for _ in range(4):
            bar.advance(10)
    text = out.getvalue()
    assert "40/40 runs" in text and "100 %" in text and text.endswith("\n")


def test_bar_after_an_error_says_where_it_stopped() -> None:
    out = io.StringIO()
    with pytest.raises(KeyboardInterrupt), Bar(100, "map", enabled=True, stream=out) as bar:
        bar.advance(30)
        raise KeyboardInterrupt
    assert "30/100" in out.getvalue().splitlines()[-1] and "stopped" in out.getvalue()


def test_nothing_on_a_pipe_unless_asked() -> None:
    out = io.StringIO()  # not a terminal
    with Bar(10, "sweep", stream=out) as bar:
        bar.advance(10)
    with Ticker("compiling", delay=0.0, stream=out):
        time.sleep(0.05)
    assert out.getvalue() == ""


def test_ticker_appears_only_when_the_work_outlasts_its_delay() -> None:
    quick, slow = io.StringIO(), io.StringIO()
    with Ticker("loading", delay=5.0, enabled=True, stream=quick):
        pass
    with Ticker("compiling the kernel", delay=0.05, enabled=True, stream=slow):
        time.sleep(0.3)
    assert quick.getvalue() == ""
    assert slow.getvalue().startswith("\rcompiling the kernel … ") and "done in" in slow.getvalue()


def test_a_set_up_line_says_each_stage_and_is_wiped_for_the_bar() -> None:
    out = io.StringIO()
    with Ticker("sweep: starting", delay=0.0, enabled=True, stream=out, keep=False) as line:
        time.sleep(0.1)
        line.say("sweep: drawing 1,000,000 parameter sets")
        time.sleep(0.05)
        line.close()  # the bar's turn: the line is wiped, nothing ticks any more
        text = out.getvalue()
        time.sleep(1.2)
    assert out.getvalue() == text  # closed once, for good
    assert text.startswith("\rsweep: starting … 0 s")
    assert "\rsweep: drawing 1,000,000 parameter sets … 0 s" in text
    last = text.rsplit("\r", 2)
    assert last[-1] == "" and last[-2].strip() == "" and "done" not in text  # wiped, no "done" line


def test_a_set_up_line_that_fails_says_stopped() -> None:
    out = io.StringIO()
    with pytest.raises(KeyboardInterrupt), Ticker("map: starting", delay=0.0, enabled=True, stream=out,
                                                  keep=False):
        time.sleep(0.05)
        raise KeyboardInterrupt
    assert "map: starting … stopped in" in out.getvalue() and out.getvalue().endswith("\n")


def test_warm_compiles_a_plant_and_says_how_long_each_stage_took() -> None:
    (w,) = warm(["dc-motor"], processes=1)
    assert w.plant == "dc-motor" and w.total_s >= w.kernel_s >= 0.0
    assert w.total_s == pytest.approx(w.model_s + w.functions_s + w.kernel_s + w.batch_s)


def test_warm_refuses_an_unknown_plant() -> None:
    with pytest.raises(PendulabError, match="unknown plant 'ip02-sap'.*ip02-sip"):
        warm(["ip02-sap"])


def test_warm_command_json() -> None:
    r = subprocess.run([sys.executable, "-m", "pendulab.cli", "warm", "ip02-cart", "--json"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (row,) = json.loads(r.stdout)["plants"]
    assert row["plant"] == "ip02-cart" and set(row) >= {"model_s", "kernel_s", "batch_s", "total_s"}
    assert r.stderr == ""  # no bar with --json
