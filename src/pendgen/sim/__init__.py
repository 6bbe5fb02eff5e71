"""pendgen.sim."""
