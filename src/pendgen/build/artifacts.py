"""Every committed file that is derived, and the one command that rebuilds them all.

``make artifacts`` (``python -m pendgen.build.artifacts``) rewrites them; ``--check`` (and
``tests/artifacts_test.py``) fails when any of them is stale:

* ``generated/``: the C, headers, serialized functions and manifest (:mod:`regenerate`);
* ``docs/erratum.md``: ``pendgen verify --format markdown``;
* ``src/pendgen/data/gains.toml``: the documented gain rule (:mod:`pendgen.design.gain_rule`).

The text artifacts are paths of a checkout (``docs/`` does not ship in the wheel).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "TextArtifact",
    "GeneratedDrift",
    "text_artifacts",
    "generated_drift",
    "stale",
    "write_all",
    "main",
]

ROOT = Path(__file__).resolve().parents[3]


def _erratum() -> str:
    from pendgen.paper.verify import render, verify

    return render(verify(), "markdown")


def _gains() -> str:
    from pendgen.design.gain_rule import render_gains_toml

    return render_gains_toml()


@dataclass(frozen=True)
class TextArtifact:
    """A committed text file and the function that renders its current content."""

    name: str
    path: Path
    render: Callable[[], str]

    def is_stale(self) -> bool:
        """Whether the committed file differs from a fresh rendering."""
        return not self.path.is_file() or self.path.read_text(encoding="utf-8") != self.render()

    def write(self) -> Path:
        """Render and write atomically (a temporary file beside it, then a rename)."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(self.render(), encoding="utf-8")
        tmp.replace(self.path)
        return self.path


def text_artifacts() -> list[TextArtifact]:
    """The committed text artifacts besides ``generated/``."""
    from pendgen.core.gains import default_gains_path

    return [
        TextArtifact("docs/erratum.md", ROOT / "docs" / "erratum.md", _erratum),
        TextArtifact("gains.toml", default_gains_path(), _gains),
    ]


@dataclass(frozen=True)
class GeneratedDrift:
    """How a fresh regeneration differs from the committed ``generated/``.

    Attributes
    ----------
    functions : list of str
        Functions added, removed, or derived from other sources than recorded.
    files : list of str
        Files whose bytes differ (empty when the byte comparison was skipped).
    skipped : str or None
        Why the byte comparison was skipped: other CasADi / SymPy versions print the same
        functions differently, while the source hashes still prove the sources unchanged.
    """

    functions: list[str]
    files: list[str]
    skipped: str | None

    @property
    def stale(self) -> bool:
        """Whether ``generated/`` needs ``make regenerate``."""
        return bool(self.functions or self.files)


def generated_drift(fresh: Path, committed: Path) -> GeneratedDrift:
    """Compare a fresh regeneration ``fresh`` with the committed folder ``committed``."""
    import casadi as ca
    import sympy as sp

    from pendgen.build import regenerate

    old = json.loads((committed / "manifest.json").read_text())
    new = json.loads((fresh / "manifest.json").read_text())
    names = sorted(set(old["functions"]) ^ set(new["functions"]))
    names += [
        n
        for n in sorted(set(old["functions"]) & set(new["functions"]))
        if old["functions"][n]["derivation"] != new["functions"][n]["derivation"]
    ]
    made = (old["casadi_version"], old["sympy_version"])
    if made != (ca.__version__, sp.__version__):
        why = (
            f"generated/ was made with CasADi {made[0]} / SymPy {made[1]}, this is "
            f"{ca.__version__} / {sp.__version__}: byte comparison skipped (install with "
            "-c constraints/regenerate.txt to compare bytes)"
        )
        return GeneratedDrift(names, [], why)
    return GeneratedDrift(names, regenerate.compare(fresh, committed), None)


def _generated_stale() -> list[str]:
    from pendgen.build import regenerate

    target = regenerate.default_target()
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Path(tmp) / "generated"
        regenerate.regenerate(fresh)
        drift = generated_drift(fresh, target)
    if drift.skipped:
        sys.stderr.write(f"note: {drift.skipped}\n")
    return [f"generated/{n}" for n in drift.functions + drift.files]


def stale() -> list[str]:
    """Names of the artifacts (or files of ``generated/``) that differ from a rebuild."""
    out = [a.name for a in text_artifacts() if a.is_stale()]
    return out + _generated_stale()


def write_all() -> list[str]:
    """Rebuild every artifact; return what was written."""
    from pendgen.build import regenerate

    written = [str(a.write()) for a in text_artifacts()]
    manifest = regenerate.regenerate(regenerate.default_target())
    return written + [f"generated/ ({len(manifest['functions'])} functions)"]


def main(argv: list[str] | None = None) -> int:
    """``python -m pendgen.build.artifacts [--check]``."""
    parser = argparse.ArgumentParser(prog="python -m pendgen.build.artifacts")
    parser.add_argument("--check", action="store_true", help="exit 1 when any is stale")
    args = parser.parse_args(argv)
    if args.check:
        bad = stale()
        if bad:
            sys.stderr.write(f"stale: {', '.join(bad)}; run `make artifacts`\n")
            return 1
        print("every artifact is up to date")
        return 0
    for w in write_all():
        print(f"wrote {w}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
