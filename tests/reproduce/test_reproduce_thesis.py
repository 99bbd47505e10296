"""Thesis 000 in the reproduction report: the published numbers and the verdicts."""

from __future__ import annotations

import pytest

from pendulab.reproduce import thesis
from reproduce_rows import assert_printed, by_id, check_row_invariants, verdicts


@pytest.fixture(scope="module")
def rows():
    return thesis.rows()


def test_rows_are_well_formed_and_none_differs_unexplained(rows) -> None:
    check_row_invariants(rows)
    assert verdicts(rows, "differs") == set()
    assert len(rows) >= 80


@pytest.mark.parametrize("rid, published", [
    ("5-Kp", "274.62"), ("5-Kv", "5.53"), ("5-zeta", "0.59"), ("5-wn", "26.0"),
    ("6-K", "13945.6674"), ("6-beta", "0.0022833"), ("6-b", "24.6509"), ("7-alpha", "6.6571"),
    ("7-K", "2665.59"), ("9.15-A(4,2)", "-26.1093"), ("9.16-B(4)", "-3.5261"),
    ("9.18-p1", "-11.3975"), ("10-wn", "2.63"), ("10.9-im", "1.9067"), ("11.34-A(4,2)", "27.8203"),
    ("11.37-p4", "4.8426"), ("11.39-K2", "200.80"), ("11.39-K4", "27.38"), ("6.12-ess", "874.6"),
])
def test_published_numbers(rows, rid: str, published: str) -> None:
    r = by_id(rows)[rid]
    assert_printed(r, published)
    assert r.verdict == "reproduced"


def test_the_explained_differences_are_exactly_the_known_ones(rows) -> None:
    # misprints (6.10 sign, Co(3,2), A(4,4)), roundings (6.10 gain, ζ of 9.19), the det of Co
    # (model residual), and the two ch. 8 specifications the thesis says are met but are not
    assert verdicts(rows, "differs-explained") == {
        "6.10-pole-sign", "6.10-gain", "9.19-zeta", "10.2-Co(3,2)", "10.2-det", "8.1-PO", "8.2-ts",
        "11.34-A(4,4)",
    }
    r = by_id(rows)
    assert r["11.34-A(4,4)"].explanation["corrected"] == "-0.0896"
    assert r["10.2-Co(3,2)"].ours == pytest.approx(-17.84, abs=0.01)
    assert r["8.1-PO"].ours == pytest.approx(5.78, abs=0.01)
    assert r["8.2-ts"].ours == pytest.approx(2.33, abs=0.01)


def test_specifications_checked_on_the_nonlinear_simulations(rows) -> None:
    r = by_id(rows)
    assert r["11.1-alpha"].verdict == "reproduced" and r["11.1-alpha"].ours < 1.0
    assert r["11.2-tr"].ours < 1.5 and r["11.3-Vm"].ours < 10.0
    assert r["8.4-PU"].ours == pytest.approx(8.2, abs=0.05)
    assert r["5-PO"].ours == pytest.approx(10.0, rel=1e-3)


def test_figures_are_the_ones_the_thesis_describes() -> None:
    figs = thesis.figures()
    assert {"thesis-pv-step", "thesis-lag-bode", "thesis-lag-step", "thesis-lead-bode",
            "thesis-lead-step", "thesis-spg-pzmap", "thesis-spg-response", "thesis-sip-lqr"} == set(figs)
    for fig in figs.values():
        assert fig.axes and all(ax.has_data() for ax in fig.axes)
