"""The per-user cache folder of pendgen: compiled loops, stored derivations, cached studies."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_dir"]

_cache_dirs: dict[tuple, Path] = {}


def cache_dir() -> Path:
    """``$PENDGEN_CACHE``, else ``$XDG_CACHE_HOME/pendgen``, else ``~/.cache/pendgen``."""
    env = os.environ.get("PENDGEN_CACHE")
    key = (env, os.environ.get("XDG_CACHE_HOME"), os.environ.get("HOME"))
    found = _cache_dirs.get(key)
    if found is None:  # Path arithmetic per load() call: once per setting
        if env:
            found = Path(env).expanduser()
        else:
            base = key[1] or os.path.join(os.path.expanduser("~"), ".cache")
            found = Path(base) / "pendgen"
        _cache_dirs[key] = found
    return found
