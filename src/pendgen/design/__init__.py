"""pendgen.design."""
