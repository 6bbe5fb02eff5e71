"""pendgen.runtime."""
