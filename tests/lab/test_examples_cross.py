"""Every example scenario runs in a lab worker process: its LabScenario survives the pipe.

The browser lab runs each tab's session in a worker process (SessionManager's default), so the
scenario — plant, controller, reference, supervisor — is pickled to get there.  A controller that
does not pickle (python-control's StateSpace holds lambdas: the phase-lag velocity example,
thesis_lag_velocity, once said "the scenario cannot run in the lab") is found here, for every
example, without starting a server.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from pendulab.lab import LabRun
from pendulab.web.scenarios import Catalog, lab_scenario

CATALOG = Catalog()


@pytest.mark.parametrize("name", [e.name for e in CATALOG])
def test_example_scenario_crosses_to_a_worker_and_runs_the_same(name):
    sc = lab_scenario(CATALOG.load(name), name=name).scenario
    back = pickle.loads(pickle.dumps(sc))
    here, there = LabRun(sc, seed=1), LabRun(back, seed=1)
    for r in (here, there):
        r.keep_rows = False
        r.advance_to(50)
    assert here.k == there.k
    np.testing.assert_array_equal(here.last_row, there.last_row)
