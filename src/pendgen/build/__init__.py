"""pendgen.build."""
