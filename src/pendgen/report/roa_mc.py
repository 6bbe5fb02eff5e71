"""Beyond the paper: the region of attraction and the Monte Carlo stages of the report.

Each stage runs its study for both systems and all three controllers, draws its figures into
the report folder and returns what goes into ``roa.json`` / ``monte_carlo.json`` (figure file
names relative to ``index.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from pendgen.core.files import ANGLES
from pendgen.core.params import Parameters
from pendgen.core.registry import PAPER_SYSTEMS
from pendgen.report.content import Figure, Paragraph, Section, Table
from pendgen.report.context import ReportContext
from pendgen.report.figures import LABELS, basin_figure, monte_carlo_figure
from pendgen.report.section5 import CONTROLLERS
from pendgen.runtime.layout import layout
from pendgen.sim import roa as roa_mod
from pendgen.sim import robustness as rb

__all__ = [
    "ROA_DIRECTIONS",
    "roa_stage",
    "monte_carlo_stage",
    "roa_sections",
    "monte_carlo_sections",
]

#: (system, direction) probed by bisection; ``-beta`` also gets a basin grid
ROA_DIRECTIONS = (("rotary", "beta"), ("spherical", "beta"), ("spherical", "diagonal"))


def roa_stage(
    out: Path,
    *,
    params: Mapping[str, Parameters],
    gains: Mapping[str, Mapping],
    tol_deg: float,
    basin: tuple[int, int],
    scheduler: str | None = None,
    quiet: bool = True,
) -> dict:
    """Largest recovered start by bisection, and the (beta, beta_dot) basin per system.

    Parameters
    ----------
    out : Path
        The report folder (basin PNGs go there).
    params, gains : mapping
        Per system.
    tol_deg : float
        Bisection tolerance [deg].
    basin : tuple of int
        Basin grid (angles, rates); no basin when a size is below 2.
    scheduler : str, optional
        Where the basin study runs (:func:`pendgen.sim.study.run_study`).
    quiet : bool
        No progress bar (or per-minute lines) of the basin study.

    Returns
    -------
    dict
        ``{"bisection": {"<system>-<direction>": ...}, "basin": {"<system>-beta": ...}}``.
    """
    roa: dict = {"bisection": {}, "basin": {}}
    tol = math.radians(tol_deg)
    for s, d in ROA_DIRECTIONS:
        roa["bisection"][f"{s}-{d}"] = roa_mod.region_of_attraction(
            s, CONTROLLERS, direction=d, tol=tol, params=params[s], gains=gains[s]
        ).to_dict()
    if min(basin) < 2:
        return roa
    for s in PAPER_SYSTEMS:
        bis = roa["bisection"][f"{s}-beta"]["controllers"]
        top = max(v["boundary_deg"] for v in bis.values())
        # the grid spans well past the widest bisection boundary, within the fall limit
        lim = math.radians(min(75.0, max(10.0, 1.6 * top)))
        angles = np.linspace(-lim, lim, basin[0])
        rates = np.linspace(-6.0, 6.0, basin[1])
        name = f"roa_basin_{s}_beta.png"
        b = roa_mod.basin_study(
            s,
            CONTROLLERS,
            angles,
            rates,
            direction="beta",
            params=params[s],
            gains=gains[s],
            scheduler=scheduler,
            quiet=quiet,
        )
        basin_figure(
            b.recovers,
            angles,
            rates,
            out / name,
            title=f"{s}: recovering initial (beta, beta_dot)",
            boundaries={c: v["boundary_deg"] for c, v in bis.items()},
        )
        roa["basin"][f"{s}-beta"] = b.to_dict() | {"figure": name}
    return roa


def monte_carlo_stage(
    out: Path,
    *,
    params: Mapping[str, Parameters],
    gains: Mapping[str, Mapping],
    runs: int,
    spread: float,
    seed: int,
    duration: float,
    scheduler: str | None = None,
    quiet: bool = True,
) -> dict:
    """The seeded Monte Carlo over plant parameters, per system, with its figure.

    Parameters
    ----------
    out : Path
        The report folder (PNGs go there).
    params, gains : mapping
        Per system (the nominal values the spread is around; the controllers keep them).
    runs : int
        Plants per system (the same sample for every controller).
    spread : float
        Relative half-width of the uniform parameter draw.
    seed : int
    duration : float
        Horizon of each run [s].
    scheduler : str, optional
        Where the study runs.
    quiet : bool
        No progress bar (or per-minute lines) of the study.

    Returns
    -------
    dict
        ``{system: {... "summary", "figure", "runs"}}``.
    """
    mc: dict = {}
    for s in PAPER_SYSTEMS:
        r = rb.monte_carlo(
            s,
            CONTROLLERS,
            n=runs,
            spread=spread,
            seed=seed,
            duration=duration,
            params=params[s],
            gains=gains[s],
            scheduler=scheduler,
            quiet=quiet,
        )
        name = f"monte_carlo_{s}.png"
        monte_carlo_figure(r, out / name)
        mc[s] = {k: v for k, v in r.items() if k != "controllers"}
        mc[s]["summary"] = rb.summarize(r)
        mc[s]["figure"] = name
        mc[s]["runs"] = r["controllers"]
    return mc


def _deg(v: float) -> str:
    return f"{math.degrees(v):.2f}°"


def roa_sections(ctx: ReportContext) -> list[Section]:
    """The bisection boundaries per controller and the basin figures."""
    roa = ctx.roa
    if not roa:
        return [Section("Region of attraction").add(Paragraph("Not computed (`--roa-tol 0`)."))]
    first = next(iter(roa["bisection"].values()))
    sec = Section("Region of attraction (beyond the paper)").add(
        Paragraph(
            "The paper shows one start each (40° rotary, 30° spherical). Here the largest "
            "initial deviation each controller recovers from is measured by bisection over "
            f"batched compiled runs (64 candidates per call, tolerance {first['tol_deg']:g}°). "
            f"Recovery: {first['criterion']}. Search range 0 to the fall limit "
            f"({first['search_deg'][1]:.1f}°). The spherical system is probed along beta "
            "(alpha = 0) and along the diagonal alpha = beta (the paper's Figure 16 start)."
        )
    )
    rows = [
        (
            r["system"],
            r["direction"],
            LABELS.get(c, c),
            f"{v['boundary_deg']:.2f}°",
            f"[{v['bracket_deg'][0]:.2f}°, {v['bracket_deg'][1]:.2f}°]",
            v["status"],
            str(v["runs"]),
        )
        for r in roa["bisection"].values()
        for c, v in r["controllers"].items()
    ]
    sec.add(
        Table(
            ("system", "direction", "controller", "largest recovered", "bracket", "status", "runs"),
            tuple(rows),
            caption="Largest recovered initial deviation (bisection)",
        )
    )
    for key, b in roa.get("basin", {}).items():
        fractions = ", ".join(
            f"{LABELS.get(c, c)} {100 * f:.0f}%" for c, f in b["fraction"].items()
        )
        sec.add(
            Figure(
                b["figure"],
                f"Basin of attraction, {key}: initial angle × initial rate "
                f"({len(b['angles_deg'])} × {len(b['rates'])} grid, same criterion; blue "
                "recovers, dashed lines ± the bisection boundary at zero rate). Fraction of the "
                f"grid recovering: {fractions}.",
                f"basin {key}",
            )
        )
    return [sec]


def _mc_cell(q: str, d: Mapping) -> str:
    if d["median"] is None:
        return "-"
    if q in ANGLES:
        return f"{_deg(d['median'])} / {_deg(d['p95'])}"
    return f"{d['median']:.4f} / {d['p95']:.4f} m"


def monte_carlo_sections(ctx: ReportContext) -> list[Section]:
    """Balancing fraction and deviations per controller over the sampled plants."""
    mc = ctx.mc
    if not mc:
        return [Section("Robustness: Monte Carlo").add(Paragraph("Not computed (`--mc-runs 0`)."))]
    any_ = next(iter(mc.values()))
    sec = Section("Robustness: Monte Carlo over plant parameters (beyond the paper)").add(
        Paragraph(
            f"{any_['n']} plants per system, the same seeded sample (seed {any_['seed']}) for "
            f"every controller: {', '.join(any_['perturbed'])} drawn independently and "
            f"uniformly within ±{100 * any_['spread']:.0f}% of nominal (g, n, V_max nominal); "
            "the controllers keep the nominal model. The pendulum inertias are drawn as a "
            "physical body: the second moments of its mass distribution scaled within the same "
            "spread and the inertias rebuilt from them (so the triangle inequality always holds; "
            "for the slender bar the two transverse inertias move together). Each run starts "
            f"from the nominal scenario's lean and lasts {any_['duration']:g} s (ideal sensors, "
            "no disturbance); *balances* = never beyond the fall limit. Max |deviation| over "
            "the balancing runs."
        )
    )
    rows = []
    for s, m in mc.items():
        qs = layout(s).pendulum + ["x", "y"]
        for c, v in m["summary"].items():
            dev = ", ".join(f"{q}: {_mc_cell(q, v['max_abs'][q])}" for q in qs)
            rows.append(
                (
                    s,
                    LABELS.get(c, c),
                    f"{v['balanced']}/{v['n']}",
                    f"{100 * v['fraction']:.1f}% [{100 * v['ci95'][0]:.1f}, "
                    f"{100 * v['ci95'][1]:.1f}]",
                    dev,
                )
            )
    sec.add(
        Table(
            (
                "system",
                "controller",
                "balanced",
                "fraction [95% CI]",
                "max |dev| median / 95th percentile",
            ),
            tuple(rows),
            caption="Balancing plants per controller",
        )
    )
    for s, m in mc.items():
        sec.add(
            Figure(
                m["figure"],
                f"Monte Carlo, {s}: maximum |deviation| per controller over the balancing "
                "runs (box: quartiles, whiskers 5–95 %).",
                f"Monte Carlo {s}",
            )
        )
    return [sec]
