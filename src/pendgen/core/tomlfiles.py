"""Reading the TOML files pendgen takes (parameters, gains, scenarios), with clear errors.

Each file is read and parsed once per process and file version: :func:`file_version` is the
key (absolute path, inode, size, modification and change times), so an edited or replaced
file is read again. The loaders built on these files (parameters, gains, scenarios) keep
their validated results under the same key and hand out copies.
"""

from __future__ import annotations

import os
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Any

from pendgen.core.errors import InputError

__all__ = ["read_toml", "file_version"]

FileVersion = tuple[str, int, int, int, int]


def file_version(path: str | Path, kind: str) -> FileVersion:
    """The key of the current version of a file: a changed file has a new one.

    Parameters
    ----------
    path : str or Path
    kind : str
        What the file is ("parameter", "gain", "scenario"), for the message.

    Returns
    -------
    tuple
        ``(absolute path, st_ino, st_size, st_mtime_ns, st_ctime_ns)``. A file rewritten in
        place to the same size within one tick of the file system's clock keeps its key
        (the limit of any cache keyed by file times).

    Raises
    ------
    InputError
        The file cannot be read; the message names the file.
    """
    # the absolute path, not the resolved one: realpath costs a syscall per component
    where = os.fspath(path)
    if not os.path.isabs(where):
        where = os.path.abspath(where)
    try:
        st = os.stat(where)
    except OSError as exc:
        raise InputError(f"{Path(path)}: cannot read {kind} file ({exc.strerror})") from None
    return where, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns


def read_toml(path: str | Path, kind: str) -> tuple[str, dict]:
    """The text and the parsed content of a TOML file.

    Parameters
    ----------
    path : str or Path
    kind : str
        What the file is ("parameter", "gain", "scenario"), for the message.

    Returns
    -------
    text : str
    data : dict
        The caller's own copy (editing it changes no later result).

    Raises
    ------
    InputError
        The file cannot be read or is not valid TOML; the message names the file.
    """
    p = Path(path)
    try:
        text, data = _parse(file_version(p, kind))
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
def _parse(version: FileVersion) -> tuple[str, dict]:
    """Read and parse once per process and file version (a changed file is read again)."""
    text = Path(version[0]).read_text()
    return text, tomllib.loads(text)
