"""`langrrt eval --ompl-log FILE`: an evaluation's runs in OMPL's benchmark log format, written by
OMPL's own ompl::tools::Benchmark (cpp/bench/benchmark_log.cpp), so that OMPL's
ompl_benchmark_statistics.py turns it into a database and Planner Arena plots it.

One log holds one experiment, and an experiment here is one column of a table (its episodes the
runs, every planner on the same ones); a table of several columns writes one file each, FILE
with the column's name before its suffix (runs.log -> runs.two.log, runs.five_six.log)."""

from __future__ import annotations

from pathlib import Path

from .. import _core
from .._version import __version__

#: PlannerStatus values (ompl/base/PlannerStatus.h), for the log's "status ENUM" property.
EXACT_SOLUTION, TIMEOUT = 6, 4


def column_log_path(path: str | Path, column: str, columns: list[str]) -> Path:
    """Where column `column`'s log goes: `path` itself for a one-column table."""
    path = Path(path)
    if len(columns) == 1:
        return path
    return path.with_name(f"{path.stem}.{column}{path.suffix or '.log'}")


def _value(x) -> str:
    if isinstance(x, bool):
        return str(int(x))
    return "" if x is None else str(x)


def run_properties(run: dict) -> dict[str, str]:
    """One planner's run on one episode as OMPL's run properties ("name TYPE" -> value). OMPL's
    names where one fits: `graph states` is the tree's size, `solution length` the path's."""
    props = {"solved BOOLEAN": run["success"],
             "status ENUM": EXACT_SOLUTION if run["success"] else TIMEOUT,  # the budget (nodes or time) spent without one
             "time REAL": run.get("seconds"), "graph states INTEGER": run.get("nodes"),
             "iterations INTEGER": run.get("iterations"), "solution length REAL": run.get("path_length"),
             "first solution nodes INTEGER": run.get("first_success_nodes"),
             # Whether the time budget ended the search (not the nodes): a BOOLEAN, since OMPL's statistics
             # script reads every run value as a number. Empty for a run recorded without stopped_by.
             "time limit reached BOOLEAN": None if "stopped_by" not in run else run["stopped_by"] == "seconds"}
    if run.get("tree_stop_auc") is not None:
        props["tree stop auc REAL"] = run["tree_stop_auc"]
    return {k: _value(v) for k, v in props.items()}


def column_log(experiment: str, column: str, split: str, runs: list[dict], planners: dict[str, str], nodes: int,
               seed: int, plan_seed: int, started: float, seconds: float, time_limit: float | None = None) -> str:
    """The log's text for one evaluated column: `runs` as run_eval collects them (one dict per
    episode, a record per planner), `planners` their keys there and names in the tables. `time_limit`:
    the time budget each run had (None: none), OMPL's "seconds per run" (0 there: the budget is nodes)."""
    setup = (f"langrrt {__version__}: langrrt eval --experiment {experiment}, column {column} (split {split})\n"
             f"{len(runs)} episodes of episode seed {seed}, every planner on the same ones, {nodes} nodes each"
             + (f" or {time_limit:g} s, whichever first" if time_limit is not None else "") +
             f", planner seed {plan_seed}\n"
             "success: the oracle's verdict on the returned path, replayed\n")
    rows = []
    for p, name in planners.items():
        guides = sorted({r[p].get("guide", "") for r in runs} - {""})
        common = {"node_budget": str(nodes), "plan_seed": str(plan_seed)} | (
            {"guide": ",".join(guides)} if guides else {}) | (
            {"time_limit": f"{time_limit:g}"} if time_limit is not None else {})
        rows.append((f"geometric_{name}", common, [run_properties(r[p]) for r in runs]))
    return _core.benchmark_log(f"langrrt_{experiment}_{column}", setup,
                               {"episodes INTEGER": str(len(runs)), "episode seed INTEGER": str(seed),
                                "node budget INTEGER": str(nodes)},
                               plan_seed, time_limit or 0.0, 0.0, len(runs), seconds, started, rows)


__all__ = ["column_log", "column_log_path", "run_properties"]
