"""`langrrt eval`: the paper's experiments (DESIGN §7) on fresh, verified episodes, every planner
on the same episodes and planner seed, success judged by the oracle on the returned path."""

from __future__ import annotations

import json
from pathlib import Path
from typing import cast

import numpy as np

from ..io import write_atomic
from ..planning.defaults import LEARNED, NAMES, PLANNERS

EXPERIMENTS = {
    "concepts": {"columns": {"two": "test-2", "five_six": "test-56"}, "nodes": 500},
    "generalisation": {"columns": {"obstacles": "obstacles", "cuplid": "cuplid", "door": "door"}, "nodes": 500},
    "sentences": {"columns": {"1": "seq-1", "2": "seq-2", "3": "seq-3"}, "nodes": 600},
    # The user study: fresh test episodes, their commands reworded (language/paraphrase.py); the
    # learned planners plan from the parse of the rewording, the oracle judges the true tree.
    "paraphrases": {"columns": {"reworded": "test"}, "nodes": 500, "paraphrase": True},
}
#: Relations the oracle judges alike (cpp/language/oracle.cpp): a parse that swaps them means the same.
_SAME_RELATION = {"on_the_left_of": "left_of", "on_the_right_of": "right_of", "top_of": "above", "bottom_of": "below"}
#: The planners of the paper's tables, in their order (what eval runs unless told; any of
#: planning.defaults.PLANNERS may be named).
TABLE_PLANNERS = ("rnn", "bow", "ours", "oracle")
#: The paper's figures (Kuo, Katz, Barbu 2020, Tables I-III).
PAPER = {
    "concepts": {"rnn": {"two": .25, "five_six": .24}, "bow": {"two": .61, "five_six": .36},
                 "ours": {"two": .72, "five_six": .50}, "oracle": {"two": .64, "five_six": .49}},
    "generalisation": {"rnn": {"obstacles": .12, "cuplid": .08, "door": 0.0},
                       "bow": {"obstacles": .32, "cuplid": .08, "door": .35},
                       "ours": {"obstacles": .52, "cuplid": .16, "door": .30},
                       "oracle": {"obstacles": .52, "cuplid": .08, "door": .35}},
    "sentences": {"rnn": {"1": .17, "2": 0.0, "3": 0.0}, "bow": {"1": .40, "2": .12, "3": .06},
                  "ours": {"1": .58, "2": .33, "3": .10}, "oracle": {"1": .52, "2": .25, "3": .12}},
    "paraphrases": {"rnn": {"reworded": .17}, "bow": {"reworded": .40}, "ours": {"reworded": .49},
                    "oracle": {"reworded": .51}},
}
EVAL_PLAN_SEED = 1  #: the planner seed of every run (the episodes were verified with seed 0)


def tree_stop_auc(stops: list[float], completes: list[bool]) -> float | None:
    """How the stop probability ranks a tree's nodes (the root left out): the chance a node that
    completes the command is rated above one that does not (ties half). None unless both occur."""
    from ..models.diagnostics import stop_auc

    return stop_auc(stops[1:], completes[1:])


def _canonical(tree: str | None) -> str | None:
    if tree is None:
        return None
    for k, v in _SAME_RELATION.items():
        tree = tree.replace(f"({k} ", f"({v} ")
    return tree


def reworded(tree: str, seed: int, index: int) -> dict:
    """The paraphrase experiment's rewording of episode (seed, index) and what the parser makes of it."""
    from ..language.paraphrase import paraphrase
    from ..language.parser import ParseError, parse
    from ..language.tree import parse_sexpr

    text = paraphrase(parse_sexpr(tree), np.random.default_rng([seed, index, 0x5EED]))
    try:
        parsed = str(parse(text).tree)
    except ParseError:
        parsed = None
    return {"text": text, "parsed": parsed, "exact": parsed == tree,
            "equivalent": parsed is not None and _canonical(parsed) == _canonical(tree)}


def _job(args):
    split, seed, index, planners, nodes, models, budgets, para, seconds = args
    from .. import _core
    from ..episodes.verify import verified_episode
    from ..language.tree import parse_sexpr
    from ..planning.plan import plan

    ep, _ = verified_episode(split, seed, index)
    world = _core.World(ep["map"])
    out = {"verb": parse_sexpr(ep["tree"]).clauses[0].word}
    judge = None
    if para:
        out["paraphrase"] = rw = reworded(ep["tree"], seed, index)
        judge = _core.Oracle(world, ep["tree"])  # the true command judges every planner
    for p in planners:
        record = p in ("ours", "bow")  # the learned stop's ranking of the tree's nodes
        target = ep
        if para and p in LEARNED:  # RRT+Oracle keeps its true goal test (what it stands for), RRT reads no command
            if rw["parsed"] is None:
                out[p] = {"success": False, "first_success_nodes": None, "guide": "", "parsed": False}
                continue
            target = dict(ep, command=rw["text"], tree=rw["parsed"])  # the rewording and its parse
        # With budgets, one run at the largest; the smaller ones (the table's included) from its bookkeeping.
        r = plan(target, p, nodes=max(budgets) if budgets else nodes, seed=EVAL_PLAN_SEED, world=world,
                 model=models.get(p), budgets=budgets, record_nodes=record, seconds=seconds)
        success = dict(zip(budgets, r.success_at))[nodes] if budgets else r.success
        first = r.first_success_nodes if r.first_success_nodes is not None and r.first_success_nodes <= nodes else None
        # RNN-Only builds no tree: its path is all it has.
        out[p] = {"success": bool(success), "first_success_nodes": None if p == "rnn" else first, "guide": r.guide,
                  # What an OMPL benchmark log records of a run (--ompl-log); never in the summary,
                  # which stays the same bytes on any machine and backend.
                  "seconds": round(r.seconds, 6), "nodes": r.nodes, "iterations": r.iterations,
                  "path_length": round(r.path_length, 6), "stopped_by": r.stopped_by}
        if budgets:
            out[p]["success_at"] = [bool(v) for v in r.success_at]
        if record:  # the tree of the table's budget: its first `nodes` nodes (it grows the same way)
            out[p]["tree_stop_auc"] = tree_stop_auc(r.node_stops[:nodes], r.node_completes[:nodes])
        if target is not ep:  # planned from a parse: the true tree judges the path; the tree's bookkeeping
            out[p]["success"] = bool(judge.judge(r.states)["satisfied"])  # is the parse's, kept only if exact
            if not rw["exact"]:
                out[p].update(first_success_nodes=None, tree_stop_auc=None)
    return out


def _load_done(folder: Path | None, key: str) -> dict | None:
    if folder is None:
        return None
    try:
        return json.loads((folder / f"{key}.json").read_text())
    except (OSError, ValueError):
        return None


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95% Wilson score interval of a binomial proportion."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def summarise_column(runs: list[dict], planners: list[str]) -> dict:
    """Per planner: the success rate of the returned path with n and its Wilson interval, how
    often the tree held a completing node, and the median nodes to the first one on the
    episodes that both Ours and RRT+Oracle solve (where both ran; otherwise on its own successes)."""
    both = [k for k, r in enumerate(runs) if all(r[p]["success"] for p in ("ours", "oracle") if p in r)]
    out = {}
    for p in planners:
        wins = sum(r[p]["success"] for r in runs)
        lo, hi = wilson(wins, len(runs))
        entry = {"success_rate": round(wins / max(len(runs), 1), 3), "n": len(runs), "successes": wins,
                 "guide": ",".join(sorted({r[p].get("guide", "") for r in runs} - {""})) or None,
                 "ci95": [round(lo, 3), round(hi, 3)]}
        if p != "rnn":
            firsts = [runs[k][p]["first_success_nodes"] for k in both if runs[k][p]["success"]]
            firsts = [f for f in firsts if f is not None]
            entry["tree_success_rate"] = round(sum(r[p]["first_success_nodes"] is not None for r in runs)
                                               / max(len(runs), 1), 3)
            entry["median_nodes_to_success"] = float(np.median(firsts)) if firsts else None
            entry["median_over"] = len(firsts)
        verbs: dict[str, list[dict]] = {}
        for r in runs:
            verbs.setdefault(r.get("verb", ""), []).append(r[p])
        entry["per_verb"] = {}
        for v, rs in sorted(verbs.items()):
            e = {"success_rate": round(sum(x["success"] for x in rs) / len(rs), 3), "n": len(rs)}
            if p != "rnn":
                e["tree_success_rate"] = round(sum(x["first_success_nodes"] is not None for x in rs) / len(rs), 3)
            aucs = [x["tree_stop_auc"] for x in rs if x.get("tree_stop_auc") is not None]
            if aucs:
                e["tree_stop_auc"], e["tree_stop_auc_over"] = round(float(np.mean(aucs)), 3), len(aucs)
            entry["per_verb"][v] = e
        aucs = [r[p]["tree_stop_auc"] for r in runs if r[p].get("tree_stop_auc") is not None]
        if aucs:  # mean over the trees that hold both completing and other nodes
            entry["tree_stop_auc"], entry["tree_stop_auc_over"] = round(float(np.mean(aucs)), 3), len(aucs)
        out[p] = entry
    return out


def run_eval(experiment: str, planners: list[str], nodes: int | None, count: int, seed: int, workers: int = 1,
             models: dict | None = None, progress: bool = True, budgets: list[int] | None = None,
             results_dir: str | Path | None = None, backend: str = "local", ray_address: str | None = None,
             ompl_log: str | Path | None = None, seconds: float | None = None, columns: list[str] | None = None,
             keep_runs: bool = False) -> dict:
    """Every planner on the same `count` episodes per column. With `budgets`, each plan runs once
    at the largest and the success it would have had at every budget is recorded as well
    (`budget_curve` per column), the table's budget among them. With `results_dir`, each
    episode's outcome is written there as it finishes (atomically), and a rerun with the same
    settings reads the finished ones instead of planning them again: a killed run resumes.
    `backend`: where the episodes run (langrrt.parallel: "local", `workers` processes, or "ray");
    the result is the same. `ompl_log`: also write the runs as OMPL benchmark logs (ompl_log.py).
    `seconds`: a time budget for every plan beside the node budget, whichever comes first (each
    run records which, and each entry the share of runs the time ended, `stopped_by_seconds`, and
    the median nodes grown, `median_nodes`). `columns`: only these of the experiment's columns.
    `keep_runs`: the result also holds every episode's outcome, by column (`runs`: the planning
    seconds of each plan among them, which the summary leaves out: it is the same bytes on any
    machine)."""
    import time

    from tqdm import tqdm

    from ..parallel import check_backend, run_tasks

    check_backend(backend)
    if experiment not in EXPERIMENTS:
        raise ValueError(f"experiment: unknown experiment {experiment!r} (expected {', '.join(EXPERIMENTS)})")
    for p in planners:
        if p not in PLANNERS:
            raise ValueError(f"planners: unknown planner {p!r} (expected {', '.join(PLANNERS)})")
    spec = EXPERIMENTS[experiment]
    names = list(cast(dict, spec["columns"]))
    unknown = [c for c in columns or [] if c not in names]
    if unknown:
        raise ValueError(f"columns: {experiment} has no column {unknown[0]!r} (expected {', '.join(names)})")
    nodes = nodes or spec["nodes"]
    models = models or {}
    budgets = sorted(set(budgets) | {nodes}) if budgets else []
    if budgets and budgets[0] < 1:
        raise ValueError("budgets: node budgets must be at least 1")
    if budgets and spec.get("paraphrase"):
        raise ValueError("budgets: not for paraphrases (the path at each budget would need judging against the true tree)")
    if seconds is not None:
        from .. import _core

        seconds = _core.check_seconds(seconds)
        if budgets:  # the smaller budgets are read off one tree, which the clock may have cut short of them
            raise ValueError("budgets: not with seconds (a time budget stops trees short of the budgets they are read at)")
    para = bool(spec.get("paraphrase"))
    folder = None
    if results_dir is not None:
        # One folder per setting that changes an outcome; the models by the digest of their weights.
        from ..models.export import model_digest
        from ..planning.plan import default_model

        digests = {p: model_digest(models.get(p) or default_model(p))[:12] for p in planners if p in LEARNED}
        fields: dict = {"experiment": experiment, "nodes": nodes, "seed": seed, "plan_seed": EVAL_PLAN_SEED,
                        "budgets": budgets, "models": digests}
        if seconds is not None:  # (absent without one: the folders of runs without a time budget keep their names)
            fields["seconds"] = seconds
        setting = json.dumps(fields, sort_keys=True)
        import hashlib

        folder = Path(results_dir) / f"{experiment}-seed{seed}-{hashlib.sha256(setting.encode()).hexdigest()[:10]}"
        folder.mkdir(parents=True, exist_ok=True)
        write_atomic(folder / "setting.json", (setting + "\n").encode())
    results = {p: {} for p in planners}
    kept: dict = {}
    for column, split in spec["columns"].items():
        if columns is not None and column not in columns:
            continue
        runs: list[dict | None] = [None] * count
        todo = []
        for i in range(count):
            done = _load_done(folder, f"{column}-{i}")
            if done is not None and all(p in done for p in planners):
                runs[i] = done
            else:
                todo.append(i)
        bar = tqdm(total=count, initial=count - len(todo), desc=f"{experiment} {column}", disable=not progress, leave=False)
        jobs = [(split, seed, i, planners, nodes, models, budgets, para, seconds) for i in todo]

        def finished(k, r):
            runs[todo[k]] = r
            if folder is not None:
                write_atomic(folder / f"{column}-{todo[k]}.json", (json.dumps(r) + "\n").encode())
            bar.update()

        column_started = time.time()
        run_tasks(_job, jobs, finished, workers, backend, ray_address)
        bar.close()
        if ompl_log is not None:
            from .ompl_log import column_log, column_log_path

            text = column_log(experiment, column, split, runs, {p: NAMES[p] for p in planners}, nodes, seed,
                              EVAL_PLAN_SEED, column_started, time.time() - column_started, seconds)
            write_atomic(column_log_path(ompl_log, column, list(spec["columns"])), text.encode())
        if keep_runs:
            kept[column] = runs
        for p, entry in summarise_column(runs, planners).items():
            if seconds is not None:
                entry["stopped_by_seconds"] = round(sum(r[p].get("stopped_by") == "seconds" for r in runs) / len(runs), 3)
                entry["median_nodes"] = float(np.median([r[p].get("nodes", 0) for r in runs]))
            if budgets:
                entry["budget_curve"] = {"budgets": budgets, "success_rate": [
                    round(sum(r[p]["success_at"][k] for r in runs) / len(runs), 3) for k in range(len(budgets))]}
            results[p][column] = entry
        if para:
            rw = [r["paraphrase"] for r in runs]
            results.setdefault("_parse", {})[column] = {
                "parse_accuracy": round(sum(x["exact"] for x in rw) / len(rw), 3),
                "parse_equivalent": round(sum(x["equivalent"] for x in rw) / len(rw), 3),
                "parse_failed": round(sum(x["parsed"] is None for x in rw) / len(rw), 3), "n": len(rw),
                "examples": [{"text": x["text"], "parsed": x["parsed"]} for x in rw[:5]]}
    parse_stats = results.pop("_parse", None)
    out = {"experiment": experiment, "nodes": nodes, "seed": seed, "plan_seed": EVAL_PLAN_SEED, "results": results}
    named = {p: str(models[p]) for p in planners if p in LEARNED and models.get(p)}
    if named:  # a model other than the shipped one: the tables and figures name its folder (planner_name)
        out["models"] = named
    if seconds is not None:
        out["seconds"] = seconds
    if budgets:
        out["budgets"] = budgets
    if parse_stats:
        out["parse"] = parse_stats
    if folder is not None:
        out["results_dir"] = str(folder)
    if keep_runs:
        out["runs"] = kept
    return out


def planner_name(res: dict, planner: str) -> str:
    """How a result's tables and figures name a planner: as NAMES does, and where it ran a model
    other than the shipped one (langrrt eval --model, --bow-model), with that model's folder."""
    model = (res.get("models") or {}).get(planner)
    return f"{NAMES[planner]} ({model})" if model else NAMES[planner]


def budget_plot(res: dict, path: str) -> None:
    """Success against node budget (matplotlib): one panel per column, one line per planner, the
    95% Wilson interval as a band; from one run at the largest budget."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..render import save_figure

    columns = list(EXPERIMENTS[res["experiment"]]["columns"])
    fig, axes = plt.subplots(1, len(columns), figsize=(3.4 * len(columns), 3.2), sharey=True, squeeze=False)
    for ax, c in zip(axes[0], columns):
        for k, (p, cols) in enumerate(res["results"].items()):
            curve = cols[c]["budget_curve"]
            n = cols[c]["n"]
            rates = np.array(curve["success_rate"])
            lo, hi = zip(*(wilson(int(round(r * n)), n) for r in rates))
            ax.plot(curve["budgets"], rates, "o-", color=f"C{k}", label=planner_name(res, p), markersize=3)
            ax.fill_between(curve["budgets"], lo, hi, color=f"C{k}", alpha=0.15)
        ax.set_xscale("log")
        ax.set_xlabel("node budget")
        ax.set_title(c, fontsize=9)
        ax.set_ylim(0, 1)
    axes[0][0].set_ylabel("success rate")
    axes[0][-1].legend(fontsize=7, loc="upper left")
    n = next(iter(res["results"].values()))[columns[0]]["n"]
    fig.suptitle(f"{res['experiment']}: success against node budget, episode seed {res['seed']}, K = {n}", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def _paper_figure(paper: dict, planner: str, column: str) -> str:
    """The paper's figure for a cell, "-" for a planner the paper did not run (plain RRT)."""
    return f"{paper[planner][column]:.2f}" if planner in paper else "-"


def format_table(res: dict) -> str:
    """The success rates with their 95% intervals and the paper's figure, then how often the tree
    held a completing node and the median nodes to it."""
    columns = list(EXPERIMENTS[res["experiment"]]["columns"])
    paper = PAPER[res["experiment"]]
    n = {c: next(iter(res["results"].values()))[c]["n"] for c in columns}
    budget = f"{res['nodes']} nodes" + (f" or {res['seconds']:g} s, whichever first" if "seconds" in res else "")
    width = max([12] + [len(planner_name(res, p)) + 1 for p in res["results"]])  # a model's folder can be long
    lines = [f"{res['experiment']}: {budget}, episode seed {res['seed']}, plan seed {res['plan_seed']}, "
             f"n = {', '.join(f'{n[c]} ({c})' for c in columns)}",
             "success of the returned path [95% Wilson interval] (the paper's figure)",
             f"{'planner':<{width}s}" + "".join(f"{c:>28s}" for c in columns)]
    for p, cols in res["results"].items():
        cells = "".join(f"{cols[c]['success_rate']:.3f} [{cols[c]['ci95'][0]:.2f}, {cols[c]['ci95'][1]:.2f}] "
                        f"({_paper_figure(paper, p, c)})".rjust(28) for c in columns)
        lines.append(f"{planner_name(res, p):<{width}s}" + cells)
    lines.append("the tree holds a completing node / median nodes to the first (episodes Ours and RRT+Oracle both solve)")
    for p, cols in res["results"].items():
        if "tree_success_rate" not in cols[columns[0]]:
            continue
        cells = "".join((f"{cols[c]['tree_success_rate']:.3f} / " + (f"{cols[c]['median_nodes_to_success']:.0f}"
                         if cols[c]["median_nodes_to_success"] is not None else "-")).rjust(28) for c in columns)
        lines.append(f"{planner_name(res, p):<{width}s}" + cells)
    if "seconds" in res:
        lines.append(f"the share of plans the time budget ended ({res['seconds']:g} s before {res['nodes']} nodes)")
        for p, cols in res["results"].items():
            lines.append(f"{planner_name(res, p):<{width}s}" + "".join(f"{cols[c]['stopped_by_seconds']:.3f}".rjust(28) for c in columns))
    learned = [p for p, cols in res["results"].items() if "tree_stop_auc" in cols[columns[0]]]
    if learned:
        lines.append("how the stop probability ranks the tree's nodes: completing over the rest (AUC; 0.5 is chance)")
        for p in learned:
            cols = res["results"][p]
            lines.append(f"{planner_name(res, p):<{width}s}" + "".join(f"{cols[c].get('tree_stop_auc', float('nan')):.3f} "
                                                      f"(over {cols[c].get('tree_stop_auc_over', 0)})".rjust(28)
                                                      for c in columns))
    for c, st in (res.get("parse") or {}).items():
        lines.append(f"the rewordings ({c}): parsed back to the true tree {st['parse_accuracy']:.3f}, to one the oracle "
                     f"judges alike {st['parse_equivalent']:.3f}, not parsed {st['parse_failed']:.3f} (n = {st['n']}); "
                     "RRT+Oracle keeps the true tree")
    return "\n".join(lines)


def markdown_table(res: dict, command: str = "") -> str:
    """The experiment's table in Markdown, beside the paper's: the returned path's success with n
    and its 95% interval, how often the tree held a completing node, and (learned planners) how
    the stop probability ranks the tree's nodes."""
    columns = list(EXPERIMENTS[res["experiment"]]["columns"])
    paper = PAPER[res["experiment"]]
    head = "| planner | " + " | ".join(f"{c}: success [95% CI] (paper) | {c}: tree success" for c in columns) + " |"
    lines = [head, "|---|" + "---|---|" * len(columns)]
    for p, cols in res["results"].items():
        cells = []
        for c in columns:
            e = cols[c]
            cells.append(f"{e['success_rate']:.3f} [{e['ci95'][0]:.2f}, {e['ci95'][1]:.2f}] ({_paper_figure(paper, p, c)})")
            cells.append(f"{e['tree_success_rate']:.3f}" if "tree_success_rate" in e else "–")
        lines.append(f"| {planner_name(res, p)} | " + " | ".join(cells) + " |")
    n = next(iter(res["results"].values()))[columns[0]]["n"]
    notes = [f"K = {n} episodes per column, episode seed {res['seed']}, plan seed {res['plan_seed']}, "
             f"{res['nodes']} nodes" + (f"; `{command}`" if command else "") + "."]
    learned = [p for p, cols in res["results"].items() if "tree_stop_auc" in cols[columns[0]]]
    if learned:
        notes.append("Stop AUC within the tree (completing nodes ranked over the rest; 0.5 is chance): " + "; ".join(
            f"{planner_name(res, p)} " + ", ".join(f"{c} {res['results'][p][c]['tree_stop_auc']:.2f}" for c in columns
                                        if "tree_stop_auc" in res["results"][p][c]) for p in learned) + ".")
    for c, st in (res.get("parse") or {}).items():
        notes.append(f"Rewordings ({c}): {st['parse_accuracy']:.3f} parse back to the true tree, {st['parse_equivalent']:.3f} "
                     f"to one the oracle judges alike, {st['parse_failed']:.3f} do not parse.")
    return "\n".join(lines) + "\n\n" + " ".join(notes) + "\n"


#: Which experiments `--all` draws success-against-budget curves for (one run at the largest budget).
ALL_BUDGETS = {"concepts": [50, 100, 200, 500, 1000, 2000], "generalisation": [50, 100, 200, 500, 1000, 2000]}


#: The document `make tables` writes its tables into (between their markers), under --docs.
EXPERIMENTS_DOC = "experiments.md"


def run_all(count: int, seed: int, workers: int, models: dict, results_dir: str | Path, docs: str | Path,
            progress: bool = True, backend: str = "local", ray_address: str | None = None,
            experiments: list | None = None) -> dict:
    """Every experiment (or those named) with every planner: the JSON under results_dir, the bar
    charts and budget curves under docs/, and each experiment's table in docs/experiments.md
    between its markers (<!-- table:NAME --> ... <!-- /table:NAME -->; a missing marker pair is
    appended, a missing file written with every table). Writes under docs/ only. Resumes from
    results_dir."""
    docs = Path(docs)
    docs.mkdir(parents=True, exist_ok=True)
    doc = docs / EXPERIMENTS_DOC
    out = {}
    for name in experiments or EXPERIMENTS:
        budgets = ALL_BUDGETS.get(name)
        res = run_eval(name, list(TABLE_PLANNERS), None, count, seed, workers, models, progress, budgets, results_dir,
                       backend, ray_address)
        write_atomic(Path(results_dir) / f"{name}.json", (json.dumps(res, indent=1) + "\n").encode())
        bar_plot(res, str(docs / f"{name}.png"))
        if budgets:
            budget_plot(res, str(docs / f"{name}-budget.png"))
        command = f"langrrt eval --experiment {name} --count {count} --seed {seed}" + (
            f" --budgets {','.join(map(str, budgets))}" if budgets else "")
        replace_marked(doc, f"table:{name}", markdown_table(res, command),
                       heading=f"## {name}\n\n![{name}]({name}.png)\n")
        out[name] = res
    return out


def marked(text: str, marker: str) -> str | None:
    """What stands between <!-- marker --> and <!-- /marker --> in `text` (None if not both)."""
    start, end = f"<!-- {marker} -->", f"<!-- /{marker} -->"
    a, b = text.find(start), text.find(end)
    return None if a < 0 or b < a else text[a + len(start):b].strip("\n") + "\n"


def replace_marked(path: Path, marker: str, text: str, heading: str = "") -> None:
    """Puts `text` between <!-- marker --> and <!-- /marker --> in the file, atomically; where the
    pair is missing, appends it (after `heading`), and where the file is, writes it."""
    s = path.read_text() if path.exists() else "# Experiments\n\nThe tables of `make tables`.\n"
    start, end = f"<!-- {marker} -->", f"<!-- /{marker} -->"
    a, b = s.find(start), s.find(end)
    if a < 0 or b < a:
        s = s.rstrip("\n") + "\n\n" + heading + f"\n{start}\n{end}\n"
        a, b = s.find(start), s.find(end)
    write_atomic(path, (s[:a + len(start)] + "\n" + text + s[b:]).encode())


def bar_plot(res: dict, path: str) -> None:
    """A bar chart PNG (matplotlib): one group per column, one bar per planner with its 95%
    Wilson interval as a whisker, the paper's figure as a marker."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..render import save_figure

    columns = list(EXPERIMENTS[res["experiment"]]["columns"])
    planners = list(res["results"])
    width = 0.8 / len(planners)
    fig, ax = plt.subplots(figsize=(max(4.8, 1.6 + 1.5 * len(columns)), 3.6))
    for k, p in enumerate(planners):
        xs = np.arange(len(columns)) + (k - (len(planners) - 1) / 2) * width
        cols = [res["results"][p][c] for c in columns]
        rate = np.array([c["success_rate"] for c in cols])
        err = np.array([[r - c["ci95"][0], c["ci95"][1] - r] for r, c in zip(rate, cols)]).T
        ax.bar(xs, rate, width * 0.92, yerr=err, capsize=3, label=planner_name(res, p), color=f"C{k}")
        if p in PAPER[res["experiment"]]:  # plain RRT has no figure in the paper
            ax.plot(xs, [PAPER[res["experiment"]][p][c] for c in columns], "k_", markersize=12, markeredgewidth=2,
                    label="the paper" if k == 0 else None)
    n = next(iter(res["results"].values()))[columns[0]]["n"]
    ax.set_xticks(np.arange(len(columns)), columns)
    ax.set_xlabel("episode split")
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1)
    ax.set_title(f"{res['experiment']}: {res['nodes']} nodes, episode seed {res['seed']}, K = {n}", fontsize=10)
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    fig.tight_layout()
    save_figure(fig, path)
