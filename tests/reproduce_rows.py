"""Shared checks of the per-document reproduction tests."""

from __future__ import annotations

from pendulab.reproduce.compare import Row, parse_printed, printed_tolerance


def by_id(rows: list[Row]) -> dict[str, Row]:
    ids = [r.id for r in rows]
    assert len(ids) == len(set(ids)), f"duplicate row ids: {sorted({i for i in ids if ids.count(i) > 1})}"
    return {r.id: r for r in rows}


def verdicts(rows: list[Row], verdict: str) -> set[str]:
    return {r.id for r in rows if r.verdict == verdict}


def check_row_invariants(rows: list[Row]) -> None:
    """Every row is well formed: a numeric row's verdict follows from its error and tolerance, an
    explained row carries its explanation, and no row differs without a note."""
    for r in rows:
        assert r.verdict in ("reproduced", "differs-explained", "differs"), r
        if r.tolerance is not None:
            assert r.error is not None and r.ours is not None
            assert abs(r.error - (r.ours - parse_printed(r.published))) < 1e-9 * max(1, abs(r.ours))
            inside = abs(r.error) <= r.tolerance
            assert inside == (r.verdict == "reproduced"), r
        if r.verdict == "differs-explained":
            assert r.explanation is not None and r.explanation["reason"], r.id
            assert r.note, r.id
        if r.verdict == "differs":
            assert r.note, r.id


def assert_printed(row: Row, published: str) -> None:
    """The row compares against ``published`` and ours is within the printed-precision rule."""
    assert row.published == published
    assert isinstance(row.ours, float)
    assert abs(row.ours - parse_printed(published)) <= printed_tolerance(published), row
