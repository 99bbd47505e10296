"""Generated code: written once per model to the cache, reused, and never needed at import."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from pendulab.errors import ShapeError
from pendulab.mechanics import codegen
from pendulab.mechanics.system import MechanicalSystem, coordinate, derive


def test_import_of_the_plant_library_does_not_load_sympy_or_control():
    code = (
        "import sys, pendulab.plants; "
        "print(any(m == 'sympy' or m.startswith('sympy.') for m in sys.modules), "
        "'control' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def _spring_mass():
    x = coordinate("x", "m", "position")
    m, k, b = sp.symbols("m k b", positive=True)
    F = sp.Symbol("F")
    xd = x.symbol.diff()
    return MechanicalSystem(
        name="spring-mass-test", coordinates=(x,), kinetic=m * xd**2 / 2,
        potential=k * x.symbol**2 / 2, dissipation=b * xd**2 / 2, forces=(F,), inputs=(F,),
        parameters=(m, k, b), outputs={"x": x.symbol},
    )


def test_spring_mass_generated_module(tmp_path, monkeypatch):
    monkeypatch.setenv("PENDULAB_CACHE_DIR", str(tmp_path))
    eom = derive(_spring_mass())
    src = codegen.generate_source(eom, codegen.StateLayout(("x", "x_dot")), ("m", "k", "b"),
                                  ("F",), ("x",))
    calls = []

    def make():
        calls.append(1)
        return src

    mod = codegen.load_or_generate("spring-mass-test", "k1", make)
    again = codegen.load_or_generate("spring-mass-test", "k1", make)
    assert calls == [1] and again.rhs is not None
    assert list(tmp_path.glob("*.py")) == [tmp_path / "spring_mass_test_k1.py"]
    dx = np.empty(2)
    assert mod.N_BASE == 3
    p = np.zeros(mod.N_P)
    p[:3] = [2.0, 8.0, 0.5]
    mod.derived(p)  # parameter-only subexpressions (1/m, k/m, ...) follow the parameters
    mod.rhs(np.array([0.1, -0.3]), np.array([1.0]), np.array([0.25]), p, dx)
    # m ẍ = F + w − k x − b ẋ
    assert dx[0] == -0.3
    assert dx[1] == pytest.approx((1.0 + 0.25 - 8.0 * 0.1 - 0.5 * -0.3) / 2.0, rel=1e-15)
    assert mod.energy(np.array([0.1, -0.3]), p) == pytest.approx(0.5 * 2 * 0.09 + 0.5 * 8 * 0.01)
    # a parameter change followed by derived() is seen by the rhs
    p[0] = 4.0
    mod.derived(p)
    mod.rhs(np.array([0.1, -0.3]), np.array([1.0]), np.array([0.25]), p, dx)
    assert dx[1] == pytest.approx((1.0 + 0.25 - 8.0 * 0.1 - 0.5 * -0.3) / 4.0, rel=1e-15)


def test_state_layout_must_list_every_state_once():
    eom = derive(_spring_mass())
    with pytest.raises(ShapeError, match="exactly once"):
        codegen.StateLayout(("x",)).index(eom)
    with pytest.raises(ShapeError, match="exactly once"):
        codegen.StateLayout(("x", "x_dot", "x")).index(eom)


def test_parameters_must_be_fields():
    eom = derive(_spring_mass())
    with pytest.raises(ShapeError, match="not fields"):
        codegen.generate_source(eom, codegen.StateLayout(("x", "x_dot")), ("m", "k"), ("F",), ())


def test_ignorable_coordinate_must_not_appear_by_position():
    q = coordinate("q", "C", ignorable=True)
    L = sp.Symbol("L", positive=True)
    sysm = MechanicalSystem(
        name="bad", coordinates=(q,), kinetic=L * q.symbol.diff() ** 2 / 2,
        potential=q.symbol**2, inputs=(), parameters=(L,),
    )
    with pytest.raises(ShapeError, match="ignorable"):
        derive(sysm)


def test_one_force_per_coordinate():
    x = coordinate("x", "m")
    with pytest.raises(ShapeError, match="one per coordinate"):
        MechanicalSystem(name="bad", coordinates=(x,), kinetic=x.symbol.diff() ** 2,
                         potential=sp.Integer(0), inputs=(), parameters=(),
                         forces=(sp.Integer(0), sp.Integer(0)))


def test_old_versions_of_a_generated_module_are_pruned(tmp_path, monkeypatch):
    import os
    import time

    monkeypatch.setenv("PENDULAB_CACHE_DIR", str(tmp_path))
    (tmp_path / "__pycache__").mkdir()
    old_t = time.time() - (codegen.PRUNE_AFTER_DAYS + 1) * 86400.0

    def make(name: str, age: float) -> None:
        (tmp_path / name).write_text("X = 1\n")
        os.utime(tmp_path / name, (age, age))

    make("toy_plant_" + "a" * 16 + ".py", old_t)  # an old version: pruned with its numba cache
    (tmp_path / "__pycache__" / ("toy_plant_" + "a" * 16 + ".rhs-10.py311.nbi")).write_text("")
    make("toy_plant_" + "b" * 16 + ".py", time.time())  # used recently (another install): kept
    make("toy_plant_2d_" + "c" * 16 + ".py", old_t)  # another name that shares the prefix: kept
    mod = codegen.load_or_generate("toy-plant", "d" * 16, lambda: "VALUE = 42\n")
    assert mod.VALUE == 42
    left = sorted(p.name for p in tmp_path.iterdir() if p.is_file())
    keep = ["toy_plant_2d_" + "c" * 16, "toy_plant_" + "b" * 16, "toy_plant_" + "d" * 16]
    assert left == [k + ".py" for k in keep]
    assert not list((tmp_path / "__pycache__").glob("toy_plant_aaaa*"))
