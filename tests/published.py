"""Comparison with numbers printed in the source documents.

A printed number carries its precision: "−26.1093" is known to ±0.00005. A reproduction passes
when ours is within 0.1 % of the printed value or within half a unit of its last printed digit,
whichever is larger — the same rule for every table in the test suite.
"""

from __future__ import annotations

import numpy as np


def _decimals(text: str) -> int:
    text = text.strip().replace("−", "-")
    mant = text.lower().split("e")[0]
    return len(mant.split(".")[1]) if "." in mant else 0


def printed_tolerance(text: str, rel: float = 1e-3) -> float:
    value = float(text.replace("−", "-"))
    exp = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    return max(rel * abs(value), 0.5 * 10.0 ** (exp - _decimals(text)))


def assert_matches_printed(ours: object, printed: list[str] | list[list[str]] | str,
                           rel: float = 1e-3, what: str = "") -> None:
    """Assert every entry of ``ours`` matches the printed strings (see the module docstring)."""
    p = np.array(printed, dtype=object)
    o = np.asarray(ours, dtype=float)
    assert o.shape == p.shape, f"{what}: shape {o.shape} vs printed {p.shape}"
    bad = []
    for idx in np.ndindex(p.shape):
        text = str(p[idx])
        value = float(text.replace("−", "-"))
        tol = printed_tolerance(text, rel)
        if not abs(o[idx] - value) <= tol:
            bad.append(f"{idx}: ours {o[idx]:.6g}, printed {text} (±{tol:.2g})")
    assert not bad, f"{what} differs from the document:\n" + "\n".join(bad)
