"""``python -m pendgen`` runs the command line."""

from pendgen.cli import main

raise SystemExit(main())
