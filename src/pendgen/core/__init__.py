"""pendgen.core."""
