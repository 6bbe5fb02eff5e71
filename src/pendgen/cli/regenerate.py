"""``pendgen regenerate``: derivations -> ``generated/``, reproducibly (``make regenerate``)."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from pendgen.build.regenerate import Timings, compare, default_target, regenerate
from pendgen.core.errors import InputError

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``pendgen regenerate``."""
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="target folder (default: the package's generated/ folder)",
    )
    parser.add_argument(
        "--check",
        action="store_true",
        help="regenerate into a temporary folder and compare; exit 1 when out of date",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``pendgen regenerate``."""
    target = (args.out or default_target()).resolve()
    timings = Timings()
    t0 = time.perf_counter()
    if args.check:
        with tempfile.TemporaryDirectory() as tmpdir:
            fresh = Path(tmpdir) / "generated"
            regenerate(fresh, timings=timings)
            if not target.is_dir():
                sys.stderr.write(f"pendgen: {target} does not exist; run `make regenerate`\n")
                return 1
            diff = compare(fresh, target)
        if diff:
            sys.stderr.write(
                f"pendgen: {target} is out of date ({len(diff)} files differ: "
                f"{', '.join(diff[:8])}{' ...' if len(diff) > 8 else ''}); run `make regenerate`\n"
            )
            return 1
        print(f"{target} is up to date ({time.perf_counter() - t0:.1f} s: {timings.summary()})")
        return 0
    try:
        manifest = regenerate(target, timings=timings)
    except OSError as exc:
        raise InputError(f"cannot write {target}: {exc.strerror or exc}") from None
    print(
        f"wrote {len(manifest['functions'])} functions to {target} in "
        f"{time.perf_counter() - t0:.1f} s ({timings.summary()})"
    )
    return 0
