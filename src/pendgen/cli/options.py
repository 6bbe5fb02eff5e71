"""Shared option checks and stage lines of the subcommands (not a subcommand itself).

The upper limits of the sizes a user types, written once (the CLI reference lists them):

* a simulated duration (``simulate --duration``, ``roa --horizon``, ``reproduce --duration``
  and ``--mc-duration``) is at most :data:`~pendgen.sim.batch.MAX_DURATION` seconds;
* a study (``roa --basin``: angles x rates x controllers; ``reproduce --mc-runs``: runs per
  controller and system, ``--basin`` likewise) has at most :data:`~pendgen.sim.cases.MAX_RUNS`
  runs;
* a bisection tolerance (``roa --tol``) lies in [:data:`MIN_TOL_DEG`, :data:`MAX_TOL_DEG`].

Beyond a limit the subcommand stops before any run with one line on stderr and exit 2.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

from pendgen.core.errors import InputError
from pendgen.sim.batch import MAX_DURATION
from pendgen.sim.cases import MAX_RUNS

__all__ = [
    "MAX_DURATION",
    "MAX_RUNS",
    "MIN_TOL_DEG",
    "MAX_TOL_DEG",
    "check_duration",
    "check_grid",
    "check_runs",
    "check_tol",
    "Stages",
]

#: Finest bisection tolerance [deg]: below it the answer is noise of the fall test.
MIN_TOL_DEG = 1e-3
#: Coarsest bisection tolerance [deg].
MAX_TOL_DEG = 10.0


def check_duration(option: str, value: float | None) -> float | None:
    """``value`` if it is a positive number of seconds at most :data:`MAX_DURATION` (or None).

    Raises
    ------
    InputError
        Naming the option and the limit.
    """
    if value is not None and not (math.isfinite(value) and 0 < value <= MAX_DURATION):
        raise InputError(f"{option} = {value!r} s: must be positive and at most {MAX_DURATION:g} s")
    return value


def check_runs(option: str, runs: int) -> int:
    """``runs`` if it is between 0 and :data:`MAX_RUNS`; :class:`InputError` otherwise."""
    if not 0 <= runs <= MAX_RUNS:
        raise InputError(f"{option} = {runs}: must be between 0 and {MAX_RUNS:,} runs")
    return runs


def check_grid(option: str, grid: tuple[int, int], copies: int) -> tuple[int, int]:
    """A checked basin grid ``(n_angle, n_rate)``.

    ``(0, 0)`` or both >= 2, at most :data:`MAX_RUNS` runs for its ``copies`` (one per controller,
    or per controller and system).
    """
    na, nr = grid
    if (na, nr) == (0, 0):
        return grid
    if na < 2 or nr < 2:
        raise InputError(f"{option} {na} {nr}: need at least 2 x 2 grid points (0 0 skips)")
    if na * nr * copies > MAX_RUNS:
        raise InputError(
            f"{option} {na} {nr}: {na * nr * copies:,} runs ({copies} grids), at most {MAX_RUNS:,}"
        )
    return grid


def check_tol(option: str, tol_deg: float) -> float:
    """A bisection tolerance in [:data:`MIN_TOL_DEG`, :data:`MAX_TOL_DEG`] degrees."""
    if not (math.isfinite(tol_deg) and MIN_TOL_DEG <= tol_deg <= MAX_TOL_DEG):
        raise InputError(
            f"{option} = {tol_deg!r} deg: must be between {MIN_TOL_DEG:g} and {MAX_TOL_DEG:g} deg"
        )
    return tol_deg


class Stages:
    """Lines on stderr for the stages of a subcommand.

    One line per stage when it ends, nothing when quiet. The long stages themselves draw a progress
    bar on a terminal (the study runner's tqdm bar, the simulation's bar); ``bar`` says whether
    stderr is one.

    Parameters
    ----------
    command : str
        The subcommand, the prefix of every line.
    quiet : bool
        Print nothing.
    """

    def __init__(self, command: str, quiet: bool) -> None:
        self.command, self.quiet = command, quiet
        self.bar = not quiet and sys.stderr.isatty()

    def log(self, message: str) -> None:
        """One line ``pendgen <command>: <message>`` on stderr (none when quiet)."""
        if not self.quiet:
            sys.stderr.write(f"pendgen {self.command}: {message}\n")
            sys.stderr.flush()

    @contextmanager
    def stage(self, what: str) -> Iterator[None]:
        """Time a stage and log ``<what> in <t> s`` when it ends."""
        t0 = time.perf_counter()
        yield
        self.log(f"{what} in {time.perf_counter() - t0:.1f} s")
