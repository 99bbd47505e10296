"""``pendulab tour``: a short guided walk through what pendulab does, in the terminal."""

from __future__ import annotations

import argparse

from . import plants as plants_cmd


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tour",
        help="a guided walk through pendulab in the terminal",
        description="Print the plant library and the thesis's inverted pendulum, step by step.",
        epilog="example:\n  pendulab tour",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.set_defaults(run=run)


def _heading(text: str) -> None:
    print("\n" + text + "\n" + "─" * len(text))


def run(args: argparse.Namespace) -> int:
    _heading("1. The plant library (pendulab plants)")
    plants_cmd.run_list(argparse.Namespace(json=False))
    _heading("2. The IP02 inverted pendulum of the thesis, ch. 11 (pendulab plants show ip02-sip)")
    plants_cmd.run_show(argparse.Namespace(name="ip02-sip", preset=None, set=None, json=False))
    print(
        "\nThe matrices above are derived from the Lagrangian (sympy.physics.mechanics), not "
        "typed in;\ncompare them with the thesis's eq. 11.34–11.35 (A(4,4) is misprinted there "
        "as −0.0891)."
    )
    return 0
