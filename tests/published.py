"""Comparison with numbers printed in the source documents.

A printed number carries its precision: "−26.1093" is known to ±0.00005. A reproduction passes
when ours is within 0.1 % of the printed value or within half a unit of its last printed digit,
whichever is larger — the same rule for every table in the test suite and for the reproduction
report: the rule lives in :mod:`pendulab.reproduce.compare`, and the tests import it from there.
"""

from __future__ import annotations

from pendulab.reproduce.compare import assert_matches_printed, printed_tolerance

__all__ = ["assert_matches_printed", "printed_tolerance"]
