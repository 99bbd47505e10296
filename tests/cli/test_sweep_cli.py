"""``pendulab sweep``: a Monte Carlo batch end to end, the JSON contract, the draws, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pendulab.cli import main
from pendulab.cli.sweep import parse_vary
from pendulab.errors import PendulabError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SIP = str(EXAMPLES / "thesis_sip_lqr.toml")


def pendulab(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pendulab.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_json_contract_progress_bar_and_draws() -> None:
    r = pendulab(
        "sweep",
        SIP,
        "--samples",
        "8",
        "--vary",
        "Mp=±10%",
        "--vary",
        "Bp=0.001:0.004",
        "--duration",
        "1",
        "--seed",
        "3",
        "--progress",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    assert "8/8" in r.stderr  # the progress bar
    d = json.loads(r.stdout)
    for key in (
        "scenario",
        "title",
        "plant",
        "n_runs",
        "t_final",
        "seed",
        "varied",
        "fraction_within_limits",
        "fraction_stopped",
        "fraction_diverged",
        "states",
        "runs",
    ):
        assert key in d, key
    assert d["n_runs"] == 8 and d["seed"] == 3 and d["t_final"] == 1.0 and len(d["runs"]) == 8
    mp = d["varied"]["Mp"]
    assert mp["nominal"] == pytest.approx(0.230)
    assert 0.9 * 0.230 <= mp["min"] < mp["max"] <= 1.1 * 0.230
    assert 0.001 <= d["varied"]["Bp"]["min"] < d["varied"]["Bp"]["max"] <= 0.004
    assert len({run["params"]["Mp"] for run in d["runs"]}) == 8
    assert all(run["status"] == "running" for run in d["runs"])  # ±10 % of the mass: LQR still balances
    assert [s["name"] for s in d["states"]] == ["x_c", "alpha", "x_c_dot", "alpha_dot"]
    assert set(d["states"][0]["peak_abs"]) == {"p05", "median", "p95"}


def test_a_long_command_says_what_it_prepares_before_its_bar(capsys: pytest.CaptureFixture[str],
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """From its start a sweep (on a terminal, here forced with --progress) says what it prepares —
    reading, designing, drawing — until the runs' bar takes the line over; with --json, nothing."""
    from pendulab.cli import common

    monkeypatch.setattr(common, "PREPARING_DELAY", 0.0)  # every stage shown, however quick
    args = ["sweep", SIP, "--samples", "20", "--vary", "Mp=±10%", "--duration", "0.2"]
    assert main([*args, "--progress"]) == 0
    err = capsys.readouterr().err
    stages = ["sweep: starting", "sweep: reading the scenario", "sweep: designing the controller",
              "sweep: drawing 20 parameter sets", "sweep ["]
    at = [err.find(s) for s in stages[:1]] + [err.find(f"\r{s}") for s in stages[1:]]
    assert -1 not in at[:1] + at[-1:] and at == sorted(at), err  # in order, the bar last
    assert main([*args, "--json"]) == 0
    assert capsys.readouterr().err == ""


def test_text_table_and_reproducible_seed(capsys: pytest.CaptureFixture[str]) -> None:
    argv = [
        "sweep",
        SIP,
        "--samples",
        "4",
        "--vary",
        "Mp=±20%",
        "--duration",
        "0.5",
        "--seed",
        "7",
        "--no-progress",
    ]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert main(argv) == 0
    assert capsys.readouterr().out == first
    assert "Monte Carlo: 4 runs" in first and "peak|x| p05" in first and "completed within limits" in first
    assert main([a if a != "7" else "8" for a in argv]) == 0
    assert capsys.readouterr().out != first


def test_large_spread_shows_up_as_failures(capsys: pytest.CaptureFixture[str]) -> None:
    # A motor with 1–4 % of its torque constant: within the ±10 V amplifier the LQR of thesis
    # eq. 11.39 cannot hold the pendulum, and the courseware watchdogs stop the runs.
    code = main(
        [
            "sweep",
            SIP,
            "--samples",
            "6",
            "--vary",
            "Kt=0.0001:0.0003",
            "--seed",
            "1",
            "--no-progress",
            "--json",
        ]
    )
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert d["fraction_stopped"] > 0.5
    assert all(run["t_end"] < 5.0 for run in d["runs"] if run["status"] == "stopped")


@pytest.mark.parametrize(
    "spec,dist",
    [
        ("Mp=±10%", ("relative_uniform", 0.1, 0.0)),
        ("Mp=+-10%", ("relative_uniform", 0.1, 0.0)),
        ("Mp=±0.01", ("uniform", 0.22, 0.24)),
        ("Mp=0.2:0.3", ("uniform", 0.2, 0.3)),
        ("Mp=N(0.23,0.01)", ("normal", 0.23, 0.01)),
    ],
)
def test_vary_specifications(spec: str, dist: tuple[str, float, float]) -> None:
    name, got, _ = parse_vary(spec, {"Mp": 0.23})
    assert name == "Mp" and got[0] == dist[0] and got[1:] == pytest.approx(dist[1:])


@pytest.mark.parametrize("spec", ["Mp", "Mp=lots", "Mp=±0%", "Mp=0.3:0.2", "Mp=±150%", "Mp=N(1,0)"])
def test_bad_vary_specifications(spec: str) -> None:
    with pytest.raises(PendulabError, match="--vary"):
        parse_vary(spec, {"Mp": 0.23})


@pytest.mark.parametrize(
    "args,needle",
    [
        (("--samples", "4", "--vary", "Mpp=±10%"), "unknown parameter 'Mpp' (did you mean 'Mp'?)"),
        (("--samples", "4", "--vary", "Mp=lots"), "cannot read 'lots'; allowed: ±P%"),
        (("--samples", "0", "--vary", "Mp=±10%"), "--samples 0: must be an integer ≥ 1"),
        (("--samples", "4"), "nothing varies between runs"),
        (("--samples", "four", "--vary", "Mp=±10%"), "invalid int value: 'four'"),
        (("--vary", "Mp=±10%"), "the following arguments are required: --samples"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: tuple[str, ...], needle: str) -> None:
    r = pendulab("sweep", SIP, *args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert needle in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_engine_limits_are_reported_in_one_line(tmp_path: Path) -> None:
    # monte_carlo runs in the compiled batch loop, which has no pokes: the engine says so.
    text = (EXAMPLES / "thesis_sip_lqr.toml").read_text() + (
        '\n[[disturbances]]\nkind = "poke"\ncoordinate = "alpha"\ndelta_v = 0.1\nt = 1.0\n'
    )
    f = tmp_path / "poke.toml"
    f.write_text(text)
    r = pendulab("sweep", str(f), "--samples", "2", "--vary", "Mp=±10%")
    assert r.returncode == 2 and "monte_carlo supports neither pokes" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_out_writes_every_run_to_parquet(tmp_path: Path) -> None:
    from pendulab.study import store

    out = tmp_path / "runs.parquet"
    r = pendulab("sweep", SIP, "--samples", "12", "--vary", "Mp=±10%", "--duration", "0.5", "--seed", "2",
                 "--block", "5", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    cols, meta = store.read(out)
    assert doc["out"] == str(out) and meta["n_runs"] == 12 and meta["layout"]["blocks"] == 3
    assert meta["varied"]["Mp"]["spec"] == "±10%" and meta["scenario"] == SIP
    assert cols["Mp"].tolist() == [run["params"]["Mp"] for run in doc["runs"]]
    assert cols["final_alpha"].tolist() == [run["x_final"]["alpha"] for run in doc["runs"]]


def test_dask_executor_gives_the_local_numbers() -> None:
    pytest.importorskip("distributed")
    args = ("sweep", SIP, "--samples", "10", "--vary", "Mp=±10%", "--duration", "0.5", "--json")
    local = json.loads(pendulab(*args).stdout)
    r = pendulab(*args, "--executor", "dask", "--workers", "2", "--block", "4")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["runs"] == local["runs"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--scheduler", "tcp://127.0.0.1:8786"), "--scheduler needs --executor dask"),
        (("--block", "0"), "--block 0: must be an integer >= 1"),
        (("--workers", "0"), "--workers 0: must be an integer >= 1"),
        (("--out", "runs.csv"), "name a .parquet file"),
        (("--executor", "dask", "--scheduler", "tcp://127.0.0.1:9"), "cannot connect to the scheduler"),
    ],
)
def test_bad_executor_options_are_clear_errors(extra: tuple[str, ...], message: str) -> None:
    r = pendulab("sweep", SIP, "--samples", "4", "--vary", "Mp=±10%", "--duration", "0.1", *extra)
    assert r.returncode == 2 and message in r.stderr, r.stderr
