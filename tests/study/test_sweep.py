"""Sweeps on executors: every executor, worker count and block size gives the runs of one
monte_carlo call, bit for bit; results reach Parquet whole or not at all."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from pendulab.control import StateFeedback
from pendulab.errors import Cancelled, PendulabError
from pendulab.plants import get_plant
from pendulab.sim.batch import monte_carlo
from pendulab.study import LocalExecutor, StudyError, store, sweep
from pendulab.study.runs import Block, Setup, run_block
from pendulab.study.sweeps import LANES, block_size, table

K = np.array([[-44.72, 200.80, -49.77, 27.38]])  # thesis eq. 11.39
DISTS = {"Mp": ("relative_uniform", 0.1, 0.0), "Beq": ("uniform", 3.0, 6.0)}


@pytest.fixture(scope="module")
def sip():  # type: ignore[no-untyped-def]
    return get_plant("ip02-sip", preset="long")


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    for name in a.params:
        np.testing.assert_array_equal(a.params[name], b.params[name], err_msg=name)
    for field in ("x_final", "status", "t_end", "peak_abs_x", "n_events"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def _kwargs() -> dict:  # type: ignore[type-arg]
    return {"x0": [0.0, 0.05, 0.0, 0.0]}


def test_every_layout_gives_the_runs_of_one_monte_carlo_call(sip) -> None:  # type: ignore[no-untyped-def]
    ctrl = StateFeedback(K)
    ref = monte_carlo(sip, ctrl, distributions=DISTS, n_runs=37, t_final=0.3, seed=5, **_kwargs())
    for workers, block in ((1, 37), (2, 16), (2, 5), (3, 1)):
        with LocalExecutor(workers) as ex:
            got = sweep(sip, ctrl, distributions=DISTS, n_runs=37, t_final=0.3, seed=5, executor=ex,
                        block=block, progress=False, **_kwargs())
        _same(ref, got)


def test_default_block_is_whole_lanes_a_few_per_worker() -> None:
    assert block_size(1000, 2) == 128
    assert block_size(10, 2) == LANES == 32  # one block of the batch kernel's lanes
    assert block_size(10**7, 2) == 4096


def test_parquet_holds_every_run_and_says_it_is_complete(sip, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "runs.parquet"
    res = sweep(sip, StateFeedback(K), distributions=DISTS, n_runs=20, t_final=0.2, seed=1, out=out,
                progress=False, describe={"note": "test"}, **_kwargs())
    cols, meta = store.read(out)
    assert meta["complete"] and meta["rows"] == 20 and meta["note"] == "test" and meta["seed"] == 1
    assert meta["parameters"] == ["Mp", "Beq"] and meta["kind"] == "sweep"
    expect = table(res)
    assert list(cols) == list(expect)
    for name, v in expect.items():
        np.testing.assert_array_equal(cols[name], v, err_msg=name)
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left


def _fail_on_block_2(setup: Setup, block: Block, cancel=None):  # type: ignore[no-untyped-def]
    if block.index == 2:
        raise RuntimeError("worker lost")
    return run_block(setup, block, cancel)


def test_a_failing_block_names_itself_and_leaves_no_file(sip, tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from pendulab.study import sweeps as sweep_mod

    monkeypatch.setattr(sweep_mod, "run_block", _fail_on_block_2)
    out = tmp_path / "runs.parquet"
    with pytest.raises(StudyError, match="block 2 failed on the local executor: RuntimeError: worker lost"):
        sweep(sip, StateFeedback(K), distributions=DISTS, n_runs=64, t_final=0.1, block=8, out=out,
              progress=False, **_kwargs())
    assert list(tmp_path.iterdir()) == []


def test_a_cancelled_sweep_stops_and_leaves_no_file(sip, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    stop = threading.Event()
    ex = LocalExecutor(1)
    seen = []
    original = ex.run

    def run(fn, shared, blocks, *, on_result, cancel=None):  # type: ignore[no-untyped-def]
        def note(i, r):  # type: ignore[no-untyped-def]
            seen.append(i)
            stop.set()  # cancel after the first block
            on_result(i, r)
        return original(fn, shared, blocks, on_result=note, cancel=cancel)

    ex.run = run  # type: ignore[method-assign]
    out = tmp_path / "runs.parquet"
    with pytest.raises(Cancelled):
        sweep(sip, StateFeedback(K), distributions=DISTS, n_runs=200, t_final=0.2, block=8, out=out,
              executor=ex, cancel=stop, progress=False, **_kwargs())
    assert len(seen) < 25 and list(tmp_path.iterdir()) == []


def test_bad_arguments_are_refused_before_anything_runs(sip, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    ctrl = StateFeedback(K)
    with pytest.raises(PendulabError, match="n_runs=0 must be an integer >= 1"):
        sweep(sip, ctrl, distributions=DISTS, n_runs=0, t_final=0.1)
    with pytest.raises(PendulabError, match="block=0 must be an integer >= 1"):
        sweep(sip, ctrl, distributions=DISTS, n_runs=4, t_final=0.1, block=0)
    with pytest.raises(PendulabError, match="name a .parquet file"):
        sweep(sip, ctrl, distributions=DISTS, n_runs=4, t_final=0.1, out=tmp_path / "x.csv")
    with pytest.raises(PendulabError, match="does not exist"):
        sweep(sip, ctrl, distributions=DISTS, n_runs=4, t_final=0.1, out=tmp_path / "no" / "x.parquet")
    with pytest.raises(PendulabError, match="unknown|parameter 'Mq'"):
        sweep(sip, ctrl, distributions={"Mq": ("uniform", 0, 1)}, n_runs=4, t_final=0.1)
    with pytest.raises(PendulabError, match="workers=0"):
        LocalExecutor(0)
