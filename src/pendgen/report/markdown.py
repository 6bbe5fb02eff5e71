"""The Markdown of the reproduction report (``index.md``), from tables, claims and runs.

Pure formatting: every number comes in through the context built by
:func:`pendgen.report.reproduce.reproduce`; nothing is computed here except unit conversions and
the choice of words for a result (e.g. whether two runs were identical).
"""

from __future__ import annotations

import math
import platform
import re
import subprocess
import time
from collections.abc import Mapping
from pathlib import Path

from pendgen.core.files import ANGLES, fmt_range, fmt_value, md_table
from pendgen.core.gains import default_gains_path
from pendgen.core.params import Parameters, default_path
from pendgen.report.claims import width
from pendgen.report.figures import LABELS
from pendgen.report.offset import offset_md
from pendgen.runtime.layout import layout

__all__ = ["PRINTED", "index_md", "git_commit"]

PRINTED = "stsmc-printed"


def _deg(v: float) -> str:
    return f"{math.degrees(v):.2f}°"


def _fell(row: dict) -> str:
    return f"fell at {row['t_fell']:.2f} s" if row["fell"] else ""


def _cell_maxdev(q: str, row: dict, paper: Mapping | None) -> str:
    ours = fmt_value(q, row["max_deviation"][q])
    if paper is None:
        return ours
    pv = paper[q]
    ref = f"{pv:+.1f}°" if q in ANGLES else f"{pv:.3f} m"
    return f"{ours} ({ref})"


def _cell_range(q: str, row: dict, paper: Mapping | None) -> str:
    v = row["steady_state_range"].get(q)
    ours = "-" if v is None else fmt_range(q, v[0], v[1])
    if paper is None or q not in paper:
        return ours
    pv = paper[q]
    ref = f"{pv[0]:+g}° to {pv[1]:+g}°" if isinstance(pv, list) else f"{pv:.3f} m"
    return f"{ours} ({ref})"


def _maxdev_table(t: dict) -> str:
    sigs = t["signals"]
    rows = []
    for c, r in t["rows"].items():
        rows.append(
            [LABELS[c]]
            + [_cell_maxdev(q, r, t["paper"] and t["paper"][c]) for q in sigs]
            + [_fell(r) or "balanced"]
        )
    return md_table(
        ["controller"] + [f"max dev {q} — ours (paper)" for q in sigs] + ["outcome"], rows
    )


def _range_table(t: dict, paper: bool = True, with_pos: bool = True) -> str:
    lay = layout(t["system"])
    angs = lay.pendulum + ["phi"]
    rows = []
    for c, r in t["rows"].items():
        p = t["paper"][c] if (paper and t["paper"]) else None
        cells = [_cell_range(q, r, p) for q in angs]
        cells += [f"{_deg(width(r, q))}" if width(r, q) is not None else "-" for q in angs]
        if with_pos:
            cells += [
                _cell_maxdev(q, r, p) if p else fmt_value(q, r["max_deviation"][q])
                for q in ("x", "y")
            ]
        rows.append([LABELS[c]] + cells + [_fell(r) or "balanced"])
    head = ["controller"] + [
        f"ss range {q}" + (" — sim (paper exp.)" if paper else "") for q in angs
    ]
    head += [f"width {q}" for q in angs]
    if with_pos:
        head += [f"max dev {q}" + (" — sim (paper exp.)" if paper else "") for q in ("x", "y")]
    return md_table(head + ["outcome"], rows)


def _large_angle_table(t: dict) -> str:
    lay = layout(t["system"])
    rows = []
    for c, r in t["rows"].items():
        ss = r["steady_state_range"]
        rows.append(
            [LABELS[c], "yes" if r["recovered"] else "no", _fell(r) or "no"]
            + ["-" if r["saturated_fraction"] is None else f"{100 * r['saturated_fraction']:.0f}%"]
            + [fmt_value(q, r["max_deviation"][q]) for q in lay.tracked]
            + ["-" if ss[q] is None else fmt_range(q, *ss[q]) for q in lay.pendulum]
        )
    return md_table(
        ["controller", "recovers", "fell", "samples at ±V_max"]
        + [f"max dev {q}" for q in lay.tracked]
        + [f"ss range {q}" for q in lay.pendulum],
        rows,
    )


def _printed_table(p: Mapping) -> str:
    rows = []
    for e in p.values():
        lay = layout(e["system"])
        case = f"{e['system']} {e['scenario']} ({e['sensors']})"
        for c in ("stsmc", PRINTED):
            r = e[c]
            rows.append(
                [case if c == "stsmc" else "", LABELS[c], _fell(r) or "balanced"]
                + [fmt_value(q, r["max_deviation"][q]) for q in lay.tracked]
            )
        rows.append(
            ["", "max \\|printed − derived\\| over the run", ""]
            + [
                (
                    _deg(e["max_abs_difference"][q])
                    if q in ANGLES
                    else f"{e['max_abs_difference'][q]:.4f} m"
                )
                for q in lay.tracked
            ]
        )
    return md_table(
        [
            "case",
            "controller",
            "outcome",
            "max dev 1",
            "max dev 2",
            "max dev 3",
            "max dev 4",
            "max dev 5",
        ],
        _pad(rows, 8),
    )


def _printed_summary(p: Mapping) -> str:
    """One sentence per system: are the printed and derived runs the same, and how far apart?"""
    out = []
    for system in ("rotary", "spherical"):
        cases = [e for e in p.values() if e["system"] == system and e["sensors"] == "ideal"]
        if not cases:
            continue
        pend = layout(system).pendulum
        worst = max(e["max_abs_difference"][q] for e in cases for q in pend)
        if worst < 1e-9:  # rad: floating-point rounding of a rearranged expression
            out.append(
                f"{system}: the printed law's runs equal the derived law's to rounding "
                f"(largest difference {math.degrees(worst):.2g}° in a pendulum angle, ideal "
                "sensors): the printed equations it is built from agree with the derivation."
            )
        else:
            out.append(
                f"{system}: the printed law's runs differ from the derived law's by up to "
                f"{math.degrees(worst):.3g}° in the pendulum angle (ideal sensors)."
            )
    return " ".join(out)


def _pad(rows: list[list], n: int) -> list[list]:
    return [r + [""] * (n - len(r)) for r in rows]


def _num(q: str, v: float | None) -> str:
    if v is None:
        return "-"
    return _deg(v) if q in ANGLES else f"{v:.4f} m"


def _claim_numbers(c: dict) -> str:
    """A short evidence line with the key numbers of a claim."""
    ev = c["evidence"]
    bits = []

    def walk(e, prefix=""):
        if not isinstance(e, Mapping):
            return
        if "values" in e or "width" in e:
            vals = e.get("values", e.get("width"))
            q = prefix.split(".")[-1]
            kind = "|max dev|" if "values" in e else "width"
            txt = ", ".join(f"{k} {_num(q, v)}" for k, v in vals.items())
            bits.append(f"{q} {kind}: {txt} [{'✓' if e['holds'] else '✗'}]")
            return
        if "fell" in e and "t_fell" in e:
            return
        for k, v in e.items():
            walk(v, f"{prefix}.{k}" if prefix else k)

    walk(ev)
    fells = []

    def falls(e):
        if isinstance(e, Mapping):
            if "fell" in e and "t_fell" in e:
                return True
            return any(falls(v) for v in e.values())
        return False

    def collect(e, name=""):
        if isinstance(e, Mapping):
            if "fell" in e and "t_fell" in e:
                s = f"{name}: " + (f"fell at {e['t_fell']:.2f} s" if e["fell"] else "up")
                if "recovered" in e:
                    s += ", recovered" if e["recovered"] else ", not recovered"
                fells.append(s)
                return
            for k, v in e.items():
                collect(v, k)

    if falls(ev):
        collect(ev)
    return "; ".join(fells + bits)


def _provenance_md(P: Parameters) -> str:
    rows = []
    for k in list(P.provenance) + [k for k in P.values if k not in P.provenance]:
        if k not in P.values:
            continue
        unit, src = P.provenance.get(k, ("", "derived (pendgen.core.params)"))
        # a --params file is an overlay: say which file each merged value came from
        file = P.origin.get(k, "")
        file = "default" if file == str(default_path()) else file
        rows.append([f"`{k}`", f"{P.values[k]:.6g}", unit, src, file])
    return md_table(["parameter", "value", "unit", "source", "file"], rows)


def _gain_provenance(system: str) -> dict:
    """``{(table, key): (unit, how)}`` from the comments of the default gain file."""

    pat = re.compile(r"^\s*(\w+)\s*=\s*[^#]*#\s*(?P<unit>[^|]*)\|\s*(?P<how>.*)$")
    sec = None
    out = {}
    for line in default_gains_path().read_text().splitlines():
        m = re.match(r"^\s*\[(\w+)\.(\w+)\]", line)
        if m:
            sec = (m.group(1), m.group(2))
            continue
        m = pat.match(line)
        if m and sec and sec[0] == system:
            out[(sec[1], m.group(1))] = (m.group("unit").strip(), m.group("how").strip())
    return out


def _gains_md(system: str, G: Mapping, overridden: bool) -> str:
    prov = _gain_provenance(system)
    rows = []
    for table, tab in G.items():
        for k, v in tab.items():
            unit, how = prov.get((table, k), ("", ""))
            val = ", ".join(f"{x:.6g}" for x in v) if isinstance(v, list) else f"{v:.6g}"
            rows.append(
                [
                    f"`{table}.{k}`",
                    val,
                    unit,
                    how + (" (this run may override it)" if overridden else ""),
                ]
            )
    return md_table(["gain", "value", "unit", "rule"], rows)


def git_commit() -> str:
    try:
        here = Path(__file__).resolve().parents[2]
        r = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--", "src", "generated"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return (
            r.stdout.strip() + (" (with local changes)" if dirty else "")
            if r.returncode == 0
            else "unknown"
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _holds(h) -> str:
    return "**holds**" if h is True else "**does not hold**" if h is False else "not evaluated"


def index_md(ctx: dict) -> str:
    T, claims, figs, st = ctx["tables"], ctx["claims"], ctx["figures"], ctx["settings"]
    L = [
        "# pendgen: reproduction of Section 5",
        "",
        "Paper: *Balance Control of a Configurable Inverted Pendulum on an Omni-Directional "
        "Wheeled Mobile Robot*. Every number below comes from the closed-loop runs of this "
        "invocation (`pendgen reproduce`): the full plant (robot translating and turning, "
        "pendulum, motors with back-EMF, voltage saturation at ±V_max), the controllers "
        "derived by pendgen, compiled loops at the paper's 1 kHz. Only the values in "
        "parentheses marked *paper* are transcribed from the paper.",
        "",
        f"- generated {time.strftime('%Y-%m-%d %H:%M:%S')} by pendgen commit "
        f"{ctx['commit']}, Python {platform.python_version()}, {platform.machine()}",
        f"- wall time {ctx['wall_time']:.1f} s ("
        + ", ".join(f"{k} {v:.1f} s" for k, v in ctx["phases"].items())
        + ")",
        f"- Section 5 runs: {ctx['n_runs']} closed loops of "
        f"{st['duration'] or 10.0:g} s; settings: `{st}`",
        "- machine-readable: [claims.json](claims.json), [tables.json](tables.json), "
        "[roa.json](roa.json), [monte_carlo.json](monte_carlo.json); inputs in "
        "[inputs/](inputs/)",
        "",
        "**Definitions.** *Maximum deviation*: the signed value at the largest |.| over the run. "
        "*Steady-state range*: [min, max] over t ≥ 5 s to the end; its *width* is the "
        "oscillation the claims compare. *Balances*: never beyond the 75° fall limit. "
        "*Recovers*: balances and every pendulum angle within ±1° over the steady-state "
        "window. Comparisons are strict, on unrounded values (|.| for maximum deviations). "
        "The paper gives no parameters, gains or initial states: ours are documented in "
        "`params.toml`, `gains.toml` (written by a stated rule, never tuned per claim) and "
        "`scenarios.toml` (nominal start: 2° lean), reproduced below.",
        "",
        "## The claims",
        "",
    ]
    n_hold = sum(1 for c in claims if c["holds"] is True)
    L.append(
        f"{n_hold} of {len(claims)} claims hold under our parameters and gains. A claim "
        "that does not hold is a finding about this model and these gains, not an error."
    )
    L.append("")
    for c in claims:
        L.append(f"{c['id']}. {c['claim']}: {_holds(c['holds'])}.  ")
        L.append(f"   Evidence: {_claim_numbers(c)}")
    L += [""]

    def fig(num):
        if num in figs:
            name, cap = figs[num]
            return [
                f"![Figure {num} analogue]({name})",
                "",
                f"*Figure {num} analogue — {cap}.*",
                "",
            ]
        return []

    def section(
        system: str, heading: str, table: int, figs_nominal, dist_note: str, figs_dist, fig_large
    ) -> list[str]:
        """One paper section (5.1 or 5.2): nominal table, disturbance, large angle."""
        key, dist, large = f"table{table}", f"disturbance_{system}", f"large_angle_{system}"
        out = [heading, ""]
        if key in T:
            out += [
                f"### {T[key]['title']}",
                "",
                f"Ours, with the paper's Table {table} in parentheses (paper: simulation).",
                "",
                _maxdev_table(T[key]),
            ]
        for n in figs_nominal:
            out += fig(n)
        if dist in T:
            out += [f"### {T[dist]['title']}", ""] + ([dist_note, ""] if dist_note else [])
            out += [_range_table(T[dist], paper=False, with_pos=False)]
        for n in figs_dist:
            out += fig(n)
        if large in T:
            out += [f"### {T[large]['title']}", "", _large_angle_table(T[large])]
        return out + fig(fig_large)

    L += section(
        "rotary",
        "## Rotary inverted pendulum (paper 5.1)",
        1,
        ("6", "7", "8"),
        "The paper has no table for this case (only Figure 9).",
        ("9",),
        "10",
    )
    L += section(
        "spherical",
        "## Spherical inverted pendulum (paper 5.2)",
        2,
        ("11", "12", "13"),
        "",
        ("14", "15"),
        "16",
    )
    L += [
        "## Tables 3 and 4 analogues: simulation with sensor effects (paper 5.3, 5.4)",
        "",
        "**These are simulations, not experiments.** The paper's Tables 3 and 4 are "
        "measured on the real robot; ours are the nominal runs with the `encoders` sensor "
        "model (pendulum encoders 2000 counts/rev, motor encoders 500 counts/rev, "
        "velocities by differences through a 30 Hz low-pass, dead reckoning of the robot "
        "pose), everything else as in Tables 1 and 2. The paper's experimental values are "
        "in parentheses for orientation only. Figures plot the true states.",
        "",
    ]
    for key, nums in (("table3", ("17", "18", "19")), ("table4", ("20", "21", "22"))):
        if key in T:
            L += [f"### {T[key]['title']}", "", _range_table(T[key])]
        for n in nums:
            L += fig(n)
    if "printed" in T:
        L += [
            "## The printed super-twisting law in the loop",
            "",
            "`stsmc-printed` is the super-twisting controller built from the paper's "
            "equations as printed ((41) with its printed H (30) for the rotary system, (104) "
            "and (95) for the spherical one); `stsmc` uses the derived, correct counterparts. "
            "Same gains, same plant. (Max-dev columns: the tracked signals "
            + ", ".join(f"{s}: {', '.join(layout(s).tracked)}" for s in ("rotary", "spherical"))
            + ".)",
            "",
            _printed_table(T["printed"]),
            _printed_summary(T["printed"]),
            "",
        ]
        for s in ("rotary", "spherical"):
            L += fig(f"printed-{s}")
    L += _roa_md(ctx.get("roa"), st)
    off = (ctx.get("roa") or {}).get("offset")
    L += offset_md(off, off["figure"] if off else "")
    L += _mc_md(ctx.get("mc"))
    L += ["## Parameters, gains and scenarios used", ""]
    for s in ("rotary", "spherical"):
        P, G = ctx["params"][s], ctx["gains"][s]
        L += [
            f"### {s}: physical parameters (from `{P.source}`)",
            "",
            _provenance_md(P),
            f"### {s}: gains",
            "",
            _gains_md(s, G, ctx["gains_overridden"]),
            "",
        ]
    L += [
        "Files: [inputs/params.toml](inputs/params.toml), "
        "[inputs/gains.toml](inputs/gains.toml), [inputs/scenarios.toml]"
        "(inputs/scenarios.toml) (the files this run read: the packaged ones unless "
        "`--params` / `--gains` named others); [inputs/effective.json]"
        "(inputs/effective.json) holds the values actually used (with any overrides).",
        "",
    ]
    L += _erratum_md(ctx.get("erratum"))
    return "\n".join(L) + "\n"


def _roa_md(roa: dict | None, st: Mapping) -> list[str]:
    if not roa:
        return ["## Region of attraction", "", "Not computed (`--roa-tol 0`).", ""]
    first = next(iter(roa["bisection"].values()))
    L = [
        "## Region of attraction (beyond the paper)",
        "",
        "The paper shows one start each (40° rotary, 30° spherical). Here the largest "
        "initial deviation each controller recovers from is measured by bisection over "
        f"batched compiled runs (64 candidates per call, tolerance {first['tol_deg']:g}°). "
        f"Recovery: {first['criterion']}. Search range 0 to the fall limit "
        f"({first['search_deg'][1]:.1f}°). The spherical system is probed along beta "
        "(alpha = 0) and along the diagonal alpha = beta (the paper's Figure 16 start).",
        "",
    ]
    rows = []
    for r in roa["bisection"].values():
        for c, v in r["controllers"].items():
            rows.append(
                [
                    r["system"],
                    r["direction"],
                    LABELS.get(c, c),
                    f"{v['boundary_deg']:.2f}°",
                    f"[{v['bracket_deg'][0]:.2f}°, {v['bracket_deg'][1]:.2f}°]",
                    v["status"],
                    str(v["runs"]),
                ]
            )
    L += [
        md_table(
            ["system", "direction", "controller", "largest recovered", "bracket", "status", "runs"],
            rows,
        )
    ]
    for key, b in roa.get("basin", {}).items():
        L += [
            f"![basin {key}]({b['figure']})",
            "",
            f"*Basin of attraction, {key}: initial angle × initial rate "
            f"({len(b['angles_deg'])} × {len(b['rates'])} grid, same criterion; blue "
            "recovers, dashed lines ± the bisection boundary at zero rate). Fraction of the "
            "grid recovering: "
            + ", ".join(f"{LABELS.get(c, c)} {100 * f:.0f}%" for c, f in b["fraction"].items())
            + ".*",
            "",
        ]
    return L


def _mc_md(mc: dict | None) -> list[str]:
    if not mc:
        return ["## Robustness: Monte Carlo", "", "Not computed (`--mc-runs 0`).", ""]
    any_ = next(iter(mc.values()))
    L = [
        "## Robustness: Monte Carlo over plant parameters (beyond the paper)",
        "",
        f"{any_['n']} plants per system, the same seeded sample (seed {any_['seed']}) for "
        f"every controller: {', '.join(any_['perturbed'])} drawn independently and "
        f"uniformly within ±{100 * any_['spread']:.0f}% of nominal (g, n, V_max nominal); "
        "the controllers keep the nominal model. The pendulum inertias are drawn as a physical "
        "body: the second moments of its mass distribution scaled within the same spread "
        "and the inertias rebuilt from them (so the triangle inequality always holds; for "
        "the slender bar the two transverse inertias move together). Each run starts "
        f"from the nominal scenario's lean and lasts {any_['duration']:g} s (ideal sensors, "
        "no disturbance); *balances* = never beyond the fall limit. Max |deviation| over "
        "the balancing runs.",
        "",
    ]
    rows = []
    for s, m in mc.items():
        for c, v in m["summary"].items():
            lay = layout(s)
            cells = []
            for q in lay.pendulum + ["x", "y"]:
                d = v["max_abs"][q]
                if d["median"] is None:
                    cells.append("-")
                elif q in ANGLES:
                    cells.append(f"{_deg(d['median'])} / {_deg(d['p95'])}")
                else:
                    cells.append(f"{d['median']:.4f} / {d['p95']:.4f} m")
            rows.append(
                [
                    s,
                    LABELS.get(c, c),
                    f"{v['balanced']}/{v['n']}",
                    f"{100 * v['fraction']:.1f}% [{100 * v['ci95'][0]:.1f}, "
                    f"{100 * v['ci95'][1]:.1f}]",
                ]
                + [
                    ", ".join(
                        f"{q}: {x}" for q, x in zip(lay.pendulum + ["x", "y"], cells, strict=True)
                    )
                ]
            )
    L += [
        md_table(
            [
                "system",
                "controller",
                "balanced",
                "fraction [95% CI]",
                "max |dev| median / 95th percentile",
            ],
            rows,
        )
    ]
    for s, m in mc.items():
        L += [
            f"![Monte Carlo {s}]({m['figure']})",
            "",
            f"*Monte Carlo, {s}: maximum |deviation| per controller over the balancing "
            "runs (box: quartiles, whiskers 5–95 %).*",
            "",
        ]
    return L


def _erratum_md(e: dict | None) -> list[str]:
    L = ["## Erratum summary (`pendgen verify`)", ""]
    if e is None:
        return L + ["Not run (`--no-erratum`); `pendgen verify --format markdown` prints it.", ""]
    if "error" in e:
        return L + [f"`pendgen verify` failed: {e['error']}", ""]
    s = e["summary"]
    L += [
        f"{s['match']} transcribed equations match the derivation, **{s['mismatch']}** do "
        f"not, {s['not-comparable']} could not be compared. The full erratum (conventions, "
        "corrections, claims): [erratum.md](erratum.md). The mismatches:",
        "",
    ]
    L += [
        md_table(
            ["eq.", "section", "what", "note"],
            [[f"({m['id']})", m["section"], m["title"], m["note"]] for m in e["mismatches"]],
        )
    ]
    return L
