"""The grounding tables (docs/models.md, docs/notes.md) from `langrrt diagnose --episodes DIR --json` outputs.

    python benchmarks/grounding_table.py "shipped=out/diag-default-test-2.json" "leaves=out/diag-leaves-test-2.json"
    python benchmarks/grounding_table.py --reach "shipped=..." "ceiling=..."

One row per model: object accuracy at the episodes' start states per word class (chance in the
header), closed-loop reach over all verbs and per verb, and the stop probability at reach. With
`--reach` (issue: driving): per verb, the closed-loop reach, then the reach over the episodes
whose clause root's map peaks on the patient at the start and how many those are.
"""

from __future__ import annotations

import json
import sys

CLASSES = ("patient_phrase", "clause_root", "noun", "colour", "size", "relation")
VERBS = ("approach", "touch", "leave", "push", "grab", "carry", "open")


def table(named: list[tuple[str, dict]]) -> str:
    starts = [(n, d["start"]) for n, d in named]
    classes = [c for c in CLASSES if any(c in s["object_accuracy"] for _, s in starts)]
    chance = {c: next(s["object_chance"][c] for _, s in starts if c in s["object_chance"]) for c in classes}
    head = (["model"] + [f"{c.replace('_', ' ')} (chance {chance[c]:.2f})" for c in classes] + ["reach, all"]
            + list(VERBS) + ["stop at reach"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, s in starts:
        reach = s["closed_loop_reach"]
        cells = [name] + [f"{s['object_accuracy'][c]:.2f}" if c in s["object_accuracy"] else "" for c in classes]
        cells += [f"{reach['all']:.2f}"] + [f"{reach['per_verb'].get(v, float('nan')):.2f}" for v in VERBS]
        cells += [f"{s['stop_at_reach']['mean']:.2f}" if s["stop_at_reach"]["mean"] is not None else ""]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def reach_table(named: list[tuple[str, dict]]) -> str:
    head = ["model", "reach, all", "on target, all"] + [f"{v}: reach / on target (n)" for v in VERBS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    fmt = lambda x: "–" if x is None else f"{x:.2f}"  # noqa: E731
    for name, d in named:
        s = d["start"]
        reach, on = s["closed_loop_reach"], s["closed_loop_reach_on_target"]
        cells = [name, fmt(reach["all"]), f"{fmt(on['all'])} ({on['episodes']})"]
        for v in VERBS:
            cells.append(f"{fmt(reach['per_verb'].get(v))} / {fmt(on['per_verb'].get(v))} "
                         f"({on['episodes_per_verb'].get(v, 0)})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    reach = "--reach" in argv
    argv = [a for a in argv if a != "--reach"]
    named = []
    for arg in argv:
        name, _, path = arg.partition("=")
        with open(path) as f:
            named.append((name, json.load(f)))
    print(reach_table(named) if reach else table(named))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
