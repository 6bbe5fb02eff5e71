"""The report section "What decides each claim", as content generated from the numbers.

:func:`decides_section` reads a claims study (``study.json`` of ``pendgen study claims``) and
the claims decided under the documented defaults, and returns a :class:`Section`: per claim
one paragraph of plain sentences and one table row. Renderers call :meth:`Section.to_markdown`
(an HTML renderer can use the same fields).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

__all__ = ["Section", "decides_section"]


@dataclass(frozen=True)
class Section:
    """A report section: a title, paragraphs (plain sentences) and one table."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    header: list[str] = field(default_factory=list)
    rows: list[list[str]] = field(default_factory=list)

    def to_markdown(self) -> str:
        """The section as Markdown: heading, paragraphs, then the table."""
        out = [f"## {self.title}", ""]
        if self.rows:
            out += ["| " + " | ".join(self.header) + " |",
                    "|" + "---|" * len(self.header)]  # fmt: skip
            out += ["| " + " | ".join(r) + " |" for r in self.rows]
            out.append("")
        for p in self.paragraphs:
            out += [p, ""]
        return "\n".join(out)


def _v(x) -> str:
    return {True: "holds", False: "does not hold", None: "not computed"}.get(x, str(x))


def decides_section(study: Mapping, defaults: Sequence[Mapping]) -> Section:
    """The section from ``study`` (``study.json``) and ``defaults``.

    ``defaults``: the claims of :func:`pendgen.report.claims.evaluate_claims` under the documented
    values.

    Not yet included: the verdicts under the fitted parameters and under matched tuning
    (``pendgen study fit`` and ``--tuning matched`` are not implemented).
    """
    by_id = {str(c["id"]): c for c in defaults}
    rows, paras = [], []
    n = study["samples"]
    for cid, c in study["claims"].items():
        d = by_id.get(cid, {}).get("holds")
        dec = c["deciding_factors"][:3]
        hf = 100 * c["hold_fraction"]
        feas = c.get("feasibility")
        fs = ""
        if feas:
            fs = (f"{feas['required']:.3g} needed / {feas['available']:.3g} available "
                  f"{feas['unit']}"
                  f" (feasible in {100 * feas['feasible_fraction']:.0f} % of samples)")  # fmt: skip
        rows.append([cid, _v(d), f"{hf:.0f} %", ", ".join(dec) or "-", fs or "-"])
        s = (f"Claim {cid} {_v(d)} under the documented values and holds in {hf:.0f} % of the "
             f"{n} sampled plausible values (ties: {100 * c.get('tie_fraction', 0):.0f} %); its "
             f"margin ranges from {c['margin']['min']:+.3g} to {c['margin']['max']:+.3g} "
             f"(median {c['margin']['median']:+.3g}).")  # fmt: skip
        if dec:
            s += f" It is decided mostly by {', '.join(dec)}."
        if feas:
            s += (f" Holding the rod at the start needs {feas['required']:.3g} {feas['unit']} "
                  f"against {feas['available']:.3g} {feas['unit']} the motors give at V_max: "
                  + ("feasible." if feas["feasible"] else
                     "no controller can hold it, whatever its law."))  # fmt: skip
        if "overshoot" in c:
            s += (f" Measured as overshoot beyond the start it holds in "
                  f"{100 * c['overshoot']['hold_fraction']:.0f} % of the samples.")  # fmt: skip
        paras.append(s)
    return Section(
        title="What decides each claim",
        paragraphs=[
            f"From a {study['method']} study of {n} samples ({study['index']}); "
            "the fitted-parameter and matched-tuning verdicts are not computed yet."
        ]
        + paras,  # fmt: skip
        header=[
            "claim",
            "documented values",
            "hold fraction",
            "deciding factors",
            "feasibility",
        ],  # fmt: skip
        rows=rows,
    )
