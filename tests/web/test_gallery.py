"""The gallery's published values: each example mapped deliberately to the reproduction report's
rows about its experiment (every mapped row exists, every example has rows or says why it has
none), the worker that computes them, and the cards in a real browser showing the document's value
beside pendulab's."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout
from functools import cache
from typing import Any

import pytest

from pendulab.web.published import NONE, ROWS_OF, SOURCE_ORDER, compute, main
from pendulab.web.scenarios import Catalog


@cache
def _rows(source: str) -> dict[str, dict[str, Any]]:
    return {r["id"]: r for r in compute(source)}


def test_every_example_has_published_rows_or_says_why_it_has_none() -> None:
    names = set(Catalog().names())
    assert names == set(ROWS_OF) | set(NONE), (names ^ (set(ROWS_OF) | set(NONE)))
    assert not set(ROWS_OF) & set(NONE)
    assert all(ROWS_OF[n] for n in ROWS_OF) and all(NONE[n].strip() for n in NONE)


@pytest.mark.slow
def test_every_mapped_row_is_a_row_of_the_report() -> None:
    for name, refs in ROWS_OF.items():
        assert len({(r.source, r.id) for r in refs}) == len(refs), name  # no row twice on a card
        for r in refs:
            assert r.source in SOURCE_ORDER, (name, r)
            assert r.id in _rows(r.source), f"{name}: {r.source} has no row {r.id!r}"
            assert r.label.strip()


def test_the_worker_prints_one_line_per_document_and_reports_a_failure() -> None:
    out = io.StringIO()
    with redirect_stdout(out):
        assert main(["slides", "no-such-document", "--json"]) == 0
    lines = [json.loads(x) for x in out.getvalue().splitlines()]
    assert [x["source"] for x in lines] == ["slides", "no-such-document"]
    ids = {r["id"] for r in lines[0]["rows"]}
    assert {"motor-closed-b1", "zoh-T2.5", "cart-upright"} <= ids
    assert "unknown source" in lines[1]["error"]


def test_pendulabs_value_is_shown_to_the_printed_precision_and_four_digits() -> None:
    from pendulab.web.pages.gallery import ours_text, published_text

    row = {"published": "10", "ours": 9.9612, "unit": "%"}
    assert ours_text(row) == "9.961 %" and published_text(row) == "10 %"
    assert ours_text({"published": "274.62", "ours": 274.7208, "unit": "V/m"}) == "274.72 V/m"
    assert ours_text({"published": "0,0046", "ours": 0.00460987, "unit": ""}) == "0.004610"
    assert ours_text({"published": "|α| ≤ 1", "ours": 0.81781, "unit": "deg"}) == "0.8178 deg"
    assert ours_text({"published": "feasible", "ours": "feasible", "unit": ""}) == "feasible"
    assert published_text({"published": "|α| ≤ 1", "unit": "deg"}) == "|α| ≤ 1 deg"


@pytest.mark.slow
def test_the_cards_show_the_documents_values_beside_pendulabs(page: Any, server: Any) -> None:
    from pendulab.web.pages.gallery import ours_text, published_text

    p = page.page
    p.goto(server.url + "/")
    card = p.locator("[data-scenario='thesis_pv_position_step']")
    card.locator("[data-row='5-Kp'] [data-ours]").wait_for(timeout=180000)
    thesis = _rows("thesis")
    for rid in ("5-Kp", "5-Kv", "5-PO", "5-tp"):
        tr = card.locator(f"[data-row='{rid}']")
        assert tr.locator("[data-printed]").inner_text() == published_text(thesis[rid])
        assert tr.locator("[data-ours]").inner_text() == ours_text(thesis[rid])
        assert tr.get_attribute("data-verdict") == thesis[rid]["verdict"]
    assert card.locator("[data-row='5-Kp'] [data-printed]").inner_text() == "274.62 V/m"
    # every card fills in: its rows, or the reason the documents print none
    p.wait_for_function("!document.querySelector('[data-computing]')", timeout=180000)
    shown = p.locator("[data-published]").count()
    assert shown == len(ROWS_OF)
    for name in NONE:
        assert "Beyond the documents" in p.locator(f"[data-published-none='{name}']").inner_text()
    # a row that differs for a checked reason says so on hover
    tip = p.locator("[data-scenario='paper_ball_balancer_rho3'] [data-row='K-rho3-1']").get_attribute("title")
    assert "Theorem 2" in tip and "explained" in tip
    page.shot("gallery-published")
