"""The ``pendgen`` command line: one subcommand per job, each in the module that does it.

Every subcommand module exposes ``configure(parser)`` and ``run(args) -> int``. Errors of
kind :class:`~pendgen.core.errors.PendgenError` become one line on stderr and the contract's exit
code; nothing the user typed wrong ends in a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pendgen.core.errors import PendgenError

__all__ = ["main", "COMMANDS"]

# subcommand -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "regenerate": ("pendgen.build.regenerate", "derivations -> generated/ (reproducible)"),
    "show": ("pendgen.symbolic.show", "print the derived equations of one model"),
    "verify": ("pendgen.paper.verify", "compare the derivation with the paper's equations"),
    "simulate": ("pendgen.cli.simulate", "one closed-loop run: data, metrics and figures"),
    "reproduce": ("pendgen.report.reproduce", "every scenario of the paper's Section 5"),
    "roa": ("pendgen.sim.roa", "region of attraction per controller"),
    "check-gains": (
        "pendgen.cli.check_gains",
        "the paper's stability conditions for given gains",
    ),
    "export-c": ("pendgen.runtime.export_c", "self-contained C of one generated function"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, as the contract says
        self.print_usage(sys.stderr)
        sys.stderr.write(f"pendgen: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand that is available."""
    parser = _Parser(prog="pendgen", description=__doc__.splitlines()[0])
    from pendgen import __version__

    parser.add_argument("--version", action="version", version=f"pendgen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            p.set_defaults(_run=None, _missing=module)
            continue
        mod.configure(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``pendgen`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args._run is None:
        sys.stderr.write(
            f"pendgen: {args.command} is not available in this build ({args._missing} is missing)\n"
        )
        return 2
    try:
        return int(args._run(args) or 0)
    except PendgenError as exc:
        sys.stderr.write(f"pendgen: error: {exc}\n")
        return exc.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("pendgen: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
