"""Dissertation 002 in the reproduction report."""

from __future__ import annotations

import pytest

from pendulab.reproduce import furuta
from reproduce_rows import assert_printed, by_id, check_row_invariants, verdicts


@pytest.fixture(scope="module")
def rows():
    return furuta.rows()


def test_rows_are_well_formed(rows) -> None:
    check_row_invariants(rows)


def test_only_the_open_rows_differ_unexplained(rows) -> None:
    # Table 7's LQR-I Mp, tr, tp, ts are not reproduced and not explained (furuta.OPEN); any other
    # unexplained difference is a failure, and an open row that starts to reproduce must leave OPEN
    assert verdicts(rows, "differs") == set(furuta.OPEN)
    for rid in furuta.OPEN:
        assert furuta.OPEN[rid] in by_id(rows)[rid].note


@pytest.mark.parametrize("rid, published", [
    ("182-A(3,2)", "36.8369"), ("183-B(3)", "202.016"), ("190-K1-2", "-1.7318"), ("191-K2", "-0.1990"),
    ("196-K1-2", "2.5781"), ("197-K2", "0.8165"), ("198-K1-4", "2.5642"), ("199-K2", "0.8165"),
    ("6.2-eig-VP--9.3798", "-9.3798"), ("T7-tracking-td", "1.049"), ("T7-lqri-td", "0.696"),
    ("6.1-tau-max", "0.74"),
])
def test_published_numbers(rows, rid: str, published: str) -> None:
    r = by_id(rows)[rid]
    assert_printed(r, published)
    assert r.verdict == "reproduced"


def test_explained_rows(rows) -> None:
    r = by_id(rows)
    assert r["C-A32"].verdict == "differs-explained"  # appendix sign misprint
    assert r["187-B(1)"].verdict == "differs-explained"  # ADAMS arm length
    assert {k for k in r if k.startswith("6.2-eig-formulations")} <= verdicts(rows, "differs-explained")
    nrmse = [r[f"{t}-{m}"] for t in ("5", "6") for m in furuta.MODEL_NAMES]
    assert all(x.verdict == "differs-explained" for x in nrmse)
    assert all(0.5 < x.ours < 0.7 for x in nrmse)


def test_figures() -> None:
    figs = furuta.figures()
    assert {"furuta-step", "furuta-square", "furuta-sine", "furuta-ramp", "furuta-dist",
            "furuta-models-tracking", "furuta-models-lqri"} == set(figs)
