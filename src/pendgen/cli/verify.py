"""``pendgen verify``: the paper's printed equations against the derivation, as an erratum.

Exit codes: 0 done; 1 ``--strict`` and some entry is a mismatch; 2 an unknown equation id.
"""

from __future__ import annotations

import argparse
import sys
import time

from pendgen.paper.render import FORMATS, render
from pendgen.paper.verify import verify

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``pendgen verify`` to ``parser``."""
    parser.add_argument(
        "--equation",
        action="extend",
        nargs="+",
        metavar="ID",
        default=None,
        help="only these entries (the paper's numbers: 12, 24, Delta, 23.u2 ...); repeatable",
    )
    parser.add_argument(
        "--format", choices=list(FORMATS), default="table", help="output format (default: table)"
    )
    parser.add_argument("--strict", action="store_true", help="exit 1 when any entry is a mismatch")


def run(args: argparse.Namespace) -> int:
    """Run ``pendgen verify``; 1 with ``--strict`` and a mismatch, else 0."""
    t0 = time.perf_counter()
    results = verify(args.equation)
    sys.stdout.write(render(results, args.format))
    if args.format == "table":
        sys.stderr.write(
            f"pendgen verify: {len(results)} entries in {time.perf_counter() - t0:.1f} s\n"
        )
    if args.strict and any(r.status == "mismatch" for r in results):
        return 1
    return 0
