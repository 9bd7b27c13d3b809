"""langrrt eval: the paper's experiments (langrrt.evaluation.tables)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import cast

from .common import backend_flags, DOCS, model_folder, output_file, positive, seconds_budget, seed_number, UsageError


def add_parser(sub) -> None:
    from ..evaluation.tables import EXPERIMENTS, TABLE_PLANNERS
    from ..planning.defaults import PLANNERS

    ev = sub.add_parser("eval", help="the paper's experiments: every planner on the same fresh episodes")
    ev.add_argument("--experiment", choices=list(EXPERIMENTS),
                    help="which of the paper's experiments: " + "; ".join(
                        f"{name}: {', '.join(cast(dict, spec['columns']).values())}" for name, spec in EXPERIMENTS.items()) +
                         " (required unless --all)")
    ev.add_argument("--all", action="store_true",
                    help="every experiment and planner: JSON under --results; the figures, and the tables between their "
                         "markers in experiments.md, under --docs (what make tables runs)")
    ev.add_argument("--equal-time", action="store_true",
                    help="the experiment at equal time: per column, Ours (the shipped model) at the node budget, the "
                         "median of its planning seconds S, then every planner with S seconds (and at 1/4, 1/2, 2 and "
                         "4 times S for the figure) on the same episodes; the table between its markers in "
                         "experiments.md and the figure NAME-equal-time.png, under --docs")
    ev.add_argument("--results", help="keep each episode's outcome in this folder as it finishes, and resume from it "
                                      "(default with --all: out/eval)")
    ev.add_argument("--docs", default=str(DOCS), help="with --all or --equal-time: where the figures and "
                                                    "experiments.md's tables go (default: the repository's docs/, "
                                                    "from any working directory)")
    ev.add_argument("--planners", default=",".join(TABLE_PLANNERS),
                    help=f"planners separated by commas, any of {', '.join(PLANNERS)} (default: the paper's tables')")
    ev.add_argument("--nodes", type=positive, help="planner budget (default: the experiment's, " +
                    " or ".join(sorted({str(e["nodes"]) for e in EXPERIMENTS.values()})) + ")")
    ev.add_argument("--seconds", type=seconds_budget, metavar="S",
                    help="also stop each plan after S seconds of planning, whichever of the node budget and S comes "
                         "first (each run records which: stopped_by; the table gives the share the time ended; "
                         "default: no time budget, the node budget alone)")
    ev.add_argument("--count", type=positive, default=200, help="episodes per column")
    ev.add_argument("--seed", type=seed_number, default=3000, help="the episode seed: every planner plans the same "
                                                                  "episodes")
    ev.add_argument("--workers", type=positive, default=1, help="processes (or Ray CPUs) planning episodes at once")
    backend_flags(ev)
    ev.add_argument("--model", help="model folder for ours and rnn (default: export/default)")
    ev.add_argument("--bow-model", help="model folder for bow (default: export/default-bow)")
    ev.add_argument("--plot", metavar="PNG", help="write a bar chart PNG here; its folder must exist")
    ev.add_argument("--budgets", help="node budgets, e.g. 50,100,200,500,1000,2000: one run at the largest, the success "
                                      "at each recorded (the table's budget among them)")
    ev.add_argument("--budget-plot", metavar="PNG",
                    help="write the success-against-budget PNG here (needs --budgets); its folder must exist")
    ev.add_argument("--ompl-log", help="also write the runs in OMPL's benchmark log format: one file per column "
                    "(FILE with the column's name before its suffix where there are several), for "
                    "ompl_benchmark_statistics.py and Planner Arena; its folder must exist")
    ev.add_argument("--json", action="store_true", help="print the results as one JSON line")
    ev.set_defaults(func=run)


def run(args) -> int:
    from ..evaluation.tables import bar_plot, budget_plot, format_table, run_all, run_eval

    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    model_folder(args.model)
    model_folder(args.bow_model, "bow-model")
    # Every output checked before the evaluation, not after its first column.
    log_folder = Path(args.ompl_log or ".").resolve().parent
    if args.ompl_log and (Path(args.ompl_log).is_dir() or log_folder.is_dir() and not os.access(log_folder, os.W_OK)):
        raise UsageError(f"--ompl-log: cannot write {args.ompl_log}")
    for flag, path in (("--plot", args.plot), ("--budget-plot", args.budget_plot), ("--ompl-log", args.ompl_log)):
        output_file(path, flag)
    models = {p: args.model for p in ("ours", "rnn") if args.model} | ({"bow": args.bow_model} if args.bow_model else {})
    if args.equal_time:
        return _equal_time(args, planners, models)
    if args.all:
        if args.budgets or args.plot or args.budget_plot or args.ompl_log or args.seconds:
            raise UsageError("--all: runs every experiment (or the one --experiment names) with every planner and "
                             "its own budgets and figures (no --budgets, --seconds, --plot, --budget-plot or --ompl-log)")
        res = run_all(args.count, args.seed, args.workers, models, args.results or "out/eval", args.docs,
                      progress=not args.json, backend=args.backend, ray_address=args.ray_address,
                      experiments=[args.experiment] if args.experiment else None)
        print(json.dumps(res) if args.json else "\n\n".join(format_table(r) for r in res.values()))
        return 0
    if not args.experiment:
        raise UsageError("--experiment: required (or --all)")
    budgets = None
    if args.budgets:
        try:
            budgets = [int(b) for b in args.budgets.split(",") if b.strip()]
        except ValueError:
            raise UsageError(f"--budgets: expected node counts separated by commas, got {args.budgets!r}") from None
    if args.budget_plot and not budgets:
        raise UsageError("--budget-plot: needs --budgets")
    try:
        res = run_eval(args.experiment, planners, args.nodes, args.count, args.seed, args.workers, models,
                       progress=not args.json, budgets=budgets, results_dir=args.results, backend=args.backend,
                       ray_address=args.ray_address, ompl_log=args.ompl_log, seconds=args.seconds)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if args.plot:
        bar_plot(res, args.plot)
    if args.budget_plot:
        budget_plot(res, args.budget_plot)
    print(json.dumps(res) if args.json else format_table(res))
    return 0


def _equal_time(args, planners: list[str], models: dict) -> int:
    """langrrt eval --equal-time: the table and figure at equal time (evaluation/equal_time.py)."""
    from ..evaluation.equal_time import format_equal_time, run_equal_time, write_equal_time

    if args.all or args.budgets or args.seconds or args.plot or args.budget_plot or args.ompl_log:
        raise UsageError("--equal-time: gives every planner the time Ours takes at the node budget, and draws its own "
                         "figure (no --all, --budgets, --seconds, --plot, --budget-plot or --ompl-log)")
    if not args.experiment:
        raise UsageError("--equal-time: needs --experiment")
    try:
        res = run_equal_time(args.experiment, planners, args.count, args.seed, args.workers, models, args.nodes,
                             progress=not args.json, results_dir=args.results, backend=args.backend,
                             ray_address=args.ray_address)
    except ValueError as e:
        raise UsageError(str(e)) from None
    command = (f"langrrt eval --experiment {args.experiment} --equal-time --count {args.count} --seed {args.seed} "
               f"--workers {args.workers}" + (f" --nodes {args.nodes}" if args.nodes else ""))
    figure, doc = write_equal_time(res, args.docs, command)
    res.update(figure=str(figure), document=str(doc))
    print(json.dumps(res) if args.json else format_equal_time(res) + f"\nwrote {figure} and the table in {doc}")
    return 0
