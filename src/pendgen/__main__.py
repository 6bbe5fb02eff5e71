"""``python -m pendgen`` runs the command line."""

from pendgen.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
