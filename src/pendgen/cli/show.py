"""``pendgen show MODEL``: the derived equations of one model, as text or LaTeX.

Exit codes: 0 done; 2 an unknown model.
"""

from __future__ import annotations

import argparse

from pendgen.symbolic.show import render, showable_models

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``pendgen show`` to ``parser``."""
    parser.add_argument("model", help=f"one of: {', '.join(showable_models())}")
    parser.add_argument("--format", choices=("text", "latex"), default="text")


def run(args: argparse.Namespace) -> int:
    """Print the equations of ``args.model``; 0."""
    print(render(args.model, args.format), end="")
    return 0
