"""Regenerate docs/erratum.md from ``pendgen verify --format markdown``."""

from __future__ import annotations

from pathlib import Path

from pendgen.paper.verify import render, verify


def main() -> None:
    out = Path(__file__).resolve().parents[1] / "docs" / "erratum.md"
    out.write_text(render(verify(), "markdown"), encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
