"""pendgen.report."""
