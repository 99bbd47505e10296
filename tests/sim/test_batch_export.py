"""Monte Carlo batch and Trajectory export."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import loadmat
from toyplants import Linear2

from pendulab.control import StateFeedback
from pendulab.sim import Limit, Simulator, simulate
from pendulab.sim.batch import monte_carlo, run_many


def test_monte_carlo_is_deterministic_and_matches_single_runs() -> None:
    plant = Linear2()
    law = StateFeedback([[2.0, 1.0]])
    kw = dict(distributions={"m": ("relative_uniform", 0.1, 0.0)}, n_runs=20, t_final=2.0, x0=[1.0, 0.0])
    a = monte_carlo(plant, law, seed=3, progress=False, **kw)
    b = monte_carlo(plant, law, seed=3, progress=False, **kw)
    np.testing.assert_array_equal(a.x_final, b.x_final)
    assert np.all(np.abs(a.params["m"] / 1.0 - 1.0) <= 0.1)
    for i in (0, 7, 19):  # the batch kernel gives the single-run engine's numbers
        one = simulate(plant.with_params(m=float(a.params["m"][i])), law, x0=[1.0, 0.0], t_final=2.0)
        np.testing.assert_array_equal(a.x_final[i], one.x[-1])
    s = a.summary()
    assert s["n_runs"] == 20 and s["fraction_within_limits"] == 1.0


def test_monte_carlo_counts_runs_that_hit_a_limit() -> None:
    plant = Linear2(k=0.0, c=0.0)
    res = monte_carlo(
        plant,
        None,
        distributions={"m": ("uniform", 0.5, 2.0)},
        n_runs=16,
        t_final=1.0,
        reference=1.0,
        limits=[Limit.symmetric("q", 0.3)],
        progress=False,
    )
    # q = t²/(2m) reaches 0.3 m within 1 s exactly when m < 1/0.6
    expect = res.params["m"] < 1 / 0.6
    assert np.array_equal(res.status == "stopped", expect)
    assert res.summary()["fraction_stopped"] == pytest.approx(expect.mean())


def test_run_many_equals_sequential() -> None:
    plant = Linear2()
    sims = [Simulator(plant, StateFeedback([[g, 1.0]]), x0=[1.0, 0.0]) for g in (1.0, 2.0, 3.0)]
    out = run_many(sims, 1.0, progress=False)
    for g, tr in zip((1.0, 2.0, 3.0), out):
        np.testing.assert_array_equal(
            tr.x, simulate(plant, StateFeedback([[g, 1.0]]), x0=[1.0, 0.0], t_final=1.0).x
        )


def test_exports_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    tr = simulate(Linear2(), StateFeedback([[1.0, 1.0]]), x0=[1.0, 0.0], t_final=0.1, seed=5)
    import csv

    with tr.to_csv(tmp_path / "a.csv").open() as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    np.testing.assert_array_equal([float(r["q"]) for r in rows], tr["q"])
    mat = loadmat(tr.to_mat(tmp_path / "a.mat"))
    np.testing.assert_array_equal(mat["x"], tr.x)
    pq = pytest.importorskip("pyarrow.parquet")
    tab = pq.read_table(tr.to_parquet(tmp_path / "a.parquet"))
    np.testing.assert_array_equal(tab.column("q_dot").to_numpy(), tr["q_dot"])
    assert b"seed" in tab.schema.metadata[b"pendulab"]
    assert tr.metadata["seed"] == 5 and "numba" in tr.metadata["versions"]


def test_plot_helper_draws_states_and_inputs() -> None:
    import matplotlib

    matplotlib.use("Agg")
    tr = simulate(Linear2(), StateFeedback([[1.0, 1.0]]), x0=[1.0, 0.0], t_final=0.1)
    fig = tr.plot()
    assert len(fig.axes) == 3
