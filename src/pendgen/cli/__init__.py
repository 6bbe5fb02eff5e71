"""The ``pendgen`` command line: :func:`main` and one thin module per subcommand."""

from pendgen.cli.app import main

__all__ = ["main"]
