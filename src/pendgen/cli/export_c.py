"""``pendgen export-c``: generated C for use outside Python.

* ``pendgen export-c NAME --out DIR``: one generated function as standalone C99
  (:func:`pendgen.runtime.export_c.export`);
* ``pendgen export-c --target dsp --system S --controller C --out DIR [--precision
  double|single] [--force] [--params FILE] [--gains FILE]``: the whole 1 kHz controller side
  (encoder counts in, saturated voltages out) as one C99 step
  (:func:`pendgen.runtime.export_dsp.export_dsp`), configured from the TOML files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pendgen.core import registry
from pendgen.core.errors import InputError
from pendgen.core.outputs import staged_folder

__all__ = ["configure", "run"]

TARGETS = ("function", "dsp")


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``pendgen export-c``."""
    parser.add_argument(
        "name", nargs="?", metavar="NAME", help="a generated function, e.g. rotary_ode"
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    parser.add_argument(
        "--target",
        default="function",
        choices=TARGETS,
        help="function: one generated function (NAME); dsp: the controller side of a sample",
    )
    parser.add_argument("--system", help=f"with --target dsp: {', '.join(registry.SYSTEMS)}")
    parser.add_argument(
        "--controller", help=f"with --target dsp: {', '.join(registry.CONTROLLERS)}"
    )
    parser.add_argument("--precision", default="double", choices=("double", "single"))
    parser.add_argument("--force", action="store_true", help="replace a non-empty DIR")
    parser.add_argument("--params", help="parameter file (TOML): only the keys it changes")
    parser.add_argument("--gains", help="gain file (TOML): only the keys it changes")


def _run_function(args: argparse.Namespace) -> int:
    from pendgen.runtime.export_c import export

    if args.name is None:
        raise InputError("export-c: NAME is required (or --target dsp)")
    with staged_folder(args.out, command="export-c", force=args.force) as stage:
        files = export(args.name, stage)
    print(f"wrote {', '.join(p.name for p in files)} to {args.out}")
    print(f"build: make -C {args.out}  ->  {args.out}/{args.name} --help")
    return 0


def _run_dsp(args: argparse.Namespace) -> int:
    from pendgen.runtime.export_dsp import config_vector, export_dsp

    if args.name is not None:
        raise InputError(f"export-c --target dsp takes no NAME (got {args.name!r})")
    if not args.system or not args.controller:
        raise InputError("export-c --target dsp needs --system and --controller")
    registry.check_names(args.system, [args.controller])
    cfg = config_vector(args.system, args.controller, params=args.params, gains=args.gains)
    source = (
        f"parameters: {args.params or 'the packaged params.toml'}; "
        f"gains: {args.gains or 'the packaged gains.toml'}; encoder constants and Ts: "
        "the packaged scenarios.toml [common]"
    )
    exp = export_dsp(
        args.system,
        args.controller,
        args.out,
        config=cfg,
        precision=args.precision,
        force=args.force,
        source=source,
    )
    print(f"wrote {', '.join(p.name for p in exp.files)} to {args.out}")
    print(
        f"{exp.prefix}: {exp.ops} operations per step, state {exp.state_bytes} bytes"
        + (f", stack {exp.stack_bytes['chain']} bytes" if exp.stack_bytes else "")
    )
    print(f"build: make -C {args.out}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``pendgen export-c``."""
    if args.target == "dsp":
        return _run_dsp(args)
    return _run_function(args)
