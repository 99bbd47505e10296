"""The experiments gallery (home page): one card per example scenario, with its source, a thumbnail
of its response as pendulab computes it, and "Open in the lab".

The thumbnail is the scenario run offline for its own duration (the batch engine, a few ms each once
the kernels are warm), drawn as a small SVG: the state the reference sets (or the first position)
with the reference dashed, its unit and the time span labelled.  They are computed once per server
in a worker thread and cached.
"""

from __future__ import annotations

import asyncio
import html
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from nicegui import ui

from pendulab.errors import PendulabError
from pendulab.web import view as view_mod
from pendulab.web.app import current
from pendulab.web.theme import page_frame

W, H = 300, 110


@dataclass(frozen=True)
class Thumb:
    svg: str
    caption: str


_CACHE: dict[str, Thumb] = {}
_LOCK = threading.Lock()


def _polyline(t: np.ndarray, y: np.ndarray, t1: float, lo: float, hi: float) -> str:
    step = max(1, len(t) // 300)
    xs = 4 + (t[::step] / max(t1, 1e-12)) * (W - 8)
    ys = H - 18 - (y[::step] - lo) / max(hi - lo, 1e-12) * (H - 30)
    return " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(xs, ys) if np.isfinite(b))


def thumbnail(name: str) -> Thumb:
    """The cached thumbnail of example ``name`` (computed on first use)."""
    with _LOCK:
        got = _CACHE.get(name)
    if got is not None:
        return got
    from pendulab.scenario import build
    from pendulab.sim.plot import plot_annotations

    scn = current().catalog.load(name)
    built = build(scn)
    traj = built.simulate()
    ann = plot_annotations(built)
    plant = built.plant
    refs = ann["references"]
    state = (
        next(iter(refs), None)
        or plant.state_names[(getattr(plant, "q_index", (0,)) or (0,))[0] or 0]
    )
    i = plant.state_names.index(state)
    unit, k = view_mod.display_unit(plant.state_units[i])
    y = traj.x[:, i] * k
    series = [y]
    r = None
    if state in refs:
        r = traj.r[:, refs[state]] * k
        series.append(r)
    allv = np.concatenate(series)
    allv = allv[np.isfinite(allv)]
    lo, hi = (float(allv.min()), float(allv.max())) if allv.size else (-1.0, 1.0)
    if hi - lo < 1e-9:
        lo, hi = lo - 1.0, hi + 1.0
    t1 = float(traj.t[-1]) if len(traj.t) else 1.0
    parts = [
        f'<svg viewBox="0 0 {W} {H}" width="100%" role="img" aria-label="{html.escape(state)} response">',
        f'<rect x="0" y="0" width="{W}" height="{H}" fill="#f7f9fb"/>',
        f'<line x1="4" y1="{H - 18}" x2="{W - 4}" y2="{H - 18}" stroke="#cfd6dd"/>',
    ]
    if r is not None:
        parts.append(
            f'<polyline fill="none" stroke="#2c3e50" stroke-width="1.2" stroke-dasharray="5 3" '
            f'points="{_polyline(traj.t, r, t1, lo, hi)}"/>'
        )
    line = _polyline(traj.t, y, t1, lo, hi)
    parts.append(f'<polyline fill="none" stroke="#1f5f8b" stroke-width="2" points="{line}"/>')
    label = f"{state} [{unit}], {lo:.3g} … {hi:.3g}, over {t1:g} s"
    parts.append(
        f'<text x="6" y="{H - 5}" font-size="10" fill="#52606d">{html.escape(label)}</text>'
    )
    parts.append("</svg>")
    status = traj.status if isinstance(traj.status, str) else ""
    ended = status.split(":")[0] not in ("", "running", "finished")
    caption = f"offline run: {status} at t = {t1:.3g} s" if ended else ""
    thumb = Thumb("".join(parts), caption)
    with _LOCK:
        _CACHE[name] = thumb
    return thumb


@ui.page("/")
async def gallery_page(client: Any) -> None:
    lab = current()
    with page_frame("Experiments", "Experiments"):
        ui.label("Experiments of the four source documents").classes("text-base font-semibold")
        ui.label(
            "Each card is an example scenario: its source, pendulab's response (the reference dashed), "
            "and the live lab. The numbers each document prints are compared on the reproduction report "
            "(pendulab reproduce)."
        ).classes("pl-muted")
        grid = (
            ui.grid()
            .classes("w-full gap-3")
            .style("grid-template-columns: repeat(auto-fill, minmax(320px, 1fr))")
        )
        slots: dict[str, Any] = {}
        with grid:
            for e in lab.catalog:
                with ui.card().classes("pl-card gap-1").props(f'data-scenario="{e.name}"'):
                    ui.label(e.title).classes("font-semibold text-sm")
                    ui.label(e.source).classes("pl-muted")
                    slots[e.name] = ui.column().classes("w-full")
                    with slots[e.name]:
                        ui.skeleton().classes("w-full h-[110px]")
                    with ui.row().classes("w-full items-center"):
                        ui.badge(e.plant).props("outline")
                        ui.space()
                        ui.link("Open in the lab", f"/lab?scenario={e.name}").classes(
                            "text-sm"
                        ).props(f'data-open="{e.name}"')
    await client.connected()
    loop = asyncio.get_running_loop()
    for name, slot in slots.items():
        try:
            await lab.warmer.ready(lab.catalog.get(name).plant)
            th = await loop.run_in_executor(None, thumbnail, name)
        except PendulabError as exc:
            slot.clear()
            with slot:
                ui.label(f"cannot run offline: {exc}").classes("pl-muted")
            continue
        slot.clear()
        with slot:
            ui.html(th.svg).classes("w-full")
            if th.caption:
                ui.label(th.caption).classes("pl-muted")
