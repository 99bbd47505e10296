"""Paper 001 in the reproduction report."""

from __future__ import annotations

import pytest

from pendulab.reproduce import ball_balancer
from reproduce_rows import assert_printed, by_id, check_row_invariants, verdicts


@pytest.fixture(scope="module")
def rows():
    return ball_balancer.rows()


def test_rows_are_well_formed_and_none_differs_unexplained(rows) -> None:
    check_row_invariants(rows)
    assert verdicts(rows, "differs") == set()


def test_matrices_and_table_1(rows) -> None:
    r = by_id(rows)
    assert_printed(r["6-A(4,4)"], "-35,08")
    assert_printed(r["6-B(4)"], "61,75")
    assert_printed(r["6-A(2,3)"], "1,3")
    assert r["T1-tau"].verdict == "differs-explained"
    assert r["T1-tau"].explanation["corrected"] == "0.0285"


def test_lmi_results(rows) -> None:
    r = by_id(rows)
    assert r["thm1"].ours == "infeasible" and r["thm1"].verdict == "reproduced"
    assert r["thm2-rho0"].verdict == r["thm2-rho3"].verdict == "reproduced"
    assert r["decay-rho3"].ours <= -3.0
    # the gains differ (a point of a convex set) but are explained by a checked condition
    assert {f"K-rho{rho}-{i}" for rho in (0, 3) for i in range(1, 5)} <= verdicts(rows, "differs-explained")
    assert r["ts-rho3"].verdict == "reproduced"
    assert r["ts-rho0"].verdict == "differs-explained"
    assert r["ts-rho0"].ours == pytest.approx(5.5, abs=0.1)


def test_figure() -> None:
    figs = ball_balancer.figures()
    assert set(figs) == {"ball-balancer-rho"}
