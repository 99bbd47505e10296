"""Bounded, cancellable runs and finite inputs (issue 17 item 2; issue 15 item 7's refusal).

The cost of a run is known before it starts (steps × sub-steps) and capped; a loop too stiff for
dt is refused naming the gain, unless its input is bounded (then it is sub-stepped by the
saturated loop's stiffness); a run stops on request from another thread or on Ctrl-C; a diverging
state stops the run with an event.  No timing is asserted: a run that did not stop would hang the
test until its generous join timeout and fail it.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from pendulab.control import StateFeedback
from pendulab.errors import Cancelled, ParameterError, SimulationError
from pendulab.plants import get_plant
from pendulab.sim import NonIdealities, OpenLoop, Simulator, simulate
from pendulab.sim import nonideal as ni
from pendulab.sim.batch import monte_carlo
from pendulab.sim.engine import MAX_SUBSTEPS

BB_TYPO = np.array([[1e30, 11.0, 3.29, -0.27]])  # issue 17: K1 typed as 1e30 (paper: 16.942)
BB_X0 = [0.05, 0.0, 0.0, 0.0]
SIP_K = np.array([[-44.72, 200.80, -49.77, 27.38]])


def _bb() -> object:
    return get_plant("ball-balancer", preset="paper")


def test_a_typed_huge_gain_with_saturation_runs_at_the_saturated_loops_stiffness() -> None:
    sat = NonIdealities(saturation=ni.Saturation(10.0))
    tr = simulate(_bb(), StateFeedback(BB_TYPO), x0=BB_X0, t_final=2.0, nonideal=sat)
    assert tr.metadata["substeps"] == 1  # the open-loop plant's stiffness at 1 ms, not 3.8e5
    assert tr.metadata["substep_rule"].startswith("saturated")
    assert tr.status == "running" and np.all(np.isfinite(tr.x))
    assert np.abs(tr.u).max() == pytest.approx(10.0)  # a relay between the bounds
    # a gain the linear zone can resolve keeps the closed-loop rule (no number changes)
    fine = simulate(_bb(), StateFeedback(np.array([[16.942, 10.999, 3.292, -0.267]])), x0=BB_X0, t_final=0.1)
    assert fine.metadata["substep_rule"] == "linearized closed loop"


def test_a_typed_huge_gain_without_a_bound_is_refused_naming_the_gain() -> None:
    with pytest.raises(SimulationError) as exc:
        Simulator(_bb(), StateFeedback(BB_TYPO), x0=BB_X0)
    msg = str(exc.value)
    assert "too stiff for dt=0.001 s" in msg and "from state 'd' to input 'Vm'" in msg
    assert "du/dx = -1e+30" in msg and f"at most {MAX_SUBSTEPS}" in msg and "sub-steps per step" in msg
    with pytest.raises(SimulationError, match="substeps=20000 must be"):
        Simulator(_bb(), StateFeedback(BB_TYPO), substeps=20_000)


def test_huge_or_non_finite_sample_times_are_refused() -> None:
    with pytest.raises(SimulationError, match=r"T=1e\+300 s is 1e\+303 steps"):
        simulate(_bb(), StateFeedback(BB_TYPO, sample_time=1e300), x0=BB_X0, t_final=1.0)
    with pytest.raises(SimulationError, match="sample"):
        simulate(_bb(), StateFeedback(BB_TYPO, sample_time=float("inf")), x0=BB_X0, t_final=1.0)


def test_a_run_whose_record_does_not_fit_is_refused_before_it_starts() -> None:
    law = StateFeedback(np.array([[16.942, 10.999, 3.292, -0.267]]))
    with pytest.raises(SimulationError) as exc:
        simulate(_bb(), law, x0=BB_X0, t_final=1e7)  # issue 15: "MemoryError: 820 GiB"
    msg = str(exc.value)
    assert "820 GiB" in msg and "record_stride=k" in msg and "take_rows" in msg
    # decimated, it fits, but 1e10 steps are over the cost budget: refused, naming it
    with pytest.raises(SimulationError, match=r"1e\+10 RK4 steps is over the budget max_cost=1e\+09"):
        simulate(_bb(), law, x0=BB_X0, t_final=1e7, record_stride=100_000)


def test_the_cost_budget_counts_sub_steps_and_runs() -> None:
    sim = Simulator(_bb(), None, x0=BB_X0, max_cost=1000)
    assert sim.cost(1000) == 1000 * sim.substeps
    with pytest.raises(SimulationError, match="max_cost=1e\\+03"):
        sim.advance(1001)
    assert sim.advance(1000) == 1000
    with pytest.raises(SimulationError, match="10 runs"):
        monte_carlo(_bb(), None, distributions={}, n_runs=10, t_final=0.2, max_cost=1000)
    with pytest.raises(SimulationError, match="max_cost=0"):
        Simulator(_bb(), None, max_cost=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x0": [np.nan, 0, 0, 0]}, "x0"),
        ({"dt": float("inf")}, "dt=inf"),
        ({"dt": float("nan")}, "dt=nan"),
    ],
)
def test_non_finite_inputs_are_refused(kwargs: dict, match: str) -> None:
    with pytest.raises((SimulationError, ParameterError), match=match):
        Simulator(_bb(), None, **kwargs)


def test_non_finite_gains_and_parameters_are_refused() -> None:
    with pytest.raises(ParameterError, match="non-finite"):  # the law refuses it first
        StateFeedback(np.array([[1.0, np.nan, 0.0, 0.0]]))

    class Overflowed(OpenLoop):  # a law whose realization overflowed: the law's realize refuses it
        def continuous(self, sig):  # type: ignore[no-untyped-def]
            A, B, C, D, aw, n = super().continuous(sig)
            D = D.copy()
            D[0, -1] = np.inf
            return A, B, C, D, aw, n

    with pytest.raises(ParameterError, match=r"matrix D has the entry inf at \[0, 4\]"):
        Simulator(_bb(), Overflowed())
    with pytest.raises(SimulationError, match="t_final=inf"):
        simulate(_bb(), None, t_final=float("inf"))
    sim = Simulator(_bb(), None)
    p0 = sim.p.copy()
    with pytest.raises(ParameterError):
        sim.set_parameter(sim.param_names[0], float("inf"))
    np.testing.assert_array_equal(sim.p, p0)


def test_a_diverging_state_stops_the_run_with_an_event() -> None:
    # u = -K x with an absurd discrete gain (the largest a law accepts): the first held command
    # overflows the plant
    law = StateFeedback(np.array([[-1e150, 0.0, 0.0, 0.0]]), sample_time=1e-3)
    sim = Simulator(_bb(), law, x0=BB_X0)
    assert sim.advance(500) == 0
    assert sim.status == "non-finite"
    evs, lost = sim.take_events()
    assert lost == 0 and len(evs) == 1
    ev = evs[0]
    assert ev.kind == "non-finite" and ev.t == pytest.approx(1e-3) and "diverged" in ev.reason
    assert np.all(np.isfinite(sim.x))  # the last finite state is kept
    assert sim.advance(10) == 0  # a stopped run stays stopped


def test_a_run_is_cancelled_from_another_thread() -> None:
    sim = Simulator(
        get_plant("ip02-sip", preset="long"), StateFeedback(SIP_K), x0=[0, 0.1, 0, 0], record_stride=1000
    )
    n = 50_000_000  # ~10 s of compiled work: the cancel must cut it short
    done: list[int] = []
    worker = threading.Thread(target=lambda: done.append(sim.advance(n)))
    worker.start()
    while sim.k == 0 and worker.is_alive():
        threading.Event().wait(0.01)
    sim.cancel()
    worker.join(timeout=60)
    assert not worker.is_alive() and done and 0 < done[0] < n
    assert sim.cancelled and sim.k == done[0] and sim.status == "running"
    assert sim.advance(10) == 0  # cancelled until resumed
    sim.resume()
    assert sim.advance(10) == 10
    tr = sim.trajectory()
    assert tr.t[-1] == pytest.approx(sim.t)


def test_simulate_and_monte_carlo_raise_cancelled_when_their_event_is_set() -> None:
    stop = threading.Event()
    stop.set()
    with pytest.raises(Cancelled, match="simulate cancelled"):
        simulate(_bb(), None, t_final=1.0, cancel=stop)
    with pytest.raises(Cancelled, match="0 of 4 runs"):
        monte_carlo(_bb(), None, distributions={}, n_runs=4, t_final=0.5, cancel=stop)
    with pytest.raises(SimulationError, match="threading.Event"):
        Simulator(_bb(), None, cancel=True)  # type: ignore[arg-type]


def test_sliced_kernel_calls_give_the_same_run_bit_for_bit() -> None:
    from pendulab.sim import engine

    plant = get_plant("ip02-sip", preset="long")
    law = StateFeedback(SIP_K, sample_time=2e-3)
    chain = NonIdealities(noise=ni.Noise({"alpha": 1e-4}), saturation=ni.Saturation(5.0))
    whole = simulate(plant, law, x0=[0, 0.1, 0, 0], t_final=2.0, nonideal=chain, seed=3)
    old = engine.SLICE_COST
    try:
        engine.SLICE_COST = 37  # slices of 37 steps
        sliced = simulate(plant, law, x0=[0, 0.1, 0, 0], t_final=2.0, nonideal=chain, seed=3)
        mc = monte_carlo(plant, law, distributions={}, n_runs=3, t_final=2.0, x0=[0, 0.1, 0, 0],
                         nonideal=chain, keep_states=True, block=3, seed=3)  # fmt: skip
    finally:
        engine.SLICE_COST = old
    np.testing.assert_array_equal(whole.x, sliced.x)
    np.testing.assert_array_equal(whole.y, sliced.y)
    ref = monte_carlo(plant, law, distributions={}, n_runs=3, t_final=2.0, x0=[0, 0.1, 0, 0],
                      nonideal=chain, keep_states=True, block=3, seed=3)  # fmt: skip
    assert mc.x is not None and ref.x is not None
    np.testing.assert_array_equal(mc.x, ref.x)


#: a 2e7-step SIP run (tests/data: shared with tests/cli/test_daemon.py and benchmarks/cli_latency.py)
LONG_RUN = Path(__file__).resolve().parents[1] / "data" / "sip_long_run.toml"


# The child runs the scenario shortly once (imports, the plant's kernel), then runs it long and
# says "running" when the first slice of that run's compiled loop has returned: the signal is sent
# only then, so it lands inside the run's slice loop (2e7 steps: 100 slices, seconds of compiled
# work) and tests the run's cancellation, not the start-up.  (A Ctrl-C in the set-up: below.)
CHILD = """
import sys
from pendulab.cli import main
from pendulab.sim.engine import Simulator
main(["simulate", sys.argv[1], "--duration", "0.01", "--json"])
one_slice = Simulator._slice
def announce(self, n_steps):
    got = one_slice(self, n_steps)
    Simulator._slice = one_slice
    print("running", self.k, flush=True)
    return got
Simulator._slice = announce
sys.exit(main(["simulate", sys.argv[1]]))
"""


def _interrupt(args: list[str], until: str) -> tuple[int, str, str]:
    """Start a child, wait for a line starting with ``until`` on its stdout, send SIGINT.

    The child gets SIGINT's default disposition, as a terminal's foreground command has it: a
    command started in the background by a shell without job control (``cmd &`` in a script, as a
    CI runner may start the suite) inherits SIGINT ignored, and Python then installs no
    KeyboardInterrupt at all — the Ctrl-C under test would never be raised.
    """
    proc = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        seen = []
        while (line := proc.stdout.readline()) and not line.startswith(until):
            seen.append(line)
        assert line.startswith(until), f"the child ended before {until!r}: {seen}"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    return proc.returncode, line + out, err


def test_ctrl_c_interrupts_a_long_cli_simulation() -> None:
    code, out, err = _interrupt([sys.executable, "-c", CHILD, str(LONG_RUN)], "running")
    steps_done = int(out.split()[1])
    assert 0 < steps_done < 20_000_000, out  # one slice done, the run going on
    assert code == 130, (out, err)
    assert err.strip() == "pendulab: interrupted", err
    assert "Traceback" not in err


# the child is interrupted while the parser is built (a command's set-up, before any run)
CHILD_SETUP = """
import sys
import pendulab.cli as cli
build = cli.build_parser
def slow_build(*args, **kwargs):
    print("building", flush=True)
    import time
    time.sleep(60)
    return build(*args, **kwargs)
cli.build_parser = slow_build
sys.exit(cli.main(["plants"]))
"""


def test_ctrl_c_while_the_cli_builds_its_parser_is_clean() -> None:
    code, out, err = _interrupt([sys.executable, "-c", CHILD_SETUP], "building")
    assert code == 130, (out, err)
    assert err.strip() == "pendulab: interrupted", err
