"""Small helpers for writing reports: atomic files, Markdown tables, number formats.

Every file is written to a temporary name in the same folder and moved into place with
:func:`os.replace`, so a reader (or a crash) never sees a half-written file.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from pendgen.core.errors import InputError

__all__ = [
    "ANGLES",
    "atomic_write",
    "locked",
    "write_json",
    "save_figure",
    "md_table",
    "json_safe",
    "fmt_value",
    "fmt_range",
    "prepare_folder",
    "remove_stale_temporaries",
]

ANGLES = frozenset({"alpha", "beta", "phi"})
_TMP_TAG = ".pendgen-tmp"


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}{_TMP_TAG}")


def atomic_write(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and :func:`os.replace`.

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist.
    data : str or bytes
        Text (written as UTF-8) or bytes.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    tmp = _tmp_name(path)
    try:
        if isinstance(data, str):
            tmp.write_text(data, encoding="utf-8")
        else:
            tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


@contextlib.contextmanager
def locked(path: str | Path) -> Iterator[None]:
    """Hold an exclusive advisory lock on ``path`` (created if absent) for the ``with`` body.

    For work that several processes may start at once (a compile, a derivation): the second
    waits for the first and then finds its result. The kernel releases the lock of a process
    that dies.
    """
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def json_safe(obj):
    """``obj`` with numpy scalars and arrays made plain and non-finite floats as ``None``."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_safe(v) for v in obj.tolist()]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def write_json(path: str | Path, obj) -> Path:
    """Write ``obj`` as indented, strict JSON (no NaN), atomically."""
    return atomic_write(path, json.dumps(json_safe(obj), indent=2, allow_nan=False) + "\n")


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Save a Matplotlib figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    tmp = _tmp_name(path)
    try:
        fig.savefig(tmp, dpi=dpi, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if tmp.exists():
            tmp.unlink()
    return path


def md_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table (cells are escaped for ``|``)."""

    def cell(x) -> str:
        return str(x).replace("|", "\\|")

    lines = ["| " + " | ".join(cell(h) for h in headers) + " |"]
    lines.append("| " + " | ".join("---" for _ in headers) + " |")
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def fmt_value(signal: str, value: float | None, digits: int = 2) -> str:
    """A signal value for a table: angles in degrees (input in rad), positions in m."""
    if value is None or not math.isfinite(value):
        return "-"
    if signal in ANGLES:
        return f"{math.degrees(value):+.{digits}f}°"
    return f"{value:.{digits + 1}f} m"


def fmt_range(signal: str, lo: float | None, hi: float | None, digits: int = 2) -> str:
    """A steady-state range ``[lo, hi]`` (rad or m) as text, angles in degrees."""
    if lo is None or hi is None:
        return "-"
    if signal in ANGLES:
        return f"{math.degrees(lo):+.{digits}f}° to {math.degrees(hi):+.{digits}f}°"
    return f"{lo:+.{digits + 2}f} to {hi:+.{digits + 2}f} m"


def prepare_folder(out: str | Path) -> Path:
    """Create ``out`` (and parents) and check it is writable.

    Raises
    ------
    InputError
        When the folder cannot be created or is not writable.
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{out}: cannot create output folder ({exc.strerror})") from None
    if not out.is_dir() or not os.access(out, os.W_OK):
        raise InputError(f"{out}: output folder is not writable")
    return out


def remove_stale_temporaries(out: str | Path) -> int:
    """Delete temporary files this module left in ``out`` (e.g. after a kill); their count."""
    n = 0
    for p in Path(out).rglob(f"*{_TMP_TAG}"):
        try:
            p.unlink()
            n += 1
        except OSError:
            pass
    return n
