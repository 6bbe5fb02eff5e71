"""Output folders that are either the previous complete result or the new one, never a mix.

Every command that writes a folder (``simulate --out``, ``roa --out``, ``reproduce --out``,
``export-c --out``) writes into a staging folder beside the target,
``.<name>.pendgen-staging-<pid>``, and moves it into place only when complete:

1. the staging folder gets the marker file :data:`MARKER` (what wrote it);
2. an existing target (a pendgen output) is renamed to ``.<name>.pendgen-old``;
3. the staging folder is renamed to the target; the old one is deleted.

Steps 2 and 3 are two renames in one folder; a crash between them leaves the previous result
under ``.<name>.pendgen-old``, which the next run into the same target puts back before it
starts. Ctrl-C, SIGTERM or an error midway remove the staging folder (the target is
untouched). A non-empty target without the marker is not a pendgen output and is never
replaced without ``force``.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from pendgen.core.errors import InputError

__all__ = ["MARKER", "staged_folder", "is_pendgen_output"]

#: The file that marks a folder as a complete pendgen output.
MARKER = ".pendgen-output.json"


def is_pendgen_output(folder: Path) -> bool:
    """Whether ``folder`` holds a complete output written through :func:`staged_folder`."""
    return (folder / MARKER).is_file()


def _recover(target: Path) -> None:
    """Undo what an earlier run killed mid-swap or mid-write left beside ``target``."""
    old = target.parent / f".{target.name}.pendgen-old"
    if old.is_dir():
        if target.exists():
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(old, target)
    for stale in target.parent.glob(f".{target.name}.pendgen-staging-*"):
        pid = stale.name.rsplit("-", 1)[-1]
        if not (pid.isdigit() and _alive(int(pid))):
            shutil.rmtree(stale, ignore_errors=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def staged_folder(target: str | Path, *, command: str, force: bool = False) -> Iterator[Path]:
    """Yield a fresh staging folder; on success it replaces ``target`` as a whole.

    Parameters
    ----------
    target : path-like
        The output folder the user asked for.
    command : str
        What writes it (recorded in the marker).
    force : bool
        Replace a non-empty ``target`` that is not a pendgen output.

    Raises
    ------
    InputError
        ``target`` is a file, or a non-empty folder that is not a pendgen output (without
        ``force``), or its parent cannot be written.
    """
    target = Path(target).absolute()
    if target.exists() and not target.is_dir():
        raise InputError(f"{target}: exists and is not a folder")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot write {target}: {exc.strerror}") from None
    if not os.access(target.parent, os.W_OK):
        raise InputError(f"cannot write {target}: {target.parent} is not writable")
    _recover(target)
    if target.is_dir() and any(target.iterdir()) and not is_pendgen_output(target) and not force:
        raise InputError(
            f"{target}: not empty and not a pendgen output; choose another folder or pass "
            "--force to replace it"
        )
    staging = target.parent / f".{target.name}.pendgen-staging-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    try:
        yield staging
        from pendgen import __version__

        (staging / MARKER).write_text(
            json.dumps({"command": command, "pendgen": __version__}, indent=2) + "\n"
        )
        old = target.parent / f".{target.name}.pendgen-old"
        if target.exists():
            os.replace(target, old)
        os.replace(staging, target)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
