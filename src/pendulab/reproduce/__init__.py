"""The reproduction report: every published number of the four source documents, computed by
pendulab at report time, next to the printed value, with a verdict and a note.

One module per document, each with ``rows()`` (a list of :class:`~pendulab.reproduce.compare.Row`)
and ``figures()`` (name → matplotlib Figure):

=================  ============  =====================================================
source name        seed file id  document
=================  ============  =====================================================
``thesis``         000           da Silva, IP02 cart, SPG and SIP (IPT Tomar)
``ball-balancer``  001           dos Santos & de Oliveira, 2D ball balancer, LMIs
``furuta``         002           Moura, Furuta pendulum (UTFPR 2021)
``slides``         003           Geromel & Korogui, control slides (UNICAMP 2007)
=================  ============  =====================================================

>>> from pendulab.reproduce import build_report
>>> build_report(["ball-balancer"], out="report.html")   # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

from ..errors import UnknownNameError, did_you_mean

#: source name → (module name, seed file id, title)
SOURCES: dict[str, tuple[str, str, str]] = {
    "thesis": ("thesis", "000", "P. J. M. da Silva, Controlo de pêndulo invertido de base móvel "
               "linear, MSc thesis, IPT Tomar"),
    "ball-balancer": ("ball_balancer", "001", "L. P. dos Santos, D. R. de Oliveira, Projeto de "
                      "controladores para sistemas lineares em tempo contínuo (2D ball balancer)"),
    "furuta": ("furuta", "002", "L. R. C. Moura, Modelagem matemática e controle de um pêndulo de "
               "Furuta, MSc dissertation, UTFPR 2021"),
    "slides": ("slides", "003", "J. C. Geromel, R. H. Korogui, Princípios de controle e "
               "servomecanismo, lecture slides, UNICAMP 2007"),
}
#: the seed files' names (000_b27773ec6e0f01af.txt …) also select a source
SEED_FILES = {
    "000_b27773ec6e0f01af": "thesis",
    "001_460b191061fdb3d8": "ball-balancer",
    "002_321f7002cfc83303": "furuta",
    "003_6e460ace550c0a54": "slides",
}


def resolve_source(name: str) -> str:
    """A source name from a name, a seed id ("001") or a seed file name (with or without .txt)."""
    key = str(name).strip()
    if key in SOURCES:
        return key
    stem = key.removesuffix(".txt").rsplit("/", 1)[-1]
    if stem in SEED_FILES:
        return SEED_FILES[stem]
    for src, (_, sid, _) in SOURCES.items():
        if stem == sid:
            return src
    allowed = list(SOURCES) + [v[1] for v in SOURCES.values()]
    raise UnknownNameError(f"unknown source {name!r}{did_you_mean(key, allowed)}")


def source_module(name: str) -> ModuleType:
    """The module of a source (``rows()``, ``figures()``)."""
    return importlib.import_module(f"{__name__}.{SOURCES[resolve_source(name)][0]}")


def build_report(sources: Any = None, out: Any = "report.html", **kwargs: Any) -> Any:
    """See :func:`pendulab.reproduce.report.build_report`."""
    from .report import build_report as _build

    return _build(sources, out=out, **kwargs)


__all__ = ["SEED_FILES", "SOURCES", "build_report", "resolve_source", "source_module"]
