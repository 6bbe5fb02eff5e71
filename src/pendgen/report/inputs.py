"""The report's inputs and erratum.

Parameters and gains with their provenance, the files read, and the summary of ``pendgen verify``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

from pendgen.core.files import atomic_write, write_json
from pendgen.core.gains import default_gains_path
from pendgen.core.params import Parameters, default_path
from pendgen.core.registry import PAPER_SYSTEMS
from pendgen.core.scenarios import default_scenarios_path
from pendgen.report.content import Paragraph, Section, Table
from pendgen.report.context import ReportContext

__all__ = ["write_inputs", "inputs_sections", "erratum_sections"]


def write_inputs(
    out: Path,
    *,
    params: Mapping[str, Parameters],
    gains: Mapping[str, Mapping],
    sources: Mapping | None = None,
) -> list[Path]:
    """Copy the files read into ``out/inputs/`` and write the values used (``effective.json``).

    ``sources`` maps ``params.toml`` / ``gains.toml`` to what the caller gave; a path there is
    the file copied, anything else (None, overrides) copies the packaged file.
    """
    inputs = out / "inputs"
    inputs.mkdir(exist_ok=True)
    given = {k: v for k, v in (sources or {}).items() if isinstance(v, str | Path)}
    files = []
    for src, name in (
        (given.get("params.toml", default_path()), "params.toml"),
        (given.get("gains.toml", default_gains_path()), "gains.toml"),
        (default_scenarios_path(), "scenarios.toml"),
    ):
        files.append(atomic_write(inputs / name, Path(src).read_bytes()))
    effective = {
        s: {"params": params[s].values, "params_source": params[s].source, "gains": gains[s]}
        for s in params
    }
    files.append(write_json(inputs / "effective.json", effective))
    return files


def _provenance_table(P: Parameters) -> Table:
    rows = []
    for k in list(P.provenance) + [k for k in P.values if k not in P.provenance]:
        if k not in P.values:
            continue
        unit, src = P.provenance.get(k, ("", "derived (pendgen.core.params)"))
        # a --params file is an overlay: say which file each merged value came from
        file = P.origin.get(k, "")
        file = "default" if file == str(default_path()) else file
        rows.append((f"`{k}`", f"{P.values[k]:.6g}", unit, src, file))
    return Table(
        ("parameter", "value", "unit", "source", "file"), tuple(rows), caption="Parameters"
    )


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


def _gains_table(system: str, G: Mapping, overridden: bool) -> Table:
    prov = _gain_provenance(system)
    note = " (this run may override it)" if overridden else ""
    rows = []
    for table, tab in G.items():
        for k, v in tab.items():
            unit, how = prov.get((table, k), ("", ""))
            val = ", ".join(f"{x:.6g}" for x in v) if isinstance(v, list) else f"{v:.6g}"
            rows.append((f"`{table}.{k}`", val, unit, how + note))
    return Table(("gain", "value", "unit", "rule"), tuple(rows), caption="Gains")


def inputs_sections(ctx: ReportContext) -> list[Section]:
    """Parameters and gains with their provenance, and the input files."""
    out = [Section("Parameters, gains and scenarios used")]
    for s in PAPER_SYSTEMS:
        P, G = ctx.params[s], ctx.gains[s]
        out.append(
            Section(f"{s}: physical parameters (from `{P.source}`)", level=3).add(
                _provenance_table(P)
            )
        )
        out.append(Section(f"{s}: gains", level=3).add(_gains_table(s, G, ctx.gains_overridden)))
    out[-1].add(
        Paragraph(
            "Files: [inputs/params.toml](inputs/params.toml), "
            "[inputs/gains.toml](inputs/gains.toml), [inputs/scenarios.toml]"
            "(inputs/scenarios.toml) (the files this run read: the packaged ones unless "
            "`--params` / `--gains` named others); [inputs/effective.json]"
            "(inputs/effective.json) holds the values actually used (with any overrides)."
        )
    )
    return out


def erratum_sections(ctx: ReportContext) -> list[Section]:
    """The ``pendgen verify`` summary: counts and the mismatching equations."""
    sec = Section("Erratum summary (`pendgen verify`)")
    e = ctx.erratum
    if e is None:
        return [
            sec.add(
                Paragraph("Not run (`--no-erratum`); `pendgen verify --format markdown` prints it.")
            )
        ]
    if "error" in e:
        return [sec.add(Paragraph(f"`pendgen verify` failed: {e['error']}"))]
    s = e["summary"]
    sec.add(
        Paragraph(
            f"{s['match']} transcribed equations match the derivation, **{s['mismatch']}** do "
            f"not, {s['not-comparable']} could not be compared. The full erratum (conventions, "
            "corrections, claims): [erratum.md](erratum.md). The mismatches:"
        ),
        Table(
            ("eq.", "section", "what", "note"),
            tuple((f"({m['id']})", m["section"], m["title"], m["note"]) for m in e["mismatches"]),
            caption="Printed equations that do not match the derivation",
        ),
    )
    return [sec]
