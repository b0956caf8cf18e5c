"""``foilpath campaign FILE|PRESET -n N --out DIR``: fly a Monte Carlo campaign.

:func:`register` adds the ``campaign`` subcommand to the ``foilpath`` parser.  Output:
``DIR/summary.json``, ``DIR/runs.csv``, ``DIR/runs.json``, ``DIR/impacts.png``,
``DIR/miss_breakdown.png``, ``DIR/solve_times.png`` (each written atomically), a tqdm
progress bar on stderr and the summary table on stdout.  ``--guidance both`` flies the
campaign twice on the same draws (Bézier, then baseline) and writes the side-by-side
comparison.  Invalid input (the file,
or an ``--out`` that cannot be written, checked before any run is flown):
``error: <file>: <field>: <reason>``, exit status 2.  The progress bar is tqdm's on a
terminal; when stderr is not a terminal (CI logs, pipes) a few plain lines instead.
"""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path

from ..io.files import OutputPathError, writable_folder
from ..progress import LineProgress, progress_bar  # noqa: F401  (re-exported)
from .executors import make_executor
from .montecarlo import METHODS, run_campaign
from .presets import preset_names
from .report import write_report
from .spec import CampaignError, load_campaign
from .summary import format_table, summarize


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``campaign`` subcommand to ``subparsers`` (an argparse sub-parser action)."""
    p = subparsers.add_parser(
        "campaign", help="fly a Monte Carlo campaign (file or preset) and write its report",
        description="Fly a Monte Carlo campaign (a campaign JSON file or a preset) and write "
                    "DIR/summary.json, runs.csv, runs.json, impacts.png, miss_breakdown.png "
                    "and solve_times.png. "
                    f"Presets: {', '.join(preset_names())}.")
    p.add_argument("campaign", metavar="FILE|PRESET", help="campaign JSON file or preset name")
    p.add_argument("-n", "--runs", type=int, help="number of runs (default: the file's)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--workers", type=int, help="worker processes (default: every core)")
    p.add_argument("--executor", choices=("local", "serial", "dask"), default="local",
                   help="local process pool (default), serial, or Dask distributed")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="Dask scheduler address tcp://host:port (implies --executor dask)")
    p.add_argument("--guidance", choices=(*METHODS, "both"),
                   help="guidance method (default: the file's); 'both' compares them")
    p.add_argument("--seed", type=int, help="master seed (default: the file's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_campaign)
    return p


def cmd_campaign(args) -> int:
    """Run the ``campaign`` subcommand; returns the exit status."""
    try:
        campaign = load_campaign(args.campaign)
        campaign = campaign.with_overrides(runs=args.runs, seed=args.seed)
    except CampaignError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        print("error: --workers: must be >= 1", file=sys.stderr)
        return 2
    try:
        writable_folder(Path(args.out), "--out")
    except OutputPathError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    methods = list(METHODS) if args.guidance == "both" else [args.guidance or campaign.method]
    executor = make_executor(args.executor, args.workers, args.scheduler)
    total = campaign.runs * len(methods)
    bar = None
    if not args.no_progress:
        bar = progress_bar(total, sys.stderr, campaign.name)
    cancel = threading.Event()
    results = []
    try:
        with executor:
            for j, m in enumerate(methods):
                base = j * campaign.runs

                def progress(done: int, _total: int, base=base, m=m) -> None:
                    if bar is not None:
                        bar.set_postfix_str(m)
                        bar.update(base + done - bar.n)

                results.append(run_campaign(campaign, executor, guidance=m,
                                            progress=progress, cancel=cancel))
    except KeyboardInterrupt:
        cancel.set()
        print("\ninterrupted", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    write_report(results, args.out)
    sums = [summarize(r) for r in results]
    print(f"{campaign.name}: {campaign.runs} runs x {len(methods)} method(s) on "
          f"{results[0].executor}, master seed {campaign.seed}")
    print(format_table(sums))
    timed = sum(s.timed_out_runs for s in sums)
    if timed:
        print(f"{timed} run(s) reached the time limit without ground contact: counted apart, "
              "not in the CEP", file=sys.stderr)
    fails = sum(len(s.failures) for s in sums)
    if fails:
        first = next(f for s in sums for f in s.failures)
        print(f"{fails} failed run(s); first: run {first['index']} (seed {first['seed']}): "
              f"{first['error']}", file=sys.stderr)
    print(f"wrote {args.out}/summary.json, runs.csv, runs.json, impacts.png, "
          "miss_breakdown.png, solve_times.png")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m foilpath.campaign.cli ...``: the subcommand on its own."""
    ap = argparse.ArgumentParser(prog="foilpath")
    register(ap.add_subparsers(dest="cmd", required=True))
    args = ap.parse_args(["campaign", *(argv if argv is not None else sys.argv[1:])])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
