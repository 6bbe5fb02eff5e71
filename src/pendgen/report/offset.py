"""Beyond the paper: the off-centre mount -- recoverable lean and yaw against the offset ``Rc``.

The paper's Section 4 says the gimbal may sit off-centre, but designs only the centred case.
For a handful of offsets from the centre to the chassis radius ``Lc`` this module measures,
per controller of ``spherical-offset``:

* the largest recoverable initial lean (:func:`pendgen.sim.roa.region_of_attraction`, the
  ROA section's criterion), with ``Rc`` overriding the default plant *and* the controller's
  nominal model (the LQR is redesigned on the off-centre linearization at each offset, the
  sliding modes keep the paper's decoupled cart-pole design, which has no ``Rc``);
* the peak yaw ``max |phi|`` of the ``nominal`` scenario and of the start at that largest
  lean (one batched :func:`pendgen.simulate_many` call per controller, ``Rc`` per run).

Parameters must be > 0, so the centred row is ``Rc = RC_CENTRED`` (1 um), not exactly 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pendgen.core.files import md_table
from pendgen.core.params import load_params
from pendgen.core.registry import check_names
from pendgen.sim.batch import simulate_many
from pendgen.sim.roa import RecoveryCriterion, region_of_attraction

__all__ = [
    "SYSTEM",
    "RC_CENTRED",
    "OffsetStudy",
    "default_offsets",
    "offset_study",
    "offset_figure",
    "offset_md",
]

SYSTEM = "spherical-offset"
RC_CENTRED = 1e-6  # m: the "centred" offset (a parameter must be > 0)


@dataclass(frozen=True)
class OffsetStudy:
    """Results of :func:`offset_study`; lists are per offset, in the order of ``offsets_m``.

    Attributes
    ----------
    system, direction : str
    offsets_m : list of float
    lean_deg : dict
        Controller -> largest recovered initial lean [deg].
    status : dict
        Controller -> bisection status per offset.
    yaw_nominal_deg, yaw_at_lean_deg : dict
        Controller -> peak ``|phi|`` [deg] in the nominal scenario / from the largest lean.
    fell_nominal : dict
        Controller -> whether the nominal run fell.
    criterion : str
    tol_deg : float
    """

    system: str
    direction: str
    offsets_m: list[float]
    lean_deg: dict[str, list[float]]
    status: dict[str, list[str]]
    yaw_nominal_deg: dict[str, list[float]]
    yaw_at_lean_deg: dict[str, list[float]]
    fell_nominal: dict[str, list[bool]]
    criterion: str
    tol_deg: float

    def as_dict(self) -> dict:
        """Plain data, for ``roa.json``."""
        return asdict(self)


def default_offsets(n: int = 5) -> list[float]:
    """``n`` offsets from the centre (:data:`RC_CENTRED`) to the chassis radius ``Lc``."""
    lc = load_params(SYSTEM)["Lc"]
    return [max(float(r), RC_CENTRED) for r in np.linspace(0.0, lc, n)]


def offset_study(
    *,
    offsets: Sequence[float] | None = None,
    controllers: Sequence[str] | None = None,
    direction: str = "beta",
    tol: float = math.radians(0.5),
    params: Mapping | None = None,
    gains: Mapping | None = None,
) -> OffsetStudy:
    """Largest recoverable lean and peak yaw of each controller against the offset ``Rc``.

    Parameters
    ----------
    offsets : sequence of float, optional
        Values of ``Rc`` [m]; :func:`default_offsets` when omitted.
    controllers : sequence of str, optional
        The system's controllers when omitted.
    direction : str
        Lean direction (see :func:`pendgen.sim.roa.directions`); ``beta`` leans across the
        offset, the direction the yaw couples with.
    tol : float
        Bisection tolerance [rad].
    params, gains : mapping, optional
        Overrides on the defaults (``Rc`` in ``params`` is replaced by each offset).

    Returns
    -------
    OffsetStudy
    """
    entry = check_names(SYSTEM, controllers or ())
    controllers = list(controllers or entry.controllers)
    offsets = [float(r) for r in (offsets if offsets is not None else default_offsets())]
    base = {k: v for k, v in dict(params or {}).items() if k != "Rc"}
    lean: dict[str, list[float]] = {c: [] for c in controllers}
    status: dict[str, list[str]] = {c: [] for c in controllers}
    first = None
    for rc in offsets:
        r = region_of_attraction(
            SYSTEM, controllers, direction=direction, tol=tol, params={**base, "Rc": rc},
            gains=gains,
        )  # fmt: skip
        first = first or r
        for c, v in r.controllers.items():
            lean[c].append(v.boundary_deg)
            status[c].append(v.status)
    crit = RecoveryCriterion()
    qs = list(entry.pendulum) if direction == "diagonal" else [direction]
    rcs = np.array(offsets)
    yaw_nom, yaw_lean, fell = {}, {}, {}
    for c in controllers:
        cases = {**{k: np.full(rcs.size, float(v)) for k, v in base.items()}, "Rc": rcs}
        b = simulate_many(SYSTEM, c, cases, scenario="nominal", gains=gains)
        yaw_nom[c] = np.degrees(b.metrics["max_abs"]["phi"]).tolist()
        fell[c] = [bool(f) for f in b.fell]
        start = {q: np.radians(lean[c]) for q in qs}
        b = simulate_many(
            SYSTEM,
            c,
            {**cases, **start},
            scenario=crit.scenario,
            duration=crit.horizon,
            x0={},
            gains=gains,
        )
        yaw_lean[c] = np.degrees(b.metrics["max_abs"]["phi"]).tolist()
    return OffsetStudy(
        system=SYSTEM,
        direction=direction,
        offsets_m=offsets,
        lean_deg=lean,
        status=status,
        yaw_nominal_deg=yaw_nom,
        yaw_at_lean_deg=yaw_lean,
        fell_nominal=fell,
        criterion=first.criterion if first else "",
        tol_deg=math.degrees(tol),
    )


def offset_figure(study: OffsetStudy, path: str | Path) -> Path:
    """Two panels against ``Rc`` [mm]: largest recovered lean, peak yaw from that lean."""
    from pendgen.report.figures import LABELS, plt, save_figure

    mm = 1e3 * np.array(study.offsets_m)
    fig, (a, b) = plt.subplots(1, 2, figsize=(8.4, 3.4))
    for c in study.lean_deg:
        a.plot(mm, study.lean_deg[c], "o-", label=LABELS.get(c, c))
        b.plot(mm, study.yaw_at_lean_deg[c], "o-", label=LABELS.get(c, c))
    a.set_ylabel(f"largest recovered {study.direction} [deg]")
    b.set_ylabel("peak |phi| from that lean [deg]")
    for ax in (a, b):
        ax.set_xlabel("offset Rc [mm]")
        ax.grid(alpha=0.3)
    a.legend(fontsize=8)
    fig.suptitle(f"{study.system}: the off-centre mount", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def offset_md(study: OffsetStudy | Mapping | None, figure: str = "") -> list[str]:
    """The report section "Beyond the paper: the off-centre mount" (markdown lines)."""
    title = "## Beyond the paper: the off-centre mount"
    if not study:
        return [title, "", "Not computed (`--roa-tol 0`).", ""]
    s = study if isinstance(study, Mapping) else study.as_dict()
    from pendgen.report.figures import LABELS

    L = [
        title,
        "",
        f"The gimbal at `Rc` along the robot's body x axis (`{s['system']}`): the sliding "
        "modes keep the paper's decoupled cart-pole design (no `Rc` in it), the LQR is "
        "designed on the off-centre model at each offset. Largest recovered initial lean "
        f"along {s['direction']} (bisection, tolerance {s['tol_deg']:g}°; recovery: "
        f"{s['criterion']}; the offset in both the plant and the controller's nominal "
        "model; the gains of gains.toml, whose PD (105) is the rule's at the default Rc, "
        "the LQR's K re-derived from its Q and R at each offset), and the peak yaw |phi| of "
        "the nominal scenario and of the start at that lean. The first row is "
        f"Rc = {RC_CENTRED:g} m (parameters must be > 0): it is not the centred system's "
        "exactly invariant alpha = 0 start, so its sliding-mode leans are those of a "
        "perturbed start.",
        "",
    ]
    rows = []
    for i, rc in enumerate(s["offsets_m"]):
        for c in s["lean_deg"]:
            rows.append(
                [
                    f"{1e3 * rc:.0f}",
                    LABELS.get(c, c),
                    f"{s['lean_deg'][c][i]:.2f}°",
                    s["status"][c][i],
                    f"{s['yaw_nominal_deg'][c][i]:.2f}°"
                    + (" (fell)" if s["fell_nominal"][c][i] else ""),
                    f"{s['yaw_at_lean_deg'][c][i]:.1f}°",
                ]
            )
    L += [
        md_table(
            [
                "Rc [mm]",
                "controller",
                "largest recovered",
                "status",
                "peak yaw, nominal",
                "peak yaw from that lean",
            ],
            rows,
        ),
    ]
    if figure:
        L += [f"![off-centre mount]({figure})", ""]
    return L
