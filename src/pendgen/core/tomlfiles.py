"""Reading the TOML files pendgen takes (parameters, gains, scenarios), with clear errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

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
        text = p.read_text()
    except OSError as exc:
        raise InputError(f"{p}: cannot read {kind} file ({exc.strerror})") from None
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: not valid TOML ({exc})") from None
