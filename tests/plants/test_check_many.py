"""Parameters.check_many checks the fields' relations on whole columns: the same verdict, first bad
run and message as checking every set alone (``replace``), for each plant with such relations."""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.errors import ParameterError
from pendulab.plants import get_plant


def _one_by_one(params, columns):  # type: ignore[no-untyped-def]
    """The first set ``replace`` refuses, as 'run i: message' (None when every set passes)."""
    n = len(next(iter(columns.values())))
    for i in range(n):
        try:
            params.replace(**{k: float(v[i]) for k, v in columns.items()})
        except ParameterError as exc:
            return f"run {i}: {exc}"
    return None


CASES = {  # plant → the fields of a relation, each drawn around its value (some sets break it)
    "ip02-sip": ("Mp", "lp", "Ip"),
    "furuta": ("l2", "I2yy", "I1xx", "I2xx"),
    "ball-balancer": ("r_arm", "rb", "L_plate"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_columns_give_the_verdict_of_one_set_at_a_time(name: str) -> None:
    params = get_plant(name).params
    rng = np.random.default_rng(7)
    for trial in range(20):
        n = int(rng.integers(1, 40))
        spread = 0.05 if trial % 4 == 0 else 1.5  # mostly sets that pass, or many that break
        columns = {k: getattr(params, k) * (1.0 + rng.uniform(-spread, spread, n)) for k in CASES[name]}
        columns = {k: np.abs(v) + 1e-6 for k, v in columns.items()}
        want = _one_by_one(params, columns)
        if want is None:
            params.check_many(columns)
        else:
            with pytest.raises(ParameterError) as got:
                params.check_many(columns)
            assert str(got.value) == want
