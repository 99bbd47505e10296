"""The Dask executor on a 2-worker LocalCluster: the same runs as this process's threads, a failing
worker named by its block, and no file left behind by a failed sweep."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
import cloudpickle  # noqa: E402  (installed with distributed)

from pendulab.control import StateFeedback  # noqa: E402
from pendulab.plants import get_plant  # noqa: E402
from pendulab.study import DaskExecutor, LocalExecutor, StudyError, store, sweep  # noqa: E402
from pendulab.study.runs import Block, Setup, run_block  # noqa: E402

K = np.array([[-44.72, 200.80, -49.77, 27.38]])  # thesis eq. 11.39
DISTS = {"Mp": ("relative_uniform", 0.1, 0.0), "Bp": ("uniform", 0.001, 0.004)}


@pytest.fixture(scope="module")
def cluster() -> Iterator[DaskExecutor]:
    with DaskExecutor(workers=2) as ex:
        yield ex


def test_two_workers_give_the_runs_of_the_local_executor(cluster: DaskExecutor, tmp_path: Path) -> None:
    assert cluster.workers == 2
    sip = get_plant("ip02-sip", preset="long")
    args = dict(distributions=DISTS, n_runs=48, t_final=0.5, seed=11, block=8, progress=False,
                x0=[0.0, 0.1, 0.0, 0.0])
    with LocalExecutor(2) as local:
        a = sweep(sip, StateFeedback(K), executor=local, **args)  # type: ignore[arg-type]
    b = sweep(sip, StateFeedback(K), executor=cluster, out=tmp_path / "d.parquet", **args)  # type: ignore[arg-type]
    for name in DISTS:
        np.testing.assert_array_equal(a.params[name], b.params[name])
    for field in ("x_final", "status", "t_end", "peak_abs_x", "n_events"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    cols, meta = store.read(tmp_path / "d.parquet")
    assert meta["layout"] == {"executor": "dask", "workers": 2, "scheduler": "LocalCluster", "block": 8,
                              "blocks": 6}
    np.testing.assert_array_equal(cols["final_alpha"], a.x_final[:, 1])


def _fails_on_block_1(setup: Setup, block: Block, cancel=None):  # type: ignore[no-untyped-def]
    if block.index == 1:
        raise RuntimeError("this worker ran out of memory")
    return run_block(setup, block, cancel)


def test_a_failing_worker_stops_the_sweep_and_leaves_no_file(
    cluster: DaskExecutor, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    from pendulab.study import sweeps as sweep_mod

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import tests/
    monkeypatch.setattr(sweep_mod, "run_block", _fails_on_block_1)
    sip = get_plant("ip02-sip", preset="long")
    out = tmp_path / "runs.parquet"
    try:
        with pytest.raises(StudyError, match="block 1 failed on the dask executor: .*ran out of memory"):
            sweep(sip, StateFeedback(K), distributions=DISTS, n_runs=40, t_final=0.2, block=8,
                  executor=cluster, out=out, progress=False)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert list(tmp_path.iterdir()) == []


def test_an_unreachable_scheduler_is_a_clear_error() -> None:
    from pendulab.errors import PendulabError

    with pytest.raises(PendulabError, match="cannot connect to the scheduler at 'tcp://127.0.0.1:9'"):
        DaskExecutor("tcp://127.0.0.1:9")


def test_a_map_on_two_workers_equals_the_local_map(cluster: DaskExecutor) -> None:
    from pendulab.scenario import build, load_scenario
    from pendulab.study.grid import parse_axis
    from pendulab.study.maps import grid_map

    examples = Path(__file__).resolve().parents[2] / "examples"
    b = build(load_scenario(examples / "thesis_pv_position_step.toml"))
    kw = {k: v for k, v in b.simulator_kwargs.items() if k != "seed"}
    # a gain axis whose points take 1 to 3 sub-steps each, and a parameter axis
    args = dict(x=parse_axis("gain:Kv=20:200:4"), y=parse_axis("param:Beq=3:6:3"), t_final=0.4,
                progress=False, block=2, **kw)
    local = grid_map(b.plant, b.controller, **args)  # type: ignore[arg-type]
    dask = grid_map(b.plant, b.controller, executor=cluster, **args)  # type: ignore[arg-type]
    for k, v in local.values.items():
        np.testing.assert_array_equal(v, dask.values[k], err_msg=k)
