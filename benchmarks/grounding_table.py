"""The grounding tables (docs/models.md, docs/notes.md) from `langrrt diagnose --episodes DIR --json` outputs.

    python benchmarks/grounding_table.py "shipped=out/diag-default-test-2.json" "leaves=out/diag-leaves-test-2.json"

One row per model: object accuracy at the episodes' start states per word class (chance in the
header), closed-loop reach over all verbs and per verb, and the stop probability at reach.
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


def main(argv: list[str]) -> int:
    named = []
    for arg in argv:
        name, _, path = arg.partition("=")
        with open(path) as f:
            named.append((name, json.load(f)))
    print(table(named))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
