"""The browser lab's own Vue components (JavaScript next to this file)."""

from __future__ import annotations

from typing import Any

from nicegui.element import Element


class LabView(Element, component="lab_view.js", dependencies=["svg_kit.js"]):
    """The live view: animation (SVG, or the 3-D scene placed inside it) and strip charts.

    ``run_method("frame", payload)`` feeds it one frame (:func:`pendulab.web.view.frame_payload`);
    ``run_method("linear", data)`` overlays the linear model; ``run_method("clear")`` empties the
    charts.  It emits ``drag`` with ``{"to": [x, y]}`` (m) when the pendulum's bob is released.
    """

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__()
        self._props["config"] = config
        self.classes("w-full")


class RootLocus(Element, component="root_locus.js", dependencies=["svg_kit.js"]):
    """The draggable root locus of a single-loop design (:func:`pendulab.web.locus.locus_config`).

    It emits ``drag`` with ``{"s": [re, im], "final": bool}`` (a point of the locus under the
    pointer) and ``gain`` with ``{"k": k}`` (keys); ``run_method("set", {"k", "poles", "text"})``
    shows the closed-loop poles at the gain the server settled on.  A new design replaces the
    ``config`` prop (with its design number, ``config["design"]``): the view redraws in place.
    """

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__()
        self._props["config"] = config
        self.classes("w-full")


__all__ = ["LabView", "RootLocus"]
