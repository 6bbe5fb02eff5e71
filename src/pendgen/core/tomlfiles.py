"""Reading the TOML files pendgen takes (parameters, gains, scenarios), with clear errors."""

from __future__ import annotations

import os
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Any

from pendgen.core.errors import InputError

__all__ = ["read_toml"]


def read_toml(path: str | Path, kind: str) -> tuple[str, dict]:
    """The text and the parsed content of a TOML file.

    Parameters
    ----------
    path : str or Path
    kind : str
        What the file is ("parameter", "gain", "scenario"), for the message.

    Raises
    ------
    InputError
        The file cannot be read or is not valid TOML; the message names the file.
    """
    p = Path(path)
    try:
        st = p.stat()
        # the absolute path, not the resolved one: realpath costs a syscall per component
        text, data = _parse(os.path.abspath(p), st.st_mtime_ns, st.st_size)
    except OSError as exc:
        raise InputError(f"{p}: cannot read {kind} file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: not valid TOML ({exc})") from None
    return text, _copy(data)  # callers may edit their copy


def _copy(o: Any) -> Any:
    """A deep copy of parsed TOML: tables and arrays copied, the values (immutable) shared.

    Several times faster than ``copy.deepcopy``, which was a third of a ``load_params``.
    """
    if isinstance(o, dict):
        return {k: _copy(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_copy(v) for v in o]
    return o


@lru_cache(maxsize=64)
def _parse(path: str, mtime_ns: int, size: int) -> tuple[str, dict]:  # noqa: ARG001
    """Read and parse once per process and file version (a changed file is read again).

    ``mtime_ns`` and ``size`` are read by nothing but the cache: they are part of its key.
    """
    text = Path(path).read_text()
    return text, tomllib.loads(text)
