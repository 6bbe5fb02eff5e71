"""``pendgen study claims|fit|witness``: what decides each Section 5 claim, and can it hold."""

from __future__ import annotations

import argparse
import sys

from pendgen.core.errors import InputError
from pendgen.sim.study import SCHEDULER_ENV, check_scheduler

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pendgen study``."""
    sub = p.add_subparsers(dest="study", required=True, metavar="{claims,fit,witness}")
    c = sub.add_parser("claims", help="which unreported values decide each claim")
    c.add_argument("--method", default="morris", help="morris (default) or sobol")
    c.add_argument(
        "--samples",
        type=int,
        default=10,
        help="Morris trajectories (default 10: 10 x (k + 1) samples) or Sobol base samples "
        "(a power of two)",
    )
    c.add_argument("--duration", type=float, default=None, help="seconds per run (default 10)")
    c.add_argument(
        "--target-width",
        type=float,
        default=None,
        help="sobol: double --samples until each claim's top factor has a 95 %% interval "
        "narrower than this (e.g. 0.1)",
    )
    c.add_argument(
        "--max-samples", type=int, default=1024, help="sobol: largest base sample (default 1024)"
    )
    c.add_argument("--seed", type=int, default=2024, help="sampling seed (default 2024)")
    c.add_argument("--out", default="study-claims", help="output folder (default study-claims)")
    c.add_argument("--resume", action="store_true", help="reuse the stored tasks of --out")
    c.add_argument("--quiet", action="store_true", help="no progress output")
    c.add_argument(
        "--scheduler", default=None, help=f"sync, local[:N] or tcp://HOST:PORT (${SCHEDULER_ENV})"
    )
    _factors_option(c)
    f = sub.add_parser("fit", help="parameters that best reproduce Tables 1 and 2")
    f.add_argument("--out", default="study-fit", help="output folder (default study-fit)")
    f.add_argument(
        "--scheduler",
        default=None,
        help=f"where the sweep runs: sync, local[:N] or tcp://HOST:PORT (${SCHEDULER_ENV})",
    )
    f.add_argument(
        "--quick",
        action="store_true",
        help="a small fit (under a minute) instead of the real one (several minutes)",
    )
    f.add_argument("--seed", type=int, default=2024, help="seed of the Sobol sweep (default 2024)")
    f.add_argument("--quiet", action="store_true", help="no progress output")
    f.add_argument(
        "--no-constrained",
        action="store_true",
        help="skip the fit constrained to balance every Table 1-2 run",
    )
    f.add_argument(
        "--force", action="store_true", help="replace an --out folder that is not a pendgen output"
    )
    _factors_option(f)
    from pendgen.cli.witness import configure as witness_options

    witness_options(
        sub.add_parser("witness", help="per claim, a search for a point where it holds")
    )


def _factors_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--factors",
        default=None,
        metavar="FILE",
        help="the factor box, a TOML file in the form of pendgen/data/factors.toml "
        "(default: that file)",
    )


def load_box(path: str | None):
    """The factors of ``--factors`` (None: the packaged box); InputError on a bad file."""
    from pendgen.report.claims_study import load_factors

    return load_factors(path) if path else None


def run(args: argparse.Namespace) -> int:
    """``pendgen study``: run the claims study and print each claim's deciding factors."""
    check_scheduler(args.scheduler)
    box = load_box(args.factors)  # a bad file fails before any work
    if args.study == "fit":
        return _fit(args, box)
    if args.study == "witness":
        from pendgen.cli.witness import run as witness

        return witness(args, box)
    from pendgen.report.claims_study import run_claims_study

    res = run_claims_study(
        out=args.out, method=args.method, samples=args.samples, seed=args.seed,
        duration=args.duration, scheduler=args.scheduler, resume=args.resume, quiet=args.quiet,
        factors=box, target_width=args.target_width, max_samples=args.max_samples,
    )  # fmt: skip
    for cid, c in res.study["claims"].items():
        dec = ", ".join(c["deciding_factors"][:3]) or "none"
        ci = ""
        if "top_factor" in c:
            s = c["sobol"]
            t = c["top_factor"]
            ci = (f"; top {t}: ST {s['ST'][t]:.3f} +- {s['ST_conf'][t]:.3f}, "
                  f"S1 {s['S1'][t]:.3f} +- {s['S1_conf'][t]:.3f}")  # fmt: skip
        sys.stdout.write(
            f"claim {cid}: holds in {100 * c['hold_fraction']:5.1f} % of "
            f"{res.study['samples']} samples; deciding: {dec}{ci}\n"
        )
    conv = res.study.get("convergence")
    if conv:
        last = conv["rounds"][-1]
        sys.stdout.write(
            f"sobol: widest top-factor interval {last['widest']:.3f} at {last['base_samples']} "
            f"base samples ({last['points']} points, {last['seconds']:.0f} s): target "
            f"{conv['target_width']} {'reached' if conv['reached'] else 'NOT reached'}\n"
        )
        for cid, u in conv["unreached"].items():
            r = u["observed_rate"]
            rate = "" if r is None else f", observed rate N^-{r:.2f}"
            hours = "" if u["hours_here"] is None else f", about {u['hours_here']:.1f} h more here"
            sys.stdout.write(
                f"  claim {cid}: interval {u['width']:.3f}; at the N^-0.5 rate it needs "
                f"{u['base_samples_needed']} base samples ({u['points_needed']} points{hours})"
                f"{rate}\n"
            )
    sys.stdout.write(f"study written to {args.out} in {res.wall_time:.1f} s\n")
    return 0


def _fit(args: argparse.Namespace, box) -> int:
    """``pendgen study fit``: fit, write ``fit.json`` and ``params.toml``, print a summary."""
    if args.seed < 0:
        raise InputError(f"--seed {args.seed} must be a non-negative integer")
    from pendgen.core.outputs import staged_folder
    from pendgen.report.fit import fit_paper, write_fit
    from pendgen.report.fit_constrained import fit_constrained

    with staged_folder(args.out, command="study fit", force=args.force) as stage:
        res = fit_paper(
            quick=args.quick, seed=args.seed, scheduler=args.scheduler, quiet=args.quiet,
            box=box,
        )  # fmt: skip
        con = None
        if not args.no_constrained:
            con = fit_constrained(quick=args.quick, seed=args.seed, box=box, quiet=args.quiet)
        write_fit(res, stage, constrained=con)
    for n in res.factors:
        se = res.stderr[n]
        pm = f" +- {se:.3g}" if se is not None else " (not determined)"
        bound = " (at the end of its range)" if res.at_bound[n] else ""
        sys.stdout.write(
            f"{n:>15} = {res.values[n]:.4g}{pm} {res.units[n]}{bound}  "
            f"(default {res.defaults[n]:.4g})\n"
        )
    sys.stdout.write(
        f"loss {res.loss_before:.2f} (defaults) -> {res.loss_after:.2f} (fit) over "
        f"{len(res.entries)} entries; fit.json and params.toml written to {args.out} in "
        f"{res.wall_time:.1f} s\n"
    )
    if con is not None:
        fell = [k for k, ok in con.balanced_10s.items() if not ok]
        sys.stdout.write(
            f"constrained (every Table 1-2 run balanced): loss {con.loss:.2f} "
            f"(unconstrained {res.loss_after:.2f}); 10 s runs "
            + (f"falling: {', '.join(fell)}" if fell else "all balanced")
            + f"; {len(con.unreachable)} entries out of reach "
            f"({', '.join(con.unreachable) or 'none'}); {con.wall_time:.1f} s\n"
        )
    return 0
