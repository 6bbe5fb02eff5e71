"""``pendgen reproduce``: every scenario of the paper's Section 5 into one report folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from pendgen.report.reproduce import Settings, reproduce
from pendgen.sim.study import SCHEDULER_ENV, check_scheduler

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pendgen reproduce``."""
    p.add_argument("--out", default="report", help="output folder (default: report/)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="small sizes for a smoke test (6 s runs, 64 Monte Carlo runs of 2 s, "
        "ROA tolerance 2 deg, 8 x 8 basin, no erratum); later options win",
    )
    p.add_argument("--duration", type=float, help="seconds per Section 5 run (default 10)")
    p.add_argument(
        "--mc-runs", type=int, help="Monte Carlo runs per controller (default 1000; 0 skips)"
    )
    p.add_argument("--mc-duration", type=float, help="Monte Carlo horizon [s] (default 5)")
    p.add_argument("--mc-spread", type=float, help="relative parameter spread (default 0.2)")
    p.add_argument("--seed", type=int, help="Monte Carlo seed (default 2024)")
    p.add_argument(
        "--roa-tol", type=float, help="ROA bisection tolerance [deg] (default 0.1; 0 skips the ROA)"
    )
    p.add_argument(
        "--basin",
        nargs=2,
        type=int,
        metavar=("N_ANGLE", "N_RATE"),
        help="basin grid (default 61 41: zero angle and rate on the grid; 0 0 skips)",
    )
    p.add_argument("--no-erratum", action="store_true", help="skip pendgen verify (~20 s)")
    p.add_argument(
        "--scheduler",
        help="where the Monte Carlo and basin studies run: sync, local or tcp://HOST:PORT "
        f"(default ${SCHEDULER_ENV}, else by study size)",
    )
    p.add_argument(
        "--params", help="parameter file (TOML, [rotary] and [spherical]); default: packaged"
    )
    p.add_argument(
        "--gains", help="gain file (TOML, [rotary.*] and [spherical.*]); default: packaged"
    )


def _settings_from(args: argparse.Namespace) -> Settings:
    base = Settings.quick() if args.quick else Settings()
    kw = base.as_dict()
    for name, attr in (
        ("duration", "duration"),
        ("mc_runs", "mc_runs"),
        ("mc_duration", "mc_duration"),
        ("mc_spread", "mc_spread"),
        ("seed", "seed"),
        ("roa_tol", "roa_tol"),
        ("basin", "basin"),
    ):
        v = getattr(args, name, None)
        if v is not None:
            kw[attr] = tuple(v) if name == "basin" else v
    if args.no_erratum:
        kw["erratum"] = False
    return Settings(**kw)


def run(args: argparse.Namespace) -> int:
    """``pendgen reproduce``: write the report; exit 0 (2 for bad input)."""
    st = _settings_from(args)
    check_scheduler(args.scheduler)
    res = reproduce(args.out, st, gains=args.gains, params=args.params, scheduler=args.scheduler)
    for c in res["claims"]:
        mark = {True: "holds", False: "does not hold", None: "not evaluated"}[c["holds"]]
        print(f"claim {c['id']}: {mark} -- {c['claim']}")
    print(f"report: {Path(args.out) / 'index.md'} ({res['wall_time']:.1f} s)")
    return 0
