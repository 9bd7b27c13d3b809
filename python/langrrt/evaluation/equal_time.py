"""`langrrt eval --equal-time`: an experiment's table at equal time (issue 46), beside the paper's
at equal nodes. A node of the learned planner costs many times a node of RRT+Oracle, so the
question a user asks with a fixed time to spend is answered by giving every planner the time
that Ours takes: per column, Ours (the shipped model through the C++ guide) plans the column's
episodes at the table's node budget, the median of its planning times is the column's budget S,
and every planner then plans the same episodes with S seconds (and a node budget that never
binds), in the same process on the same core. The figure is success against seconds: every
planner at a few multiples of S, Ours among them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .tables import EVAL_PLAN_SEED, EXPERIMENTS, TABLE_PLANNERS, planner_name, replace_marked, run_eval, wilson

#: Whose planning time at the table's node budget is every planner's budget: the shipped model's planner.
REFERENCE = "ours"
#: The time budgets of the figure, as multiples of the column's budget S (1: the table's).
TIME_MULTIPLES = (0.25, 0.5, 1.0, 2.0, 4.0)
#: The node budget beside a time budget: so large that the time ends every search first (RRT+Oracle
#: grows about 50,000 nodes a second here).
NODE_CAP = 1_000_000
def marker(experiment: str) -> str:
    """Where the table goes in experiments.md: between <!-- table:NAME-equal-time --> and its end marker."""
    return f"table:{experiment}-equal-time"


def figure_name(experiment: str) -> str:
    """The figure's file, under --docs."""
    return f"{experiment}-equal-time.png"


def run_equal_time(experiment: str, planners: list[str], count: int, seed: int, workers: int = 1,
                   models: dict | None = None, nodes: int | None = None, progress: bool = True,
                   results_dir: str | Path | None = None, backend: str = "local",
                   ray_address: str | None = None) -> dict:
    """Per column: every planner of `planners` and Ours at `nodes` (the experiment's budget by
    default) on the column's `count` episodes, the median of Ours's planning seconds as the
    column's budget S, then every one of them with each of TIME_MULTIPLES times S seconds on the
    same episodes. Returns the summaries at S (`results`: planner -> column), at equal nodes
    (`nodes_results`, the same episodes), and per column (`columns`) S, the planning seconds of
    Ours it is the median of (`reference_seconds`) and the summaries at each multiple (`curve`)."""
    from .. import _core

    spec: dict = EXPERIMENTS[experiment]
    if spec.get("paraphrase"):
        raise ValueError(f"equal-time: not for {experiment} (the learned planners plan from parses)")
    nodes = nodes or int(spec["nodes"])
    rows = list(dict.fromkeys([*planners, REFERENCE]))
    # Equal nodes first (the paper's comparison, on these episodes), Ours's planning times among them.
    ref = run_eval(experiment, rows, nodes, count, seed, workers, models, progress, results_dir=results_dir,
                   backend=backend, ray_address=ray_address, keep_runs=True)
    out: dict = {"experiment": experiment, "equal_time": True, "reference": {"planner": REFERENCE, "nodes": nodes},
                 "nodes": nodes, "node_cap": NODE_CAP, "multiples": list(TIME_MULTIPLES), "seed": seed,
                 "plan_seed": EVAL_PLAN_SEED, "columns": {}, "results": {p: {} for p in rows},
                 "nodes_results": ref["results"]}
    if ref.get("models"):
        out["models"] = ref["models"]
    for column in spec["columns"]:
        times = [r[REFERENCE]["seconds"] for r in ref["runs"][column]]
        budget = float(np.median(times))
        curve = []
        for m in TIME_MULTIPLES:
            res = run_eval(experiment, rows, NODE_CAP, count, seed, workers, models, progress, results_dir=results_dir,
                           backend=backend, ray_address=ray_address, seconds=_core.check_seconds(m * budget),
                           columns=[column])
            curve.append({"multiple": m, "seconds": res["seconds"],
                          "results": {p: dict(res["results"][p][column], seconds=res["seconds"]) for p in rows}})
        out["columns"][column] = {"seconds": budget, "reference_seconds": times,
                                  "reference": ref["results"][REFERENCE][column], "curve": curve}
        at_s = next(point["results"] for point in curve if point["multiple"] == 1.0)
        for p in rows:
            out["results"][p][column] = at_s[p]
    return out


def _cell(e: dict) -> str:
    return f"{e['success_rate']:.3f} [{e['ci95'][0]:.2f}, {e['ci95'][1]:.2f}]"


def _nodes(p: str, e: dict) -> str:
    return "–" if p == "rnn" else f"{e['median_nodes']:,.0f}"  # (RNN-Only grows no tree)


def format_equal_time(res: dict) -> str:
    """The table as text: per column each planner's success at equal nodes and at S [95%
    intervals] and the median nodes it grew in S, then the figure's points."""
    columns = list(res["columns"])
    width = max([12] + [len(planner_name(res, p)) + 1 for p in res["results"]])
    n = {c: res["columns"][c]["reference"]["n"] for c in columns}
    lines = [f"{res['experiment']} at equal time: every planner given the planning time {planner_name(res, REFERENCE)} "
             f"takes at {res['nodes']} nodes (S, the median over the column's episodes), episode seed {res['seed']}, "
             f"plan seed {res['plan_seed']}, n = {', '.join(f'{n[c]} ({c})' for c in columns)}",
             "S = " + ", ".join(f"{res['columns'][c]['seconds']:.4f} s ({c})" for c in columns),
             f"{'planner':<{width}s}" + "".join(f"{c + ': ' + str(res['nodes']) + ' nodes':>24s}{c + ': S':>24s}"
                                                f"{'nodes in S':>12s}" for c in columns)]
    for p, cols in res["results"].items():
        lines.append(f"{planner_name(res, p):<{width}s}" + "".join(
            f"{_cell(res['nodes_results'][p][c]):>24s}{_cell(cols[c]):>24s}{_nodes(p, cols[c]):>12s}" for c in columns))
    lines.append("success against seconds (every planner at multiples of S):")
    for c in columns:
        for point in res["columns"][c]["curve"]:
            lines.append(f"  {c}, {point['multiple']:g} S = {point['seconds']:.4f} s: " + ", ".join(
                f"{planner_name(res, p)} {e['success_rate']:.3f}" for p, e in point["results"].items()))
    return "\n".join(lines)


def markdown_equal_time(res: dict, command: str = "") -> str:
    """The table in Markdown, the budget S and the run's settings in its caption."""
    columns = list(res["columns"])
    head = "| planner | " + " | ".join(f"{c}: {res['nodes']} nodes [95% CI] | {c}: S seconds [95% CI] | {c}: nodes in S"
                                       for c in columns) + " |"
    lines = [head, "|---|" + "---|---|---|" * len(columns)]
    for p, cols in res["results"].items():
        lines.append(f"| {planner_name(res, p)} | " + " | ".join(
            f"{_cell(res['nodes_results'][p][c])} | {_cell(cols[c])} | {_nodes(p, cols[c])}" for c in columns) + " |")
    n = res["columns"][columns[0]]["reference"]["n"]
    budgets = ", ".join(f"{c} {res['columns'][c]['seconds']:.3f} s" for c in columns)
    ended = "; ".join(f"{c} " + ", ".join(f"{planner_name(res, p)} {cols[c]['stopped_by_seconds']:.2f}"
                                         for p, cols in res["results"].items()) for c in columns)
    caption = (f"Success of the returned path at equal nodes ({res['nodes']}) and at equal time: S, the planning time "
               f"{planner_name(res, REFERENCE)} takes at {res['nodes']} nodes (the median over the column's episodes, "
               f"measured in the same run on the same core), {budgets}; with S seconds every planner plans the same "
               f"episodes, its node budget {res['node_cap']:,} (never reached). K = {n} episodes per column (the "
               f"first {n} of episode seed {res['seed']}), plan seed {res['plan_seed']}"
               + (f"; `{command}`" if command else "") + f". The share of plans the time ended: {ended}.")
    return "\n".join(lines) + "\n\n" + caption + "\n"


def equal_time_plot(res: dict, path: str) -> None:
    """Success against seconds (matplotlib): one panel per column, one line per planner over the
    multiples of S with its 95% Wilson interval as a band, S marked, and Ours at its node budget
    (a star at S: the run that measured it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from ..render import save_figure

    columns = list(res["columns"])
    fig, axes = plt.subplots(1, len(columns), figsize=(3.6 * len(columns), 3.3), sharey=True, squeeze=False)
    for ax, c in zip(axes[0], columns):
        col = res["columns"][c]
        xs = [point["seconds"] for point in col["curve"]]
        for k, p in enumerate(res["results"]):
            rates = np.array([point["results"][p]["success_rate"] for point in col["curve"]])
            n = col["curve"][0]["results"][p]["n"]
            lo, hi = zip(*(wilson(int(round(r * n)), n) for r in rates))
            ax.plot(xs, rates, "o-", color=f"C{k}", label=planner_name(res, p), markersize=3)
            ax.fill_between(xs, lo, hi, color=f"C{k}", alpha=0.12)
            if p == REFERENCE:
                ax.plot([col["seconds"]], [col["reference"]["success_rate"]], "*", color=f"C{k}", markersize=11,
                        markeredgecolor="k", label=f"{planner_name(res, p)}, {res['nodes']} nodes")
        ax.axvline(col["seconds"], color="0.5", linestyle=":", linewidth=1)
        ax.set_xscale("log")
        ax.set_xticks(xs, [f"{x:.2g}" for x in xs], fontsize=7)  # the budgets themselves (the span is under two decades)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("time budget (s of planning)")
        ax.set_title(f"{c}: S = {col['seconds']:.3f} s", fontsize=9)
        ax.set_ylim(0, 1)
    axes[0][0].set_ylabel("success rate")
    axes[0][-1].legend(fontsize=7, loc="upper left")
    n = res["columns"][columns[0]]["reference"]["n"]
    fig.suptitle(f"{res['experiment']} at equal time: success against seconds, episode seed {res['seed']}, K = {n}",
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def write_equal_time(res: dict, docs: str | Path, command: str = "") -> tuple[Path, Path]:
    """The figure under `docs` and the table in its experiments.md between its markers: (figure, document)."""
    from .tables import EXPERIMENTS_DOC

    docs = Path(docs)
    docs.mkdir(parents=True, exist_ok=True)
    figure = docs / figure_name(res["experiment"])
    equal_time_plot(res, str(figure))
    doc = docs / EXPERIMENTS_DOC
    replace_marked(doc, marker(res["experiment"]), markdown_equal_time(res, command),
                   heading=f"## {res['experiment']} at equal time\n\n![{res['experiment']} at equal time]({figure.name})\n")
    return figure, doc


__all__ = ["NODE_CAP", "REFERENCE", "TIME_MULTIPLES", "equal_time_plot", "figure_name", "format_equal_time", "marker",
           "markdown_equal_time", "run_equal_time", "write_equal_time"]
