""""Run in the lab" on the design page opens the example that matches the design
(pendulab.web.scenarios.example_for_design): the same plant parameters — so the lab's re-design
from the link gives the page's gains — then the same method, family, sample time, a plain step."""

from __future__ import annotations

import pytest

from pendulab.design.registry import METHODS
from pendulab.plants import get_plant
from pendulab.web.scenarios import Catalog, example_for_design


@pytest.fixture(scope="module")
def catalog() -> Catalog:
    return Catalog()


@pytest.mark.parametrize(
    ("method", "plant", "preset", "params", "T", "want"),
    [
        ("pv", "ip02-cart", None, {}, None, "thesis_pv_position_step"),
        ("lag", "ip02-cart", None, {}, None, "thesis_lag_velocity"),
        ("pd", "ip02-cart", None, {}, None, "thesis_pv_position_step"),  # same family, a plain step
        ("lqr", "ip02-sip", None, {}, None, "thesis_sip_lqr"),
        ("place", "ip02-sip", None, {}, None, "thesis_sip_lqr"),  # not the free fall, not hanging
        ("lqr-i", "furuta", None, {}, None, "furuta_lqri_step"),  # the step, not the ramp
        ("tracking", "furuta", None, {}, None, "furuta_tracking_step"),
        ("lmi-decay", "ball-balancer", None, {}, None, "paper_ball_balancer_rho0"),
        ("motor-integral", "dc-motor", "slides", {"b": 1.0}, None, "slides_dc_motor_integral_b10"),
        ("motor-integral", "dc-motor", "slides", {"b": 1.0}, 2.5, "slides_dc_motor_discrete_T25"),
        ("motor-integral", "dc-motor", "slides", {"b": 0.5}, None, "slides_dc_motor_integral_b05"),
        ("motor-open-loop", "dc-motor", "slides", {"b": 1.0}, None, "slides_dc_motor_open_loop_b10"),
    ],
)
def test_the_example_a_design_runs_on(
    catalog: Catalog, method: str, plant: str, preset: str | None, params: dict[str, float],
    T: float | None, want: str,
) -> None:
    p = get_plant(plant, preset=preset)
    if params:
        p = p.with_params(**params)
    got = example_for_design(catalog, p, method, T)
    assert got is not None and got.name == want and got.exact, got
    assert got.title == catalog.get(want).title


def test_every_registry_example_design_has_an_example_of_its_very_plant(catalog: Catalog) -> None:
    for name, m in METHODS.items():
        p = get_plant(m.example.plant, preset=m.example.preset)
        if m.example.parameters:
            p = p.with_params(**m.example.parameters)
        got = example_for_design(catalog, p, name, m.example.sample_time)
        assert got is not None and got.exact, (name, got)


def test_a_plant_without_examples_and_one_whose_parameters_differ(catalog: Catalog) -> None:
    assert example_for_design(catalog, get_plant("double-pendulum-cart"), "lqr") is None
    cart = get_plant("ip02-cart").with_params(Beq=5.0)
    got = example_for_design(catalog, cart, "pv")
    assert got is not None and got.name == "thesis_pv_position_step" and not got.exact
    assert "Beq" in got.note and "that example's plant" in got.note
