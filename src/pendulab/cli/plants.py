"""``pendulab plants`` and ``pendulab plants show NAME``."""

from __future__ import annotations

import argparse
from typing import Any

from ..plants import PLANTS, get_plant
from .common import format_complex, format_matrix, parse_sets, print_json

HELP = """examples:
  pendulab plants
  pendulab plants --json
  pendulab plants show ip02-sip
  pendulab plants show ip02-spg --preset long-weight
  pendulab plants show furuta --set m2=0.15 --json
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plants",
        help="list the plants, or show one",
        description="List the plant library, or show one plant's parameters and linearization.",
        epilog=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run_list)
    s = p.add_subparsers(dest="plants_command", metavar="show")
    show = s.add_parser(
        "show",
        help="parameters, state order, linearization, poles, controllability",
        epilog=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    show.add_argument("name", help="plant name (see 'pendulab plants')")
    show.add_argument("--preset", help="parameter preset (default: the plant's own)")
    show.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="override a parameter (repeatable)"
    )
    show.add_argument("--json", action="store_true", help="print JSON")
    show.set_defaults(run=run_show)


def run_list(args: argparse.Namespace) -> int:
    rows: list[dict[str, Any]] = []
    for name, cls in PLANTS.items():
        rows.append(
            {
                "name": name,
                "description": cls.description,
                "default_preset": cls.default_preset,
                "presets": [
                    {"name": pn, "source": pr.source} for pn, pr in cls.Params.presets.items()
                ],
            }
        )
    if args.json:
        print_json(rows)
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        print(f"{r['name']:<{width}}  {r['description']}")
        presets = ", ".join(
            p["name"] + (" (default)" if p["name"] == r["default_preset"] else "")
            for p in r["presets"]
        )
        print(f"{'':<{width}}  presets: {presets}")
    print("\nshow one with: pendulab plants show NAME [--preset P] [--set key=value ...]")
    return 0


def run_show(args: argparse.Namespace) -> int:
    plant = get_plant(args.name, preset=args.preset, **parse_sets(args.set))
    info = plant.describe()
    if args.json:
        print_json(info)
        return 0
    print(f"{plant.name} — {plant.description}")
    print(f"preset: {info['preset']}")
    print("\nparameters:")
    units = info["parameter_units"]
    for k, v in info["parameters"].items():
        print(f"  {k:<10} = {v:<12.6g} {units[k]}")
    print("\nstates:  " + ", ".join(f"{s['name']} [{s['unit']}]" for s in info["states"]))
    print("inputs:  " + ", ".join(f"{s['name']} [{s['unit']}]" for s in info["inputs"]))
    print("outputs: " + ", ".join(f"{s['name']} [{s['unit']}]" for s in info["outputs"]))
    print(f"\nlinearization at the {info['operating_point']!r} equilibrium:")
    for key in ("A", "B", "C", "D"):
        print(format_matrix(key, info[key]))
    poles = [complex(re, im) for re, im in info["poles"]]
    print("\nopen-loop poles: " + ", ".join(format_complex(p) for p in poles))
    n = len(info["states"])
    print(f"controllability rank: {info['controllability_rank']} of {n}")
    print(f"observability rank:   {info['observability_rank']} of {n}")
    return 0
