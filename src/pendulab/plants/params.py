"""Frozen, validated parameter sets with named presets and TOML round trip.

A plant's parameters are a frozen dataclass deriving from :class:`Parameters`; every field is
declared with :func:`param`, which records its unit, meaning and admissible range. Construction
validates every field (finite, within range) and raises :class:`~pendulab.errors.ParameterError`
naming the field, the value and the allowed range. Derived quantities are properties, never stored.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, NamedTuple, Self

import numpy as np

from ..errors import ParameterError, UnknownNameError, did_you_mean


class Preset(NamedTuple):
    """Values that differ from the class defaults, and where they come from."""

    values: Mapping[str, float]
    source: str


def param(
    default: float,
    *,
    unit: str,
    description: str,
    low: float = 0.0,
    high: float = math.inf,
    low_inclusive: bool = False,
    source: str = "",
) -> Any:
    """Declare a parameter field with its unit, meaning and range (low, high].

    By default a parameter must be strictly positive; give ``low_inclusive=True`` for
    quantities that may be zero (damping, friction) and ``high`` for efficiencies.
    """
    return field(
        default=default,
        metadata={
            "unit": unit,
            "description": description,
            "low": low,
            "high": high,
            "low_inclusive": low_inclusive,
            "source": source,
        },
    )


@dataclass(frozen=True)
class Parameters:
    """Base class of plant parameter sets (SI units)."""

    presets: ClassVar[dict[str, Preset]] = {}

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            md = f.metadata
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
                raise ParameterError(
                    f"parameter {f.name} = {value!r} must be a real number ({md.get('unit', '')})"
                )
            v = float(value)
            object.__setattr__(self, f.name, v)
            low, high = md.get("low", -math.inf), md.get("high", math.inf)
            incl = md.get("low_inclusive", False)
            ok = math.isfinite(v) and (v >= low if incl else v > low) and v <= high
            if not ok:
                lo = "[" if incl else "("
                hi = f"{high:g}]" if math.isfinite(high) else "∞)"
                raise ParameterError(
                    f"parameter {f.name} = {value!r} {md.get('unit', '')} is not allowed: "
                    f"{md.get('description', f.name)} must be finite and in {lo}{low:g}, {hi}"
                )

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_preset(cls, name: str) -> Self:
        """The named preset (see :attr:`presets`)."""
        if name not in cls.presets:
            raise UnknownNameError(
                f"unknown preset {name!r} for {cls.__name__}{did_you_mean(name, list(cls.presets))}"
            )
        return cls(**dict(cls.presets[name].values))

    def replace(self, **changes: float) -> Self:
        """A copy with some fields changed; unknown names raise ``UnknownNameError``."""
        names = self.names()
        for key in changes:
            if key not in names:
                raise UnknownNameError(
                    f"unknown parameter {key!r} for {type(self).__name__}"
                    f"{did_you_mean(key, list(names))}"
                )
        return dataclasses.replace(self, **changes)

    def check_many(self, columns: Mapping[str, np.ndarray]) -> None:
        """Validate many sets at once: this set with ``columns[name][i]`` for run i.

        The fields' ranges are checked on whole columns; a class with checks across fields (its
        own ``__post_init__``) is checked set by set.  Raises ``ParameterError`` naming the first
        bad run, value and allowed range.
        """
        fields = {f.name: f for f in dataclasses.fields(self)}
        n = 0
        for name, col in columns.items():
            if name not in fields:
                raise UnknownNameError(
                    f"unknown parameter {name!r} for {type(self).__name__}{did_you_mean(name, list(fields))}"
                )
            v = np.asarray(col, dtype=np.float64)
            n = max(n, v.size)
            md = fields[name].metadata
            low, high = md.get("low", -math.inf), md.get("high", math.inf)
            above = v >= low if md.get("low_inclusive", False) else v > low
            bad = np.flatnonzero(~(np.isfinite(v) & above & (v <= high)))
            if bad.size:
                i = int(bad[0])
                try:
                    self.replace(**{name: float(v[i])})
                except ParameterError as exc:
                    raise ParameterError(f"run {i}: {exc}") from None
        if type(self).__post_init__ is not Parameters.__post_init__:
            for i in range(n):
                try:
                    self.replace(**{k: float(np.asarray(c)[i]) for k, c in columns.items()})
                except ParameterError as exc:
                    raise ParameterError(f"run {i}: {exc}") from None

    # -- views -------------------------------------------------------------------------------------
    def as_dict(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in self.names()}

    def vector(self) -> np.ndarray:
        """Values in field order as float64 (the compiled code's parameter vector)."""
        return np.array([getattr(self, n) for n in self.names()], dtype=np.float64)

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """Name, unit, description and admissible range of every field."""
        out = []
        for f in dataclasses.fields(cls):
            md = f.metadata
            out.append(
                {
                    "name": f.name,
                    "unit": md.get("unit", ""),
                    "description": md.get("description", ""),
                    "low": md.get("low"),
                    "high": md.get("high"),
                    "low_inclusive": md.get("low_inclusive"),
                    "source": md.get("source", ""),
                }
            )
        return out

    # -- TOML --------------------------------------------------------------------------------------
    def to_toml(self, path: str | Path | None = None, *, plant: str | None = None) -> str:
        """TOML text with a ``[parameters]`` table (unit and meaning as comments); write it if asked."""
        lines = []
        if plant:
            lines.append(f'plant = "{plant}"')
            lines.append("")
        lines.append("[parameters]")
        for f in dataclasses.fields(self):
            md = f.metadata
            lines.append(f"{f.name} = {getattr(self, f.name)!r}  # {md['unit']}, {md['description']}")
        text = "\n".join(lines) + "\n"
        if path is not None:
            Path(path).write_text(text)
        return text

    @classmethod
    def from_toml(cls, source: str | Path, *, base: Self | None = None) -> Self:
        """Read a ``[parameters]`` table (a file path or TOML text) over ``base`` or the defaults."""
        if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source
                                        and source.endswith(".toml")):
            try:
                text = Path(source).read_text()
            except OSError as exc:
                raise ParameterError(f"cannot read parameter file {str(source)!r}: {exc}") from None
        else:
            text = str(source)
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"malformed TOML parameter file: {exc}") from None
        table = doc.get("parameters", doc)
        if not isinstance(table, dict):
            raise ParameterError("the [parameters] entry must be a table of name = value")
        table = {k: v for k, v in table.items() if k not in ("plant", "preset")}
        start = base if base is not None else cls()
        return start.replace(**table)
