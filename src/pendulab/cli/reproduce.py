"""``pendulab reproduce [SOURCE] [--out report.html] [--json]``: the reproduction report."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..errors import ParameterError
from .common import add_progress_arguments, preparing, progress_of

HELP = """examples:
  pendulab reproduce                       all four documents and the section beyond them
  pendulab reproduce beyond --out b.html   only "beyond the documents" (swing-up, Kalman)
  pendulab reproduce thesis --out thesis.html
  pendulab reproduce 001                   the ball-balancer paper (seed id)
  pendulab reproduce furuta --json         every row as JSON on stdout
  pendulab reproduce --json --out r.html   HTML file and JSON on stdout

sources: thesis (000), ball-balancer (001), furuta (002), slides (003), or a seed file name;
beyond: the findings beyond the documents (swing-up, catch region, Kalman/LQG), not counted.
exit status: 0 when every row is reproduced or explained (and every finding beyond the documents
holds), 1 otherwise, 2 for bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="regenerate every published number and figure next to the printed value",
        description="Recompute every number the source documents publish, compare it with the "
                    "printed value (0.1 % or the printed precision) and write one self-contained "
                    "HTML report.",
        epilog=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("source", nargs="?", default=None,
                   help="thesis, ball-balancer, furuta, slides, a seed id, or beyond (default: all)")
    p.add_argument("--out", default=None, metavar="FILE.html",
                   help="HTML report to write (default report.html; not written with --json "
                        "unless given)")
    p.add_argument("--json", action="store_true", help="print every row and the counts as JSON")
    add_progress_arguments(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..progress import Bar

    with preparing("reproduce", args) as line:  # the sources' computations import python-control
        line.say("reproduce: loading the computations of the sources")
        from ..reproduce import SOURCES, resolve_source
        from ..reproduce.report import build_report

    only_beyond = args.source == "beyond"
    sources = None if args.source is None else ([] if only_beyond else [resolve_source(args.source)])
    out = args.out if args.out is not None else (None if args.json else "report.html")
    if out is not None:
        parent = Path(out).resolve().parent
        if not parent.is_dir():
            raise ParameterError(f"--out {out!r}: folder {str(parent)!r} does not exist")
        try:
            with open(out, "a", encoding="utf-8"):
                pass
        except OSError as exc:
            raise ParameterError(f"--out {out!r} is not writable: {exc.strerror}") from None
    figures = out is not None
    n_sources = len(SOURCES) if sources is None else len(sources)
    steps = max(1, n_sources * (2 if figures else 1))  # each source's rows, then its figures
    with Bar(steps, "reproduce", unit="steps", enabled=progress_of(args)) as bar:
        rep = build_report(sources, out=out, figures=figures, beyond=True if only_beyond else None,
                           on_step=lambda source, part: bar.advance())
    counts = rep.counts()
    if args.json:
        doc = rep.to_dict()
        if rep.html_path is not None:
            doc["html"] = str(rep.html_path)
        print(json.dumps(doc, indent=1, ensure_ascii=False))
    else:
        for name, c in counts.items():
            print(f"{name:14s} reproduced {c['reproduced']:4d}   differs-explained "
                  f"{c['differs-explained']:4d}   differs {c['differs']:4d}")
        if rep.beyond:
            held = sum(f.holds for f in rep.beyond)
            print(f"{'beyond':14s} findings   {len(rep.beyond):4d}   hold {held:4d}   do not hold "
                  f"{len(rep.beyond) - held:4d}")
            for f in rep.beyond:
                if not f.holds:
                    print(f"  does not hold: {f.id} ({f.quantity}): {f.ours!r} — {f.check}")
        for r in rep.rows:
            if r.verdict == "differs":
                print(f"  differs: {r.id} ({r.quantity}): published {r.published}, ours "
                      f"{r.ours if not isinstance(r.ours, float) else f'{r.ours:.6g}'}")
        if rep.html_path is not None:
            print(f"report: {rep.html_path}  ({rep.seconds.get('total', 0):.1f} s)")
    return 0 if rep.ok else 1
