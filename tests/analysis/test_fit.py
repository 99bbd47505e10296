"""NRMSE (dissertation eq. 200 = MATLAB goodnessOfFit 'NRMSE')."""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.analysis import nrmse
from pendulab.errors import ShapeError, SpecificationError


def test_perfect_fit_and_mean_fit() -> None:
    ref = np.sin(np.linspace(0, 6, 200))
    assert nrmse(ref, ref) == 1.0
    assert nrmse(np.full_like(ref, ref.mean()), ref) == pytest.approx(0.0, abs=1e-15)


def test_hand_computed_value() -> None:
    """ref = [0, 1, 2, 3], y = [0, 1, 2, 4]: ‖ref − y‖ = 1, ‖ref − 1.5‖ = √5 → 1 − 1/√5."""
    assert nrmse([0, 1, 2, 4], [0, 1, 2, 3]) == pytest.approx(1 - 1 / np.sqrt(5), rel=1e-15)


def test_columns_are_independent_signals() -> None:
    ref = np.column_stack([[0, 1, 2, 3], [1, 0, 1, 0]])
    y = np.column_stack([[0, 1, 2, 4], [1, 0, 1, 0]])
    out = nrmse(y, ref)
    assert out.shape == (2,)
    assert out[0] == pytest.approx(1 - 1 / np.sqrt(5)) and out[1] == 1.0


def test_bad_input() -> None:
    with pytest.raises(ShapeError):
        nrmse([1, 2, 3], [1, 2])
    with pytest.raises(ShapeError):
        nrmse([1, np.nan], [1, 2])
    with pytest.raises(SpecificationError, match="constant"):
        nrmse([1, 2, 3], [2, 2, 2])
