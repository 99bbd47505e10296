"""The command line end to end, in a subprocess: output, JSON contracts and exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def pendulab(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pendulab.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_plants_lists_every_plant():
    r = pendulab("plants")
    assert r.returncode == 0, r.stderr
    for name in ("ip02-cart", "ip02-spg", "ip02-sip", "ball-balancer", "cart-pendulum", "dc-motor"):
        assert name in r.stdout


def test_plants_json_contract():
    r = pendulab("plants", "--json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    names = {row["name"] for row in rows}
    assert {"ip02-sip", "ip02-spg", "ball-balancer"} <= names
    for row in rows:
        assert {"name", "description", "presets"} <= set(row)
        assert all({"name", "source"} <= set(p) for p in row["presets"])


def test_plants_show_json_contract():
    r = pendulab("plants", "show", "ip02-sip", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    for key in ("plant", "preset", "parameters", "states", "inputs", "outputs", "A", "B", "C",
                "D", "poles"):
        assert key in doc, key
    assert doc["plant"] == "ip02-sip" and doc["preset"] == "long"
    assert [s["name"] for s in doc["states"]] == ["x_c", "alpha", "x_c_dot", "alpha_dot"]
    assert doc["A"][3][1] == pytest.approx(27.8203, rel=1e-3)   # thesis eq. 11.34
    assert max(p[0] for p in doc["poles"]) == pytest.approx(4.8426, rel=1e-3)  # eq. 11.37


def test_plants_show_with_preset_and_set():
    r = pendulab("plants", "show", "ip02-spg", "--preset", "long", "--set", "Mp=0.25", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["parameters"]["Mp"] == 0.25 and doc["preset"] == "long"


def test_plants_show_text():
    r = pendulab("plants", "show", "ball-balancer")
    assert r.returncode == 0, r.stderr
    assert "open-loop poles" in r.stdout and "controllability rank: 4 of 4" in r.stdout


@pytest.mark.parametrize(
    "args,needle",
    [
        (("plants", "show", "ip02-sipp"), "unknown plant 'ip02-sipp'"),
        (("plants", "show", "ip02-sip", "--preset", "huge"), "unknown preset 'huge'"),
        (("plants", "show", "ip02-sip", "--set", "Mp=-1"), "Mp = -1.0"),
        (("plants", "show", "ip02-sip", "--set", "Mp=heavy"), "not a number"),
        (("plants", "show", "ip02-sip", "--set", "Mp"), "NAME=VALUE"),
        (("plants", "show", "ip02-sip", "--set", "Mq=1"), "unknown parameter 'Mq'"),
        (("plants", "show", "ip02-sip", "--set", "Mp=nan"), "Mp = nan"),
        (("frobnicate",), "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_non_zero(args, needle):
    r = pendulab(*args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_help_has_examples():
    for args in (("--help",), ("plants", "--help"), ("plants", "show", "--help"), ("tour", "--help")):
        r = pendulab(*args)
        assert r.returncode == 0 and "example" in r.stdout, args


def test_tour_runs():
    r = pendulab("tour")
    assert r.returncode == 0, r.stderr
    assert "ip02-sip" in r.stdout and "27.82" in r.stdout
    for step in ("design pv", "design lqr", "simulate", "reproduce ball-balancer"):
        assert f"$ pendulab {step}" in r.stdout, step
    assert "274.7" in r.stdout  # the PV gain of thesis ch. 5
