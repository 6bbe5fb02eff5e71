"""Figures in the paper's style: angles, robot position and X-Y trajectory against time.

Each function takes one or more :class:`~pendgen.simulation.SimulationResult` (overlaid, one
line per controller, as in the paper's Figures 6-16) and writes one PNG.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")  # files only; never a window
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["angles_figure", "position_figure", "trajectory_figure", "save_all"]

_LABEL = {
    "lqr": "LQR",
    "smc": "Conventional SM",
    "stsmc": "Second-order SM",
    "stsmc-printed": "Second-order SM (printed (41))",
}
_GREEK = {"alpha": r"$\alpha$", "beta": r"$\beta$", "phi": r"$\phi$"}


def _save(fig, path: Path) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    os.replace(tmp, path)
    return path


def _label(r) -> str:
    text = _LABEL.get(r.controller, r.controller)
    return text + (" (fell)" if r.fell else "")


def _time_panels(
    results: Sequence, names: list[str], ylabels: list[str], scale, path: Path, title: str
) -> Path:
    """One panel per signal against time, one line per result."""
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.3 * len(names)), sharex=True)
    for ax, q, ylabel in zip(axes, names, ylabels, strict=True):
        for r in results:
            ax.plot(r.t, scale(r.signals[q]), label=_label(r), lw=1)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(fontsize=8)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def angles_figure(results: Sequence, path: Path, title: str = "") -> Path:
    """Pendulum angle(s) and the robot's rotation angle [deg] against time [s]."""
    names = ["beta", "phi"] if results[0].system == "rotary" else ["alpha", "beta", "phi"]
    return _time_panels(
        results, names, [f"{_GREEK[q]} [deg]" for q in names], np.degrees, path, title
    )


def position_figure(results: Sequence, path: Path, title: str = "") -> Path:
    """Robot position x and y [m] against time [s]."""
    return _time_panels(results, ["x", "y"], ["x [m]", "y [m]"], np.asarray, path, title)


def trajectory_figure(results: Sequence, path: Path, title: str = "") -> Path:
    """The robot's path in the X-Y plane [m]."""
    fig, ax = plt.subplots(figsize=(5, 5))
    for r in results:
        ax.plot(r.signals["x"], r.signals["y"], label=_label(r), lw=1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def save_all(results: Sequence, out: Path, prefix: str = "", title: str = "") -> list[Path]:
    """The three figures of a run (or of runs overlaid) into ``out``."""
    out = Path(out)
    return [
        angles_figure(results, out / f"{prefix}angles.png", title),
        position_figure(results, out / f"{prefix}position.png", title),
        trajectory_figure(results, out / f"{prefix}trajectory.png", title),
    ]
