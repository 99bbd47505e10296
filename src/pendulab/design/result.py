"""The frozen result every classical design returns.

A :class:`DesignResult` keeps what a student writes on paper: the method, the gains, every
intermediate value of the source's derivation with its unit and equation number, the controller law
as text, the closed loop as a ``control.StateSpace`` (reference → outputs), and a table of
*achieved versus specified* rows computed on that closed loop. A missed specification is a row with
``met = False``: it is reported, never hidden.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

__all__ = ["Quantity", "SpecCheck", "DesignResult", "jsonable", "frozen_mapping"]

Relation = Literal["<=", ">=", "=="]


def jsonable(x: Any) -> Any:
    """Convert numbers, arrays and complex values to plain JSON types.

    Complex → ``{"re": …, "im": …}``; ±inf → ``"inf"`` / ``"-inf"``; NaN → None.
    """
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return [jsonable(v) for v in x.tolist()]
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (complex, np.complexfloating)):
        c = complex(x)
        if c.imag == 0.0:
            return jsonable(c.real)
        return {"re": jsonable(c.real), "im": jsonable(c.imag)}
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        f = float(x)
        if math.isnan(f):
            return None
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return f
    if x is None or isinstance(x, str):
        return x
    return str(x)


def frozen_mapping(items: Iterable[tuple[str, Any]] | Mapping[str, Any]) -> Mapping[str, Any]:
    """An insertion-ordered read-only mapping."""
    return MappingProxyType(dict(items))


@dataclass(frozen=True)
class Quantity:
    """One intermediate value of a derivation: value, SI unit ("–" if none), equation reference."""

    value: Any
    unit: str
    equation: str

    def to_dict(self) -> dict[str, Any]:
        return {"value": jsonable(self.value), "unit": self.unit, "equation": self.equation}


@dataclass(frozen=True)
class SpecCheck:
    """One row of the achieved-versus-specified table.

    relation: ``"<="`` (achieved must not exceed), ``">="``, or ``"=="`` (equal within the relative
    tolerance ``rtol`` plus the absolute ``atol``). ``achieved`` is None when the closed loop does
    not have the quantity (e.g. no peak); the row is then not met unless the spec is an upper
    bound on something absent (``absent_meets=True``, e.g. "PO ≤ 5 %" with no overshoot peak).
    """

    name: str
    relation: Relation
    specified: float
    achieved: float | None
    unit: str
    rtol: float = 1e-3
    note: str = ""
    absent_meets: bool = False
    atol: float = 0.0

    @property
    def met(self) -> bool:
        a = self.achieved
        if a is None:
            return self.absent_meets
        tol = self.rtol * abs(self.specified) + self.atol
        if self.relation == "<=":
            return a <= self.specified + tol
        if self.relation == ">=":
            return a >= self.specified - tol
        return abs(a - self.specified) <= tol

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "relation": self.relation,
            "specified": jsonable(self.specified),
            "achieved": jsonable(self.achieved),
            "unit": self.unit,
            "rtol": self.rtol,
            "atol": self.atol,
            "met": self.met,
            "note": self.note,
        }


@dataclass(frozen=True)
class DesignResult:
    """Base class of the design results (each family subclasses it to build its controller law).

    Attributes
    ----------
    method: name of the method (e.g. ``"pv"``, ``"lag"``).
    source: the document and chapter followed (e.g. ``"thesis 000, ch. 5"``).
    gains: the designed gains by name (floats or arrays), ordered.
    intermediate: name → :class:`Quantity`, every intermediate value of the derivation, ordered.
    law: the controller law as text, with its sign convention.
    closed_loop: ``control.StateSpace`` from the reference to the named outputs (output 0 is the
        controlled variable; the control input is also an output when the law is proper).
    checks: the achieved-versus-specified rows.
    notes: remarks (misprints found, documented shortfalls).
    response: :class:`~pendulab.analysis.metrics.StepMetrics` of output 0 for a unit step of the
        reference, computed on the linear closed loop (None when not meaningful).
    """

    method: str
    source: str
    gains: Mapping[str, Any]
    intermediate: Mapping[str, Quantity]
    law: str
    closed_loop: Any
    checks: tuple[SpecCheck, ...]
    notes: tuple[str, ...] = field(default=())
    response: Any = None

    @property
    def met(self) -> bool:
        """True when every specification row is met."""
        return all(c.met for c in self.checks)

    def misses(self) -> tuple[SpecCheck, ...]:
        """The rows that are not met."""
        return tuple(c for c in self.checks if not c.met)

    def check(self, name: str) -> SpecCheck:
        """The row called ``name`` (KeyError naming the available rows otherwise)."""
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check {name!r}; available: {', '.join(c.name for c in self.checks)}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable summary (the closed loop as its poles, outputs and matrices)."""
        cl = self.closed_loop
        return {
            "method": self.method,
            "source": self.source,
            "gains": jsonable(dict(self.gains)),
            "intermediate": {k: q.to_dict() for k, q in self.intermediate.items()},
            "law": self.law,
            "closed_loop": {
                "inputs": list(cl.input_labels),
                "outputs": list(cl.output_labels),
                "poles": jsonable(np.asarray(cl.poles())),
                "A": jsonable(np.asarray(cl.A)),
                "B": jsonable(np.asarray(cl.B)),
                "C": jsonable(np.asarray(cl.C)),
                "D": jsonable(np.asarray(cl.D)),
            },
            "checks": [c.to_dict() for c in self.checks],
            "met": self.met,
            "notes": list(self.notes),
            "response": None if self.response is None else jsonable(self.response.to_dict()),
        }
