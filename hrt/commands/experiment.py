"""``hrt experiment``: rerun the paper's simulation experiment (or any scenarios) and compare with it.

Runs ``--trials`` seeded trials of each scenario in parallel, shows a progress bar, writes
``results.json``, ``results.csv`` and ``figure.png`` into ``--out``, and prints our mean and spread beside
the published ones, the ratios between scenarios, and whether the paper's orderings hold.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

SHORT = {"rescued": "rescued", "energy_per_rescued": "energy/rescued"}

HELP = "run the rescue experiment (the paper's four scenarios by default) and compare with the published results"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from hrt.scenario import PAPER_SCENARIOS, packaged_names  # packaged_names: the list an unknown name's error gives

    parser.add_argument("--scenario", action="extend", nargs="+", metavar="NAME",
                        help=f"packaged scenarios ({', '.join(packaged_names('scenarios'))}) or .toml files "
                             f"(default: the paper's four: {', '.join(PAPER_SCENARIOS)})")
    parser.add_argument("--trials", type=int, default=10, help="trials per scenario (default 10, as the paper)")
    parser.add_argument("--seed", type=int, default=0, help="seed of trial 0; trial k uses seed + k (default 0)")
    parser.add_argument("--out", type=Path, default=None, help="directory for results.json, results.csv, figure.png")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="simulated seconds per trial (default: the scenario's, 300 for the paper's)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--cluster", metavar="ADDRESS", default=None,
                        help="run the trials on a Dask scheduler at ADDRESS (tcp://host:8786; needs hrt[cluster])")
    parser.add_argument("--no-figure", action="store_true", help="skip the PNG figure")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the table")


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from hrt import report
    from hrt.errors import UserInputError
    from hrt.executors import executor_for
    from hrt.experiment import run_experiment
    from hrt.output import out_folder, print_table, stale_figure_note, stdout_console, tell
    from hrt.scenario import PAPER_SCENARIOS, cut_off_note, load_scenario, rescue_note

    if args.trials < 1:
        raise UserInputError(f"--trials must be at least 1, got {args.trials}")
    if args.seed < 0:
        raise UserInputError(f"--seed must be >= 0, got {args.seed}")
    if args.workers is not None and args.workers < 1:
        raise UserInputError(f"--workers must be at least 1, got {args.workers}")
    scenarios = [load_scenario(name) for name in (args.scenario or PAPER_SCENARIOS)]
    for scenario in scenarios:
        tell(rescue_note(scenario))
    if args.duration is not None:
        scenarios = [s.with_duration(args.duration) for s in scenarios]
        for scenario in scenarios:
            tell(cut_off_note(scenario))
    files = ("results.json", "results.csv") + (() if args.no_figure else ("figure.png",))
    tell(stale_figure_note(args.out, "figure.png", args.no_figure))
    with out_folder(args.out, files):  # made (and its files checked) before the trials run; removed if they fail
        err = Console(stderr=True)
        total = args.trials * len(scenarios)
        # the bar only on a terminal: on a pipe or file rich would leave an empty line on stderr for it
        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      console=err, transient=True, disable=args.json or not err.is_terminal) as progress:
            task = progress.add_task("trials", total=total)
            executor = executor_for(args.workers, args.cluster)
            try:
                experiment = run_experiment(scenarios, args.trials, args.seed, args.workers,
                                            on_trial_done=lambda result: progress.advance(task), executor=executor)
            finally:
                if hasattr(executor, "close"):
                    executor.close()

    if args.out is not None:
        report.write_json(experiment, args.out / "results.json")
        report.write_csv(experiment, args.out / "results.csv")
        if not args.no_figure:
            report.write_figure(experiment, args.out / "figure.png")

    if args.json:
        print(json.dumps(report._json_safe(report.results_document(experiment)), indent=2))
        return 0

    console = stdout_console()
    table = Table(title=f"{args.trials} trials per scenario, {scenarios[0].simulation.duration_s:g} s each, seed {args.seed}")
    table.caption = ("mean ± standard deviation; energy in % of one battery; paper: the authors' published trials; "
                     "energy/rescued is the mean over the trials that rescued someone (how many, when not all), "
                     "pooled is the total energy over the total rescued")
    for column in ("scenario", "rescued", "paper", "energy/rescued", "paper ", "pooled", "recharges", "gave way"):
        table.add_column(column, justify="left" if column == "scenario" else "right")
    for scenario in scenarios:
        row = [scenario.name]
        for metric in ("rescued", "energy_per_rescued"):
            ours = experiment.summary(scenario.name, metric)
            theirs = report.published_summary(scenario.name, metric, scenario)
            counted = "" if ours.n == args.trials else f" (n={ours.n}/{args.trials})"
            row.append("-" if ours.n == 0 else f"{ours.mean:.1f}±{ours.std:.1f}{counted}")
            row.append("-" if theirs is None else f"{theirs.mean:.1f}±{theirs.std:.1f}")
        pooled = experiment.pooled_energy_per_rescued(scenario.name)
        row.append(f"{pooled:.1f}" if pooled != float("inf") else "-")
        row.append(f"{experiment.summary(scenario.name, 'recharges').mean:.1f}")
        row.append(f"{experiment.summary(scenario.name, 'collisions_avoided').mean:.1f}")
        table.add_row(*row)
    print_table(console, table)
    if any(s.simulation.duration_s != 300.0 for s in scenarios):
        console.print("note: the published trials are 300 s missions; these are not, so compare orderings, not counts")
    ratios = report.ratio_rows(experiment)
    if ratios:
        ratio_table = Table(title="ratios between scenarios (consecutive in the paper's orderings)")
        for column in ("metric", "ratio", "ours", "published"):
            ratio_table.add_column(column, justify="right" if column in ("ours", "published") else "left")
        for metric, pair, ours, theirs in ratios:
            ratio_table.add_row(SHORT[metric], pair, f"{ours:.2f}", "-" if theirs is None else f"{theirs:.2f}")
        print_table(console, ratio_table)
    for ordering in report.orderings(experiment):
        console.print(str(ordering))
    if len(scenarios) > 1:
        least = report.least_spread(experiment, "rescued")
        what = ("none: one trial per scenario has no spread" if experiment.trials < 2 else
                least[0] if len(least) == 1 else f"none: a tie between {', '.join(least)}")
        console.print(f"smallest spread between trials (rescued, std/mean): {what}")
    if args.out is not None:
        console.print(f"wrote {args.out / 'results.json'}, {args.out / 'results.csv'}"
                      + ("" if args.no_figure else f", {args.out / 'figure.png'}"))
    return 0
