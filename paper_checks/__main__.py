"""Command line: ``python -m paper_checks NAME [--quick] [--out DIR] [--jobs J]``.

Exit code 0 when every asserted number is within its tolerance (PASS or INFO rows only), 1
otherwise (a FAIL, or a DIFFERS: a documented difference between our model and the paper's).
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path

# plots without a display; set before pyplot is imported anywhere
os.environ.setdefault("MPLBACKEND", "Agg")

from . import CHECKS, EXTRA_CHECKS  # noqa: E402
from ._common import Check, Context, summary_markdown  # noqa: E402

#: The checks that can report from the runs on record alone (``--cached``).
CACHED_CHECKS = ("calibrate", "soft_clusters", "thickness", "soft_mixture", "ground_competitive",
                 "mixture_cell", "mixture_segregation", "ground_clock", "fig4_pairs", "outside_lammps")


def run_checks(names, ctx: Context, *, echo=print):
    """Run the named checks in order; returns (rows, wall seconds per check)."""
    rows, times = [], {}
    for name in names:
        module = importlib.import_module(f"paper_checks.{name}")
        t0 = time.perf_counter()
        try:
            out = module.run(ctx)
        except Exception as exc:  # a crashed check is a failed check, the others still run
            out = [Check(name, "check ran", f"{type(exc).__name__}: {exc}", "runs", "-", "FAIL")]
        times[name] = time.perf_counter() - t0
        for c in out:
            c.seconds = times[name]
            echo(c.line())
        echo(f"-- {name}: {times[name]:.0f} s")
        rows.extend(out)
    return rows, times


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m paper_checks", description=__doc__.splitlines()[0])
    parser.add_argument("name", choices=(*CHECKS, *EXTRA_CHECKS, "all"),
                        help="a check, or all (the paper's figures: every check but calibrate, "
                             "soft_clusters, soft_gas and the ground checks)")
    parser.add_argument("--quick", action="store_true",
                        help="CI-sized runs (all --quick: about half a minute on 2 cores)")
    parser.add_argument("--out", default="paper_checks_out", help="output folder (default: paper_checks_out)")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                        help="worker processes of the MD sweeps (default: 2)")
    grains = parser.add_argument_group("grains (default: edmd.Grains.paper)")
    for name in ("restitution", "friction", "tangential-restitution", "wall-restitution"):
        grains.add_argument(f"--{name}", type=float, default=None,
                            help=f"{name.replace('-', ' ')} of every MD run")
    parser.add_argument("--cached", action="store_true",
                        help="calibrate and soft_clusters: report from the runs on record (raw "
                             "records, else the compact table), run nothing new")
    parser.add_argument("--pack", action="store_true",
                        help="calibrate, soft_clusters, thickness: pack the raw records into the compact "
                             "table OUT/<check>-<mode>-records.npz (with --cached: pack only)")
    parser.add_argument("--regenerate", action="store_true",
                        help="calibrate and soft_clusters: ignore the compact table and compute "
                             "every run that has no raw record (the full map: hours)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: must be >= 1")
    for flag in ("cached", "pack", "regenerate"):
        if getattr(args, flag) and args.name not in CACHED_CHECKS:
            parser.error(f"--{flag}: only for {' and '.join(CACHED_CHECKS)}, not {args.name}")
    if args.cached and args.regenerate:
        parser.error("--cached runs nothing: it cannot --regenerate")
    from edmd.params import PAPER_GRAINS, Grains
    changes = {k: v for k in ("restitution", "friction", "tangential_restitution",
                              "wall_restitution") if (v := getattr(args, k)) is not None}
    try:
        Grains(n_grains=1, **{**PAPER_GRAINS, **changes})
    except ValueError as exc:
        parser.error(f"--{str(exc).split('=')[0].replace('_', '-')}: {exc}")
    if changes and args.name in ("calibrate", "soft_gas", "mixture_kinetics", "ground_clock"):
        parser.error(f"{args.name} sets the grain parameters itself: give no grain option")
    ctx = Context(out=Path(args.out), quick=args.quick, jobs=args.jobs, cached=args.cached,
                  grains={**PAPER_GRAINS, **changes}, pack=args.pack, regenerate=args.regenerate)
    names = CHECKS if args.name == "all" else (args.name,)
    rows, times = run_checks(names, ctx)
    text = summary_markdown(rows, times, ctx)
    summary = ctx.out / ("summary.md" if args.name == "all" else f"summary_{args.name}.md")
    summary.write_text(text)
    bad = [c for c in rows if not c.passed]
    print(f"summary: {summary}  ({len(rows) - len(bad)} ok, {len(bad)} not: "
          f"{', '.join(sorted({c.status for c in bad})) or 'none'}; {sum(times.values()):.0f} s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
