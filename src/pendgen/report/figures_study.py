"""The figures of ``pendgen study claims``: sensitivity bars and hold-fraction maps."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["sensitivity_figure", "hold_map_figure"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def sensitivity_figure(study: Mapping, path: Path) -> Path:
    """One panel per claim: the factors' sensitivity indices of its margin, largest first."""
    plt = _plt()
    claims = study["claims"]
    fig, axes = plt.subplots(3, 3, figsize=(13, 11))
    for ax, (cid, c) in zip(axes.ravel(), claims.items(), strict=False):
        items = sorted(c["indices"].items(), key=lambda kv: kv[1])[-8:]
        ax.barh([k for k, _ in items], [v for _, v in items], color="tab:blue")
        ax.set_title(f"claim {cid}: holds in {100 * c['hold_fraction']:.0f} %", fontsize=9)
        ax.tick_params(labelsize=7)
    fig.suptitle(f"{study['index']} ({study['method']}, {study['samples']} samples)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def hold_map_figure(
    study: Mapping, factors: Sequence, U: np.ndarray, lines: Sequence[Mapping], path: Path,
    bins: int = 4,
) -> Path:  # fmt: skip
    """One panel per claim: fraction of samples where it holds.

    Over its two deciding factors (unit ranges binned ``bins x bins``; blank: no sample in the bin).
    """
    plt = _plt()
    names = [f.name for f in factors]
    fig, axes = plt.subplots(3, 3, figsize=(13, 11))
    for ax, (cid, c) in zip(axes.ravel(), study["claims"].items(), strict=False):
        dec = (c["deciding_factors"] + [n for n in names if n not in c["deciding_factors"]])[:2]
        i, j = names.index(dec[0]), names.index(dec[1])
        held = np.array([ln["claims"][cid] is True for ln in lines], dtype=float)
        bi = np.minimum((U[:, i] * bins).astype(int), bins - 1)
        bj = np.minimum((U[:, j] * bins).astype(int), bins - 1)
        tot = np.zeros((bins, bins))
        hit = np.zeros((bins, bins))
        np.add.at(tot, (bj, bi), 1)
        np.add.at(hit, (bj, bi), held)
        frac = np.where(tot > 0, hit / np.maximum(tot, 1), np.nan)
        fi, fj = factors[i], factors[j]
        im = ax.imshow(frac, origin="lower", vmin=0, vmax=1, cmap="RdYlGn", aspect="auto",
                       extent=(fi.low, fi.high, fj.low, fj.high))  # fmt: skip
        ax.set_xlabel(f"{fi.name} [{fi.unit}]", fontsize=8)
        ax.set_ylabel(f"{fj.name} [{fj.unit}]", fontsize=8)
        ax.set_title(f"claim {cid}", fontsize=9)
        ax.tick_params(labelsize=7)
    fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.6, label="hold fraction")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
