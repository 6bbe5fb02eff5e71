"""Packaged data: the parameter, gain, scenario and study-factor tables (TOML)."""
