"""pendgen.symbolic."""
