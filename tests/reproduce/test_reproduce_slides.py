"""Slides 003 in the reproduction report."""

from __future__ import annotations

import pytest

from pendulab.reproduce import slides
from reproduce_rows import assert_printed, by_id, check_row_invariants, verdicts


@pytest.fixture(scope="module")
def rows():
    return slides.rows()


def test_rows_are_well_formed_and_none_differs_unexplained(rows) -> None:
    check_row_invariants(rows)
    assert verdicts(rows, "differs") == set()
    assert verdicts(rows, "differs-explained") == {"omega-xi", "cart-upright"}


def test_motor_and_discretization(rows) -> None:
    r = by_id(rows)
    for b in ("0.5", "1", "1.5"):
        assert_printed(r[f"motor-closed-b{b}"], "50")
    assert r["motor-open-b0.5"].ours == pytest.approx(100 / 1.5, rel=1e-6)
    assert r["motor-open-b1.5"].ours == pytest.approx(40.0, rel=1e-6)
    assert_printed(r["zoh-T2.5"], "0.625")
    assert r["disc-T0.25"].ours < 2.0 < r["disc-T2.5"].ours


def test_cart_pendulum(rows) -> None:
    r = by_id(rows)
    assert r["cart-stable"].verdict == "reproduced"
    assert r["cart-upright-linear"].verdict == "reproduced"
    # the nonlinear equations of the slides do not recover from 45°: a checked contradiction
    assert r["cart-upright"].verdict == "differs-explained"


def test_figures() -> None:
    assert set(slides.figures()) == {"slides-motor", "slides-discrete", "slides-cart-pendulum"}
