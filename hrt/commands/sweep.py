"""``hrt sweep``: the paper's four scenarios over many random maps of a family; how firm each claim is.

Prints, for each of the paper's claims, on how many maps it held (with a 95 % interval) and how its margin goes
with each drawn parameter (Spearman's rank correlation); ``--out`` writes ``sweep.json``, ``sweep.csv`` (one row
per map) and ``sweep.png`` (margins against parameters). ``--cluster ADDRESS`` runs the trials on a Dask cluster.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

HELP = "the paper's experiment over random maps of a family: on how many maps each claim holds, and on what it depends"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--family", default="paper", help="map family (default: paper; see docs/simulation.md)")
    parser.add_argument("--maps", type=int, default=12, help="maps drawn from the family (default 12)")
    parser.add_argument("--trials", type=int, default=10, help="trials per scenario and map (default 10, as the paper)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the maps and trials (default 0)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="simulated seconds per trial (default: the scenarios', 300)")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per core)")
    parser.add_argument("--cluster", metavar="ADDRESS", default=None,
                        help="run the trials on a Dask scheduler at ADDRESS (tcp://host:8786; needs hrt[cluster])")
    parser.add_argument("--out", type=Path, default=None, help="directory for sweep.json, sweep.csv, sweep.png")
    parser.add_argument("--no-figure", action="store_true", help="skip the PNG figure")
    parser.add_argument("--json", action="store_true", help="print the sweep as JSON instead of the tables")


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from hrt import sweep as sweeps
    from hrt.claims import CLAIMS
    from hrt.errors import UserInputError
    from hrt.executors import executor_for
    from hrt.mapfamily import PARAMETERS, family
    from hrt.output import out_folder, print_table, stale_figure_note, stdout_console, tell

    if args.workers is not None and args.workers < 1:
        raise UserInputError(f"--workers must be at least 1, got {args.workers}")
    fam = family(args.family)
    if not 1 <= args.maps <= sweeps.MAX_MAPS:
        raise UserInputError(f"--maps must be between 1 and {sweeps.MAX_MAPS}, got {args.maps}")
    files = ("sweep.json", "sweep.csv") + (() if args.no_figure else ("sweep.png",))
    tell(stale_figure_note(args.out, "sweep.png", args.no_figure))
    with out_folder(args.out, files):  # made (and its files checked) before the trials run; removed if they fail
        executor = executor_for(args.workers, args.cluster)
        total = args.maps * len(fam.scenarios) * max(args.trials, 0)
        try:
            err = Console(stderr=True)
            # the bar only on a terminal: on a pipe or file rich would leave an empty line on stderr for it
            with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                          console=err, transient=True, disable=args.json or not err.is_terminal) as progress:
                task = progress.add_task("trials", total=total)
                result = sweeps.run_sweep(fam, args.maps, args.trials, args.seed, args.duration, executor,
                                          on_trial_done=lambda _: progress.advance(task))
        finally:
            close = getattr(executor, "close", None)
            if close:
                close()

    doc = sweeps.document(result)
    if args.out is not None:
        (args.out / "sweep.json").write_text(json.dumps(doc, indent=2) + "\n")
        sweeps.write_csv(result, args.out / "sweep.csv")
        if not args.no_figure:
            sweeps.write_figure(result, args.out / "sweep.png")
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0

    console = stdout_console()
    table = Table(title=f"family {fam.name}: {args.maps} maps x {args.trials} trials x {result.duration_s:g} s, "
                        f"seed {args.seed}: on how many maps each claim of the paper holds")
    for column in ("claim", "holds on", "fraction", "95 % interval", "median margin"):
        table.add_column(column, justify="left" if column == "claim" else "right")
    labels = {"rescued": "rescued: 3C3O-C > 6O > 3C3O-NC > 6C", "energy": "energy/rescued: 3C3O-C < 6C < 3C3O-NC < 6O",
              "spread": "smallest spread: 3C3O-C"}
    for claim in CLAIMS:
        f = result.holds(claim)
        margins = [m.verdicts[claim].margin for m in result.maps if not math.isnan(m.verdicts[claim].margin)]
        median = f"{sorted(margins)[len(margins) // 2]:+.3f}" if margins else "-"
        table.add_row(labels[claim], f"{f.k}/{f.n}", f"{100 * f.value:.0f} %", f"{100 * f.low:.0f}-{100 * f.high:.0f} %", median)
    f = result.all_hold()
    table.add_row("all three", f"{f.k}/{f.n}", f"{100 * f.value:.0f} %", f"{100 * f.low:.0f}-{100 * f.high:.0f} %", "")
    table.caption = "margin: log ratio of the claim's closest pair (> 0: holds; 0.1 is about 10 %)"
    print_table(console, table)
    dep = Table(title="how each claim's margin goes with each drawn parameter (Spearman's rank correlation over the maps)")
    dep.add_column("claim")
    for parameter in PARAMETERS:
        dep.add_column(parameter, justify="right")
    for claim in CLAIMS:
        cells = [result.dependence(claim, p) for p in PARAMETERS]
        dep.add_row(claim, *(f"{c:+.2f}" if math.isfinite(c) else "-" for c in cells))
    print_table(console, dep)
    if args.out is not None:
        console.print(f"wrote {args.out / 'sweep.json'}, {args.out / 'sweep.csv'}"
                      + ("" if args.no_figure else f", {args.out / 'sweep.png'}"))
    return 0
