"""The table of design methods shared by the scenario loader and ``pendulab design``.

One :class:`Method` per name (``"pv"``, ``"lag"``, ``"lqr-i"`` …) says which function of
:mod:`pendulab.design` it calls, which specification options it takes (name, kind, unit, admissible
range, default, help), how it gets the model it needs from a plant (a SISO transfer function of one
state or output, or the linearization's (A, B)), and how the designed gains become a control law
that runs in the engine. The scenario models (:mod:`pendulab.scenario.models`) and the CLI flags
(:mod:`pendulab.cli.design`) are both generated from these options, so a method is added here once.

Every design is summarized as a :class:`DesignReport`: the gains, every intermediate value with its
unit and equation reference, and the achieved-versus-specified rows — the same view for the
classical designs (which return :class:`pendulab.design.DesignResult`) and for the matrix designs
(LQR, LQR-I, tracking, LMI), whose own results keep their values as fields with ``references``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..errors import DesignError, ScenarioError, UnknownNameError, did_you_mean

__all__ = [
    "METHODS",
    "DesignReport",
    "Entry",
    "Method",
    "Option",
    "get_method",
    "run_design",
]

Kind = Literal["float", "int", "floats", "matrix", "poles", "names", "choice", "name"]

#: the discretization maps a law may use (pendulab.control and pendulab.design.discretize)
DISCRETIZATIONS = ("zoh", "tustin", "euler")


@dataclass(frozen=True)
class Option:
    """One specification option of a method.

    ``name`` is the scenario key and, with dashes for underscores, the CLI flag (``pm_deg`` →
    ``--pm-deg``). ``kind``: ``float``/``int`` (bounds ``gt``, ``ge``, ``lt``, ``le``), ``floats``
    (a vector; ``allow_inf`` for Bryson's unweighted states), ``matrix`` (a scalar, a vector read
    as a diagonal, or a list of rows), ``poles`` (numbers or complex strings such as ``"-1+2j"``),
    ``names`` (state or output names), ``name`` (one state or output name), ``choice``
    (one of ``choices``). ``default`` None with ``required`` False means "not given".
    """

    name: str
    kind: Kind
    help: str
    unit: str = ""
    required: bool = False
    default: Any = None
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[str, ...] = ()
    allow_inf: bool = False
    length: int | None = None

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    def range_text(self) -> str:
        """The admissible range as text, e.g. ``0 < po < 100``."""
        lo = f"{self.gt:g} < " if self.gt is not None else (f"{self.ge:g} ≤ " if self.ge is not None else "")
        hi = f" < {self.lt:g}" if self.lt is not None else (f" ≤ {self.le:g}" if self.le is not None else "")
        if not lo and not hi:
            return ""
        return f"{lo}{self.name}{hi}"


@dataclass(frozen=True)
class Entry:
    """One intermediate value of a design: value, unit, equation reference."""

    name: str
    value: Any
    unit: str
    equation: str


@dataclass(frozen=True)
class DesignReport:
    """What ``pendulab design`` prints: the same view of every design method.

    ``design`` is the design package's own result object (``.controller()``, ``.to_dict()``).
    ``checks`` are dictionaries with name, relation, specified, achieved, unit, met, note.
    """

    method: str
    function: str
    source: str
    law: str
    gains: Mapping[str, Any]
    intermediate: tuple[Entry, ...]
    checks: tuple[Mapping[str, Any], ...]
    notes: tuple[str, ...]
    design: Any
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def met(self) -> bool:
        return all(bool(c["met"]) for c in self.checks)

    def to_dict(self) -> dict[str, Any]:
        from ..design.result import jsonable

        return {
            "method": self.method,
            "function": self.function,
            "source": self.source,
            "law": self.law,
            "gains": jsonable(dict(self.gains)),
            "intermediate": {
                e.name: {"value": jsonable(e.value), "unit": e.unit, "equation": e.equation}
                for e in self.intermediate
            },
            "checks": [jsonable(dict(c)) for c in self.checks],
            "met": self.met,
            "notes": list(self.notes),
            **{k: jsonable(v) for k, v in self.extra.items()},
        }


@dataclass(frozen=True)
class Method:
    """A design method: its options, the design call and the law it gives."""

    name: str
    summary: str
    function: str
    options: tuple[Option, ...]
    design: Callable[[Any, Mapping[str, Any]], DesignReport]
    law: Callable[[DesignReport, Any, Mapping[str, Any], float | None, str], Any]
    example: str
    #: dlqr designs *at* the sample time: the controller's sample_time is required and passed on
    needs_sample_time: bool = False

    def option(self, name: str) -> Option:
        for o in self.options:
            if o.name == name:
                return o
        raise KeyError(name)


# ----------------------------------------------------------------------------- plant models


def _state_or_output_row(plant: Any, name: str, key: str) -> np.ndarray:
    """Row c (n_x,) selecting a state, or a plant output (its row of the linearized C)."""
    if name in plant.state_names:
        row = np.zeros(plant.n_x)
        row[plant.state_names.index(name)] = 1.0
        return row
    if name in plant.output_names:
        C = np.asarray(plant.linearize().C, dtype=float)
        return C[plant.output_names.index(name)].copy()
    allowed = list(plant.state_names) + [n for n in plant.output_names if n not in plant.state_names]
    raise ScenarioError(
        f"{key} = {name!r} is not a state or output of {plant.name}{did_you_mean(name, allowed)}"
    )


def _first_position(plant: Any) -> str:
    q = [i for i in getattr(plant, "q_index", ()) if i is not None]
    return str(plant.state_names[q[0]] if q else plant.state_names[0])


def _first_velocity(plant: Any) -> str:
    qd = [i for i in getattr(plant, "qd_index", ()) if i is not None]
    return str(plant.state_names[qd[0]] if qd else plant.state_names[0])


def _siso(plant: Any, output: str, key: str = "output") -> Any:
    """The plant's linearization from its (single) input to ``output`` as a StateSpace."""
    import control

    if plant.n_u != 1:
        raise DesignError(f"this method is single-input; {plant.name} has inputs {plant.input_names}")
    lin = plant.linearize()
    row = _state_or_output_row(plant, output, key).reshape(1, -1)
    return control.ss(lin.A, lin.B, row, np.zeros((1, 1)))


def _ab(plant: Any) -> tuple[np.ndarray, np.ndarray]:
    lin = plant.linearize()
    return np.asarray(lin.A, dtype=float), np.asarray(lin.B, dtype=float)


def _selection(plant: Any, names: Sequence[str] | None, key: str) -> np.ndarray:
    """E (p, n_x) tracking the named states/outputs (default: the first output)."""
    chosen = list(names) if names else [plant.output_names[0]]
    return np.vstack([_state_or_output_row(plant, n, key) for n in chosen])


def _as_weight(value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    return np.diag(arr) if arr.ndim == 1 else np.atleast_2d(arr)


def _poles(values: Sequence[Any]) -> np.ndarray:
    return np.array([complex(v) for v in values], dtype=complex)


# ----------------------------------------------------------------------------- reports


def _from_result(name: str, function: str, res: Any, extra: Mapping[str, Any] | None = None) -> DesignReport:
    """Report of a :class:`pendulab.design.DesignResult`."""
    return DesignReport(
        method=name,
        function=function,
        source=res.source,
        law=res.law,
        gains=dict(res.gains),
        intermediate=tuple(Entry(k, q.value, q.unit, q.equation) for k, q in res.intermediate.items()),
        checks=tuple(c.to_dict() for c in res.checks),
        notes=tuple(res.notes),
        design=res,
        extra=dict(extra or {}),
    )


def _ref(references: Mapping[str, str], fieldname: str) -> str:
    for key, text in references.items():
        if fieldname in [k.strip() for k in key.split(",")]:
            return text
    return ""


def _check(
    name: str, relation: str, specified: float, achieved: float, unit: str, *, met: bool, note: str = ""
) -> dict[str, Any]:
    return {
        "name": name,
        "relation": relation,
        "specified": specified,
        "achieved": achieved,
        "unit": unit,
        "met": bool(met),
        "note": note,
    }


def _stable_check(
    poles: np.ndarray, *, bound: float = 0.0, what: str = "max Re(closed-loop poles)"
) -> dict[str, Any]:
    worst = float(np.max(np.asarray(poles).real))
    rel = "<" if bound == 0.0 else "<="
    return _check(
        what, rel, bound, worst, "1/s", met=worst < bound if bound == 0.0 else worst <= bound + 1e-9
    )


def _pole_match(achieved: np.ndarray, desired: np.ndarray) -> dict[str, Any]:
    from scipy.optimize import linear_sum_assignment

    a, d = np.asarray(achieved, dtype=complex), np.asarray(desired, dtype=complex)
    cost = np.abs(a[:, None] - d[None, :])
    r, c = linear_sum_assignment(cost)
    err = float(cost[r, c].max())
    scale = max(1.0, float(np.max(np.abs(d))))
    return _check("closed-loop poles = desired (max |error|)", "<=", 0.0, err, "1/s", met=err <= 1e-6 * scale)


def _fields_report(
    name: str,
    function: str,
    res: Any,
    *,
    source: str,
    law: str,
    gains: Mapping[str, Any],
    fields: Sequence[tuple[str, str]],
    checks: Sequence[Mapping[str, Any]],
    notes: Sequence[str] = (),
) -> DesignReport:
    refs = getattr(res, "references", {}) or {}
    inter = tuple(Entry(f, getattr(res, f), unit, _ref(refs, f)) for f, unit in fields)
    return DesignReport(name, function, source, law, dict(gains), inter, tuple(checks), tuple(notes), res)


# ----------------------------------------------------------------------------- designs

_PO = Option("po", "float", "percent overshoot PO", "%", required=True, gt=0.0, lt=100.0)
_TP = Option("tp", "float", "peak time tp", "s", required=True, gt=0.0)
_TS = Option("ts", "float", "settling time ts", "s", required=True, gt=0.0)
_WC = Option("wc", "float", "gain crossover frequency ωc of the open loop", "rad/s", required=True, gt=0.0)
_PM = Option("pm_deg", "float", "phase margin", "deg", required=True, gt=0.0, lt=180.0)
_Q = Option("q", "matrix", "state weight Q (a vector is the diagonal)", required=True)
_R = Option("r", "matrix", "input weight R (a number for one input)", required=True)
_TRACK = Option("track", "names", "tracked states/outputs w = E x (default: the first output)")
_SETPOINT = Option(
    "setpoint",
    "name",
    "state the reference sets: u = −K(x − r·e_i), i.e. N = K[:, i] (default: no reference)",
)
_SOLVER = Option("solver", "choice", "LMI solver (default: Clarabel, then SCS)", choices=("CLARABEL", "SCS"))
_BOUND_X0 = Option(
    "bound_x0", "floats", "initial state for the guaranteed input bound (Boyd et al. 1994, sec. 7.2.3)"
)
_U_MAX = Option("u_max", "float", "required bound on |u(t)| from bound_x0", gt=0.0)


def _output(default: str) -> Option:
    return Option("output", "name", f"controlled state or output (default: {default})")


def _siso_output(plant: Any, opts: Mapping[str, Any], velocity: bool) -> str:
    out = opts.get("output")
    if out is None:
        out = _first_velocity(plant) if velocity else _first_position(plant)
    return str(out)


def _design_pv(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import pv_design

    out = _siso_output(plant, o, velocity=False)
    res = pv_design(plant=_siso(plant, out), overshoot_pct=o["po"], peak_time=o["tp"])
    return _from_result("pv", "pendulab.design.pv_design", res, {"output": out})


def _design_pd(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import pd_design

    out = _siso_output(plant, o, velocity=False)
    res = pd_design(plant=_siso(plant, out), overshoot_pct=o["po"], peak_time=o["tp"])
    return _from_result("pd", "pendulab.design.pd_design", res, {"output": out})


def _design_pid(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import pid_design

    out = _siso_output(plant, o, velocity=False)
    factors = tuple(o.get("extra_pole_factors") or (5.0, 10.0))
    res = pid_design(
        plant=_siso(plant, out),
        overshoot_pct=o["po"],
        peak_time=o["tp"],
        extra_pole_factors=(float(factors[0]), float(factors[1])),
    )
    return _from_result("pid", "pendulab.design.pid_design", res, {"output": out})


def _design_lag(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import lag_compensator

    out = _siso_output(plant, o, velocity=True)
    res = lag_compensator(
        plant=_siso(plant, out), ess_max=o["ess"], crossover=o["wc"], phase_margin_deg=o["pm_deg"]
    )
    return _from_result("lag", "pendulab.design.lag_compensator", res, {"output": out})


def _design_lead(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import lead_compensator

    out = _siso_output(plant, o, velocity=True)
    res = lead_compensator(plant=_siso(plant, out), crossover=o["wc"], phase_margin_deg=o["pm_deg"])
    return _from_result("lead", "pendulab.design.lead_compensator", res, {"output": out})


def _design_motor_integral(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import integral_speed_control

    out = _siso_output(plant, o, velocity=True)
    res = integral_speed_control(plant=_siso(plant, out), ki=o["ki"], reference=o["reference"])
    return _from_result("motor-integral", "pendulab.design.integral_speed_control", res, {"output": out})


def _design_motor_open_loop(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import open_loop_voltage

    out = _siso_output(plant, o, velocity=True)
    G = _siso(plant, out)
    r = float(o["reference"])
    v0 = open_loop_voltage(plant=G, reference=r)
    g0 = r / v0
    inter = (
        Entry("G0", g0, "rad/(V·s)", "plant DC gain ν/V at s = 0"),
        Entry("V0", v0, "V", "V0 = r/G(0): slides 003, open-loop control"),
    )
    checks = (
        _check(
            "steady-state speed (this plant)",
            "==",
            r,
            g0 * v0,
            "rad/s",
            met=abs(g0 * v0 - r) <= 1e-9 * abs(r),
            note="holds only for the friction it was computed with (slides 003)",
        ),
    )
    return DesignReport(
        "motor-open-loop",
        "pendulab.design.open_loop_voltage",
        "slides 003, DC motor (open loop)",
        "V = V0·r/r_design = r/G(0)  (constant voltage, no feedback)",
        {"V0": v0, "N": 1.0 / g0},
        inter,
        checks,
        ("a plant with another friction b reaches another speed (slides 003)",),
        v0,
        {"output": out},
    )


def _design_place(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import place_poles

    A, B = _ab(plant)
    desired = _poles(o["poles"])
    K, info = place_poles(A=A, B=B, poles=desired, method=o.get("place_method") or "place")
    rep = info["controllability"]
    inter = (
        Entry("controllability_rank", rep.rank, "–", "thesis eq. 10.1"),
        Entry("desired_poles", desired, "1/s", "specified"),
        Entry("K", K, "input per state unit", "eig(A − BK) = desired poles"),
        Entry("achieved_poles", info["achieved_poles"], "1/s", "eig(A − BK)"),
        Entry("pole_error", info["pole_error"], "1/s", "max |achieved − desired|"),
    )
    return DesignReport(
        "place",
        "pendulab.design.place_poles",
        "thesis 000, ch. 10 (any controllable pair)",
        "u = −K x",
        {"K": K},
        inter,
        (_pole_match(info["achieved_poles"], desired),),
        (),
        K,
    )


def _design_place_spec(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import pole_placement_from_specs

    A, B = _ab(plant)
    out = str(o.get("output") or plant.output_names[0])
    C = _state_or_output_row(plant, out, "output").reshape(1, -1)
    res = pole_placement_from_specs(
        A=A,
        B=B,
        C=C,
        overshoot_pct=o["po"],
        settling_time=o["ts"],
        extra_poles=o["extra_poles"],
        undershoot_max_pct=o.get("undershoot_max"),
        convention=o.get("convention") or "thesis",
        method=o.get("place_method") or "place",
        output_name=out,
    )
    return _from_result("place-spec", "pendulab.design.pole_placement_from_specs", res, {"output": out})


_LQR_FIELDS = (("Q", "–"), ("R", "–"), ("S", "–"), ("poles", "1/s"), ("riccati_residual", "–"))


def _lqr_report(name: str, function: str, res: Any, notes: Sequence[str] = ()) -> DesignReport:
    discrete = res.sample_time is not None
    checks = (
        [
            _check(
                "max |closed-loop poles|",
                "<",
                1.0,
                float(np.max(np.abs(res.poles))),
                "–",
                met=bool(np.max(np.abs(res.poles)) < 1.0),
            )
        ]
        if discrete
        else [_stable_check(res.poles)]
    )
    checks.append(
        _check("Riccati residual", "<=", 1e-8, res.riccati_residual, "–", met=res.riccati_residual <= 1e-8)
    )
    fields = [(f, "–" if discrete and f == "poles" else u) for f, u in _LQR_FIELDS]
    fields += [("sample_time", "s")] if discrete else []
    return _fields_report(
        name,
        function,
        res,
        source="thesis 000 ch. 11; dissertation 002 eqs 36–45",
        law="u = −K x  (MATLAB/python-control lqr convention, thesis eq. 11.39)",
        gains={"K": res.K},
        fields=fields,
        checks=checks,
        notes=notes,
    )


def _design_lqr(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import lqr

    A, B = _ab(plant)
    return _lqr_report("lqr", "pendulab.design.lqr", lqr(A, B, _as_weight(o["q"]), _as_weight(o["r"])))


def _design_dlqr(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import sampled_lqr

    A, B = _ab(plant)
    res = sampled_lqr(A, B, _as_weight(o["q"]), _as_weight(o["r"]), sample_time=o["sample_time"])
    return _lqr_report(
        "dlqr",
        "pendulab.design.sampled_lqr",
        res,
        ("the plant is ZOH-sampled at the controller's sample time, then dlqr",),
    )


def _design_bryson(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import bryson_weights, lqr

    A, B = _ab(plant)
    w = bryson_weights(o["x_max"], o["u_max"])
    res = lqr(A, B, w.Q, w.R)
    base = _lqr_report(
        "lqr-bryson",
        "pendulab.design.bryson_weights + lqr",
        res,
        ("Q_ii = 1/x_max,i², R_jj = 1/u_max,j² (Bryson & Ho, cited by thesis ch. 11)",),
    )
    return base


def _design_lqr_i(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import lqr_integral

    A, B = _ab(plant)
    E = _selection(plant, o.get("track"), "track")
    res = lqr_integral(A, B, E, _as_weight(o["q"]), _as_weight(o["r"]))
    fields = [
        ("E", "–"),
        ("A_bar", "–"),
        ("B_bar", "–"),
        ("rank_singular_values", "–"),
        ("Q", "–"),
        ("R", "–"),
        ("K_bar", "–"),
        ("S", "–"),
        ("poles", "1/s"),
        ("riccati_residual", "–"),
    ]
    return _fields_report(
        "lqr-i",
        "pendulab.design.lqr_integral",
        res,
        source="dissertation 002, sec. 3.4.1, App. D",
        law="u = −K x − K_i z,  ż = r − E x  (dissertation eq. 48–50)",
        gains={"K": res.K, "K_i": res.K_i},
        fields=fields,
        checks=[_stable_check(res.poles)],
    )


def _design_tracking(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import tracking_controller

    A, B = _ab(plant)
    E = _selection(plant, o.get("track"), "track")
    desired = _poles(o["poles"])
    res = tracking_controller(A, B, E, desired)
    fields = [
        ("E", "–"),
        ("A_bar", "–"),
        ("B_bar", "–"),
        ("rank_singular_values", "–"),
        ("K1", "–"),
        ("K2", "–"),
        ("poles", "1/s"),
    ]
    rep = _fields_report(
        "tracking",
        "pendulab.design.tracking_controller",
        res,
        source="dissertation 002, sec. 3.3, App. C (eigenvector assignment)",
        law="u = −K x − K_i z,  ż = r − E x  (pendulab sign; dissertation u = K1 x + K2 z, K = −K1)",
        gains={"K": res.K, "K_i": res.K_i},
        fields=fields,
        checks=[_pole_match(res.poles, desired), _stable_check(res.poles)],
    )
    a = res.assignment
    more = (
        Entry("V", a.V, "–", "dissertation eqs 25–28"),
        Entry("G", a.G, "–", "dissertation eq. 26"),
        Entry("K_bar", a.K_bar, "–", "dissertation eq. 30, K̄ = G V⁻¹"),
        Entry("cond_V", a.cond_V, "–", "condition number of V"),
    )
    return DesignReport(
        rep.method,
        rep.function,
        rep.source,
        rep.law,
        rep.gains,
        rep.intermediate + more,
        rep.checks,
        rep.notes,
        res,
    )


_LMI_FIELDS = (
    ("X", "–"),
    ("M", "–"),
    ("P", "–"),
    ("rho", "1/s"),
    ("poles", "1/s"),
    ("margins", "–"),
    ("input_bound", "input unit"),
    ("solver", ""),
    ("status", ""),
)


def _lmi_report(name: str, function: str, res: Any, source: str) -> DesignReport:
    checks = [
        _stable_check(res.poles, bound=-res.rho, what="max Re(closed-loop poles) ≤ −ρ")
        if res.rho > 0
        else _stable_check(res.poles)
    ]
    checks += [_check(f"LMI margin: {k}", ">", 0.0, float(v), "–", met=v > 0) for k, v in res.margins.items()]
    if res.u_max is not None and res.input_bound is not None:
        checks.append(
            _check(
                "guaranteed |u(t)|",
                "<=",
                res.u_max,
                res.input_bound,
                "input unit",
                met=res.input_bound <= res.u_max * (1 + 1e-6),
            )
        )
    return _fields_report(
        name,
        function,
        res,
        source=source,
        law="u = −K x,  K = M X⁻¹ (paper 001 Theorem 2)",
        gains={"K": res.K},
        fields=_LMI_FIELDS,
        checks=checks,
        notes=("an LMI has many feasible points: K depends on the solver's interior point",),
    )


def _design_lmi_decay(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    from ..design import decay_rate_lmi

    A, B = _ab(plant)
    res = decay_rate_lmi(A, B, o["rho"], x0=o.get("bound_x0"), u_max=o.get("u_max"), solver=o.get("solver"))
    return _lmi_report("lmi-decay", "pendulab.design.decay_rate_lmi", res, "paper 001, Theorem 2")


def _design_lmi_region(plant: Any, o: Mapping[str, Any]) -> DesignReport:
    import dataclasses

    from ..design import OmegaRegion, region_lmi

    A, B = _ab(plant)
    if o.get("po") is not None or o.get("ts") is not None:
        if o.get("po") is None or o.get("ts") is None:
            missing = "po" if o.get("po") is None else "ts"
            raise ScenarioError(
                f"{missing} is missing: the region Ω from specifications needs both po and ts"
            )
        if o.get("min_damping") is not None or o.get("min_decay") is not None:
            raise ScenarioError("give po and ts, or min_damping/min_decay, not both")
        region = OmegaRegion.from_specs(
            max_overshoot=o["po"] / 100.0, settling_time=o["ts"], tolerance=o.get("tolerance") or 0.05
        )
        region = dataclasses.replace(region, max_decay=o.get("max_decay"), max_radius=o.get("max_radius"))
    else:
        region = OmegaRegion(
            min_damping=o.get("min_damping"),
            min_decay=o.get("min_decay"),
            max_decay=o.get("max_decay"),
            max_radius=o.get("max_radius"),
        )
    res = region_lmi(A, B, region, x0=o.get("bound_x0"), u_max=o.get("u_max"), solver=o.get("solver"))
    rep = _lmi_report(
        "lmi-region",
        "pendulab.design.region_lmi",
        res,
        "slides 003 'Critérios de desempenho' (Ω); Chilali & Gahinet 1996",
    )
    more = tuple(
        _check(f"pole margin: {k}", ">", 0.0, v, "1/s", met=v > 0)
        for k, v in region.pole_margins(res.poles).items()
    )
    region_entry = Entry("region", region.to_dict(), "–", "slides 003: ξ_p from PO, σ_ε from ts")
    return DesignReport(
        rep.method,
        rep.function,
        rep.source,
        rep.law,
        rep.gains,
        rep.intermediate + (region_entry,),
        rep.checks + more,
        rep.notes,
        res,
    )


# ----------------------------------------------------------------------------- laws


def _law_pv(rep: DesignReport, plant: Any, o: Mapping[str, Any], T: float | None, m: str) -> Any:
    return rep.design.controller(position=rep.extra["output"], sample_time=T, method=m)


def _measure(plant: Any, name: str) -> Any:
    return name if name in plant.state_names else _state_or_output_row(plant, name, "output").reshape(1, -1)


def _law_pd(rep: DesignReport, plant: Any, o: Mapping[str, Any], T: float | None, m: str) -> Any:
    if o.get("tau") is None:
        raise ScenarioError(
            "controller.tau is missing: the ideal PD Kd·s + Kp is improper and cannot run in a loop; "
            "give tau > 0 (s), small against 1/ωn, for Kd·s/(tau·s + 1)"
        )
    return rep.design.controller(
        tau=o["tau"], measure=_measure(plant, rep.extra["output"]), sample_time=T, method=m
    )


def _law_measured(rep: DesignReport, plant: Any, o: Mapping[str, Any], T: float | None, m: str) -> Any:
    return rep.design.controller(measure=_measure(plant, rep.extra["output"]), sample_time=T, method=m)


def _law_open_loop(rep: DesignReport, plant: Any, o: Mapping[str, Any], T: float | None, m: str) -> Any:
    from ..control import StateFeedback

    K = np.zeros((1, plant.n_x))
    return StateFeedback(K, N=[[rep.gains["N"]]], sample_time=T, method=m)


def _law_state_feedback(rep: DesignReport, plant: Any, o: Mapping[str, Any], T: float | None, m: str) -> Any:
    from ..control import StateFeedback

    d = rep.design
    if hasattr(d, "K_i") or hasattr(d, "gains"):  # integral action, or PlacementDesign's K and N
        return d.controller(sample_time=T, method=m)
    K = np.atleast_2d(np.asarray(d if isinstance(d, np.ndarray) else d.K, dtype=float))  # place: the gain
    if getattr(d, "sample_time", None) is not None:  # dlqr runs at its own sample time
        T = d.sample_time
    N = None
    if o.get("setpoint") is not None:
        N = K[:, [plant.state_names.index(o["setpoint"])]]
    return StateFeedback(K, N=N, sample_time=T, method=m)


# ----------------------------------------------------------------------------- the table

_OUT_POS = _output("the position of the first coordinate")
_OUT_VEL = _output("the velocity of the first coordinate")

_METHODS: tuple[Method, ...] = (
    Method(
        "pv",
        "PV position control from overshoot and peak time (thesis ch. 5)",
        "pendulab.design.pv_design",
        (_PO, _TP, _OUT_POS),
        _design_pv,
        _law_pv,
        "pendulab design pv --plant ip02-cart --po 10 --tp 0.15",
    ),
    Method(
        "pd",
        "PD on the error with the PV gains (thesis ch. 4–5)",
        "pendulab.design.pd_design",
        (
            _PO,
            _TP,
            _OUT_POS,
            Option(
                "tau",
                "float",
                "derivative filter time constant for the law that runs (needed to simulate)",
                "s",
                gt=0.0,
            ),
        ),
        _design_pd,
        _law_pd,
        "pendulab design pd --plant ip02-cart --po 10 --tp 0.15",
    ),
    Method(
        "pid",
        "PID with filtered derivative by pole placement (slides 003 on thesis eq. 2.7)",
        "pendulab.design.pid_design",
        (
            _PO,
            _TP,
            _OUT_POS,
            Option(
                "extra_pole_factors",
                "floats",
                "the two extra real poles as multiples of ζωn (each > 1)",
                "×ζωn",
                default=(5.0, 10.0),
                length=2,
            ),
        ),
        _design_pid,
        _law_measured,
        "pendulab design pid --plant ip02-cart --po 10 --tp 0.15",
    ),
    Method(
        "lag",
        "phase-lag velocity compensator from e_ss, ωc and PM (thesis ch. 6)",
        "pendulab.design.lag_compensator",
        (
            Option(
                "ess",
                "float",
                "steady-state error to a unit step (fraction)",
                "–",
                required=True,
                gt=0.0,
                lt=1.0,
            ),
            _WC,
            _PM,
            _OUT_VEL,
        ),
        _design_lag,
        _law_measured,
        "pendulab design lag --plant ip02-cart --ess 0.0005 --wc 80 --pm-deg 85",
    ),
    Method(
        "lead",
        "phase-lead velocity compensator with integrator from ωc and PM (thesis ch. 7)",
        "pendulab.design.lead_compensator",
        (_WC, _PM, _OUT_VEL),
        _design_lead,
        _law_measured,
        "pendulab design lead --plant ip02-cart --wc 80 --pm-deg 85",
    ),
    Method(
        "place",
        "pole placement for any controllable pair (python-control place / Ackermann)",
        "pendulab.design.place_poles",
        (
            Option(
                "poles",
                "poles",
                "desired closed-loop poles (complex ones in conjugate pairs)",
                "1/s",
                required=True,
            ),
            Option("place_method", "choice", "algorithm", choices=("place", "acker"), default="place"),
            _SETPOINT,
        ),
        _design_place,
        _law_state_feedback,
        "pendulab design place --plant ip02-sip --poles=-2+2j,-2-2j,-10,-12",
    ),
    Method(
        "place-spec",
        "dominant pair from PO and ts plus real poles, with reference gain (thesis ch. 10)",
        "pendulab.design.pole_placement_from_specs",
        (
            _PO,
            _TS,
            Option(
                "extra_poles",
                "floats",
                "the n − 2 real poles left of the dominant pair",
                "1/s",
                required=True,
            ),
            Option(
                "undershoot_max",
                "float",
                "maximum percent undershoot PU (thesis eq. 8.4)",
                "%",
                ge=0.0,
                lt=100.0,
            ),
            Option(
                "convention",
                "choice",
                "settling-time convention",
                choices=("thesis", "slides", "envelope"),
                default="thesis",
            ),
            Option("place_method", "choice", "algorithm", choices=("place", "acker"), default="place"),
            _output("the first output"),
        ),
        _design_place_spec,
        _law_state_feedback,
        "pendulab design place-spec --plant ip02-spg --po 5 --ts 2.2 --extra-poles=-20,-40 --output x_t",
    ),
    Method(
        "lqr",
        "linear-quadratic regulator (thesis ch. 11, dissertation eqs 36–45)",
        "pendulab.design.lqr",
        (_Q, _R, _SETPOINT),
        _design_lqr,
        _law_state_feedback,
        "pendulab design lqr --plant ip02-sip --q 0.4,4.5,0,0 --r 0.0002",
    ),
    Method(
        "dlqr",
        "discrete LQR of the ZOH-sampled plant at the controller's sample time",
        "pendulab.design.sampled_lqr",
        (_Q, _R, _SETPOINT),
        _design_dlqr,
        _law_state_feedback,
        "pendulab design dlqr --plant ip02-sip --q 0.4,4.5,0,0 --r 0.0002 --sample-time 0.005",
        needs_sample_time=True,
    ),
    Method(
        "lqr-bryson",
        "LQR with Bryson's-rule weights from the largest acceptable states and inputs",
        "pendulab.design.bryson_weights",
        (
            Option(
                "x_max",
                "floats",
                "largest acceptable deviation of each state (inf = not weighted)",
                "state units",
                required=True,
                allow_inf=True,
            ),
            Option("u_max", "floats", "largest acceptable value of each input", "input units", required=True),
            _SETPOINT,
        ),
        _design_bryson,
        _law_state_feedback,
        "pendulab design lqr-bryson --plant ip02-sip --x-max 0.1,0.05,inf,inf --u-max 10",
    ),
    Method(
        "lqr-i",
        "LQR with integral action on the tracked outputs (dissertation 3.4.1, App. D)",
        "pendulab.design.lqr_integral",
        (
            Option("q", "matrix", "weight on [x; z], size n + p (a vector is the diagonal)", required=True),
            _R,
            _TRACK,
        ),
        _design_lqr_i,
        _law_state_feedback,
        "pendulab design lqr-i --plant furuta --q 0.001,0.01,1e-4,1e-4,10 --r 15 --track theta1",
    ),
    Method(
        "tracking",
        "tracking controller with integrators by eigenvector assignment (dissertation 3.3, App. C)",
        "pendulab.design.tracking_controller",
        (
            Option("poles", "poles", "the n + p eigenvalues of the augmented loop", "1/s", required=True),
            _TRACK,
        ),
        _design_tracking,
        _law_state_feedback,
        "pendulab design tracking --plant furuta --poles=-4,-4.2,-4.4,-4.6,-4.8 --track theta1",
    ),
    Method(
        "lmi-decay",
        "state feedback with decay rate ρ by LMIs (paper 001, Theorem 2)",
        "pendulab.design.decay_rate_lmi",
        (
            Option("rho", "float", "decay rate ρ (every pole has Re ≤ −ρ)", "1/s", required=True, ge=0.0),
            _BOUND_X0,
            _U_MAX,
            _SOLVER,
            _SETPOINT,
        ),
        _design_lmi_decay,
        _law_state_feedback,
        "pendulab design lmi-decay --plant ball-balancer --rho 3",
    ),
    Method(
        "lmi-region",
        "state feedback with every pole in the slides' region Ω (Chilali–Gahinet LMIs)",
        "pendulab.design.region_lmi",
        (
            Option("po", "float", "maximum overshoot (gives the damping cone ξ_p)", "%", gt=0.0, lt=100.0),
            Option("ts", "float", "settling time into the tolerance band (gives σ_ε)", "s", gt=0.0),
            Option("tolerance", "float", "settling band ε (default 0.05)", "–", gt=0.0, lt=1.0),
            Option("min_damping", "float", "minimum damping ξ (instead of po)", "–", gt=0.0, lt=1.0),
            Option("min_decay", "float", "minimum decay σ (instead of ts)", "1/s", ge=0.0),
            Option("max_decay", "float", "maximum decay (Re s ≥ −max_decay)", "1/s", gt=0.0),
            Option("max_radius", "float", "maximum |s|", "rad/s", gt=0.0),
            _BOUND_X0,
            _U_MAX,
            _SOLVER,
            _SETPOINT,
        ),
        _design_lmi_region,
        _law_state_feedback,
        "pendulab design lmi-region --plant ball-balancer --po 20 --ts 10 --max-decay 20",
    ),
    Method(
        "motor-integral",
        "the slides' integral speed controller C(s) = ki/s (slides 003, DC motor)",
        "pendulab.design.integral_speed_control",
        (
            Option("ki", "float", "integral gain", "V/rad", default=0.25, gt=0.0),
            Option("reference", "float", "speed reference r", "rad/s", default=50.0, gt=0.0),
            _OUT_VEL,
        ),
        _design_motor_integral,
        _law_measured,
        "pendulab design motor-integral --plant dc-motor --ki 0.25",
    ),
    Method(
        "motor-open-loop",
        "constant voltage V0 = r/G(0) for the speed reference (slides 003, open loop)",
        "pendulab.design.open_loop_voltage",
        (Option("reference", "float", "speed reference r", "rad/s", default=50.0, gt=0.0), _OUT_VEL),
        _design_motor_open_loop,
        _law_open_loop,
        "pendulab design motor-open-loop --plant dc-motor --set b=1.0",
    ),
)

#: every design method by name (the one table the scenario loader and the CLI share)
METHODS: dict[str, Method] = {m.name: m for m in _METHODS}


def get_method(name: str) -> Method:
    if name not in METHODS:
        raise UnknownNameError(f"unknown design method {name!r}{did_you_mean(name, list(METHODS))}")
    return METHODS[name]


def run_design(
    method: str, plant: Any, options: Mapping[str, Any], *, sample_time: float | None = None
) -> DesignReport:
    """Run ``method`` on ``plant`` with the (already validated) options; returns its report.

    With ``sample_time`` the report also gives the controller discretized at that period
    (slides 003, "Discretização"), and dlqr designs at it.
    """
    m = get_method(method)
    opts = {o.name: o.default for o in m.options} | {k: v for k, v in options.items() if v is not None}
    if m.needs_sample_time:
        if sample_time is None:
            raise ScenarioError(
                f"method {method!r} designs at the controller's sample time: give sample_time > 0 (s)"
            )
        opts["sample_time"] = sample_time
    rep = m.design(plant, opts)
    if opts.get("setpoint") is not None:
        rep = _with_setpoint(rep, plant, str(opts["setpoint"]))
    if sample_time is not None:
        rep = _with_discretized(rep, sample_time)
    return rep


def _with_setpoint(rep: DesignReport, plant: Any, name: str) -> DesignReport:
    if name not in plant.state_names:
        raise ScenarioError(
            f"setpoint = {name!r} is not a state of {plant.name}{did_you_mean(name, list(plant.state_names))}"
        )
    K = np.atleast_2d(np.asarray(rep.gains["K"], dtype=float))
    N = K[:, plant.state_names.index(name)]
    e = Entry(
        "N",
        N,
        "input per unit of r",
        f"u = −K(x − r·e_{name}): N = K[:, {name}] (unit DC gain when the other states settle at 0)",
    )
    return DesignReport(
        rep.method,
        rep.function,
        rep.source,
        rep.law.replace("u = −K x", "u = −K x + N r"),
        {**rep.gains, "N": N},
        rep.intermediate + (e,),
        rep.checks,
        rep.notes,
        rep.design,
        rep.extra,
    )


def _controller_tf(rep: DesignReport) -> Any:
    """The continuous controller as an LTI system, when the design has one."""
    import control

    d = rep.design
    if rep.method in ("lag", "lead"):
        return d.compensator
    if rep.method == "motor-integral":
        return control.tf([rep.gains["ki"]], [1.0, 0.0])
    if rep.method == "pid":
        g = rep.gains
        return control.tf(
            [g["kp"] * g["tau"] + g["kd"], g["kp"] + g["ki"] * g["tau"], g["ki"]], [g["tau"], 1.0, 0.0]
        )
    if hasattr(d, "K_i") and hasattr(d, "E"):
        from ..design import controller_lti

        return controller_lti(d)
    return None


def _with_discretized(rep: DesignReport, T: float) -> DesignReport:
    from ..design import c2d

    C = _controller_tf(rep)
    if C is None:
        return rep
    Cd = c2d(C, T, "zoh")
    import control

    if isinstance(Cd, control.TransferFunction):
        value: Any = {"num": np.asarray(Cd.num[0][0]), "den": np.asarray(Cd.den[0][0]), "dt": T}
    else:
        value = {
            "A": np.asarray(Cd.A),
            "B": np.asarray(Cd.B),
            "C": np.asarray(Cd.C),
            "D": np.asarray(Cd.D),
            "dt": T,
        }
    e = Entry("controller_zoh", value, "–", "slides 003 'Discretização': C_D(z) = Z{(1 − e^{−Ts}) C(s)/s}")
    return DesignReport(
        rep.method,
        rep.function,
        rep.source,
        rep.law,
        rep.gains,
        rep.intermediate + (e,),
        rep.checks,
        rep.notes,
        rep.design,
        rep.extra,
    )


def option_names(method: str) -> list[str]:
    return [o.name for o in get_method(method).options]
