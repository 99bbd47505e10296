"""The result of a run: samples, events and metadata, with CSV / MATLAB / Parquet export.

Sample k is taken at t[k]: ``x[k]`` is the state, ``u_cmd[k]`` the controller's command and ``u[k]``
the input applied to the plant (after actuator saturation and dead band) in effect from t[k] on,
``y[k]`` the measured state the controller last saw, ``r[k]`` the reference it last used, ``xc[k]``
the controller (integrator, filter) state.  For a continuous law u is the value at t[k] itself.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pendulab.errors import SolverError, UnknownNameError, did_you_mean
from pendulab.sim.events import Event


@dataclass
class Trajectory:
    """Samples of one run (see the module docstring for the meaning of each array)."""

    t: np.ndarray
    x: np.ndarray
    u_cmd: np.ndarray
    u: np.ndarray
    y: np.ndarray
    r: np.ndarray
    xc: np.ndarray
    events: list[Event]
    status: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.size)

    def __getitem__(self, name: str) -> np.ndarray:
        """A state (by name) or input (by name) as a column."""
        if name in self.state_names:
            return self.x[:, self.state_names.index(name)]
        if name in self.input_names:
            return self.u[:, self.input_names.index(name)]
        allowed = self.state_names + self.input_names
        raise UnknownNameError(f"{name!r} is not a state or input{did_you_mean(name, allowed)}")

    @property
    def stopped(self) -> bool:
        return self.status != "running"

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns (used by every export)."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        for i, n in enumerate(self.state_names):
            cols[n] = self.x[:, i]
        for i, n in enumerate(self.input_names):
            cols[f"{n}_cmd"] = self.u_cmd[:, i]
            cols[n] = self.u[:, i]
        for i, n in enumerate(self.state_names):
            cols[f"{n}_meas"] = self.y[:, i]
        for i in range(self.r.shape[1]):
            cols[f"r{i}"] = self.r[:, i]
        for i in range(self.xc.shape[1]):
            cols[f"xc{i}"] = self.xc[:, i]
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Write the columns to CSV (header row of names; events and metadata as # comments)."""
        p = Path(path)
        cols = self.columns()
        with p.open("w", newline="") as fh:
            for ev in self.events:
                fh.write(f"# event: {ev}\n")
            fh.write(f"# status: {self.status}\n")
            w = csv.writer(fh)
            w.writerow(list(cols))
            data = np.column_stack(list(cols.values()))
            for row in data:
                w.writerow([repr(float(v)) for v in row])
        return p

    def to_mat(self, path: str | Path) -> Path:
        """Write a MATLAB .mat file (scipy.io.savemat): arrays t, x, u_cmd, u, y, r, xc, names."""
        from scipy.io import savemat

        p = Path(path)
        savemat(
            p,
            {
                "t": self.t,
                "x": self.x,
                "u_cmd": self.u_cmd,
                "u": self.u,
                "y": self.y,
                "r": self.r,
                "xc": self.xc,
                "state_names": np.array(self.state_names, dtype=object),
                "input_names": np.array(self.input_names, dtype=object),
                "status": self.status,
                "event_t": np.array([e.t for e in self.events], dtype=float),
                "event_reason": np.array([str(e) for e in self.events], dtype=object),
                "seed": float(self.metadata.get("seed", np.nan)),
            },
        )
        return p

    def to_parquet(self, path: str | Path) -> Path:
        """Write a Parquet file (needs pyarrow; metadata as JSON in the schema)."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise SolverError(
                "Parquet export needs pyarrow: pip install pyarrow  (or pip install 'pendulab[parquet]')"
            ) from None
        import json

        table = pa.table(self.columns())
        meta = {"status": self.status, "events": [str(e) for e in self.events], **self.metadata}
        table = table.replace_schema_metadata({"pendulab": json.dumps(meta, default=str)})
        p = Path(path)
        pq.write_table(table, p)
        return p

    def plot(self, **kwargs: Any) -> Any:
        """Matplotlib figure of states and inputs (see :func:`pendulab.sim.plot.plot_trajectory`)."""
        from pendulab.sim.plot import plot_trajectory

        return plot_trajectory(self, **kwargs)
