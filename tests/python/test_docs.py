"""The documents cannot drift from the code: the README's and docs/usage.md's commands run and
print what they show, the README's results table is docs/experiments.md's, every "DESIGN §N" in
the code names a section of docs/design.md, every link between the documents resolves, and
`make tables` writes under docs/ only.

A `sh` block's lines `$ COMMAND` are commands (a trailing backslash continues one); each must exit
0, or the status its `# exit N` comment names, and one that fails must say so in one line on
stderr, print nothing and write nothing. The lines after a command are what it prints: where the block is marked
`<!-- output checked -->` they must equal its stdout, line for line (`…` stands for any text). A
block marked `<!-- not run: WHY -->` is not run. `python` blocks run as scripts. Each document's
blocks run in order in a fresh folder that sees the repository's export/ and tests/ (as the
repository root does), so a later block may read what an earlier one wrote.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RUN_DOCS = ["README.md", "docs/usage.md"]
BLOCK = re.compile(r"(?:<!-- (output checked|not run: [^>]*?) -->\n)?```(sh|python)\n(.*?)\n```", re.S)
EXIT = re.compile(r"\s+# exit (\d+)$")


def blocks(text: str) -> list[dict]:
    """Each sh or python block: its line, marker, language and body."""
    return [{"line": text[:m.start()].count("\n") + 1, "marker": m.group(1) or "", "lang": m.group(2),
             "body": m.group(3)} for m in BLOCK.finditer(text)]


def commands(body: str) -> list[tuple[str, int, list[str]]]:
    """(command, expected exit status, the output lines shown after it) for each `$ ` line."""
    out: list[list] = []
    lines = body.split("\n")
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            cmd = line[2:]
            while cmd.endswith("\\") and i + 1 < len(lines):
                i += 1
                cmd = cmd[:-1] + " " + lines[i].strip()
            m = EXIT.search(cmd)
            out.append([cmd[:m.start()] if m else cmd, int(m.group(1)) if m else 0, []])
        elif out:
            out[-1][2].append(line)
        i += 1
    return [(c, e, shown) for c, e, shown in out]


def matches(shown: list[str], printed: list[str]) -> bool:
    if len(shown) != len(printed):
        return False
    return all(re.fullmatch(".*".join(map(re.escape, want.split("…"))), got) for want, got in zip(shown, printed))


def test_the_block_grammar_reads_commands_outputs_and_markers():
    text = ("<!-- output checked -->\n```sh\n$ a --x \\\n    --y\nprinted … here\n$ b  # exit 2\n```\n\n"
            "<!-- not run: slow -->\n```sh\n$ c\n```\n```python\nprint(1)\n```\n")
    got = blocks(text)
    assert [(b["marker"], b["lang"]) for b in got] == [("output checked", "sh"), ("not run: slow", "sh"), ("", "python")]
    assert commands(got[0]["body"]) == [("a --x  --y", 0, ["printed … here"]), ("b", 2, [])]
    assert matches(["printed … here"], ["printed 0.3 s here"]) and not matches(["printed … here"], ["printed"])
    assert not matches(["a"], ["a", "b"])


@pytest.fixture(scope="module")
def env():
    e = dict(os.environ)
    e["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{e.get('PATH', '')}"
    e["OMP_NUM_THREADS"] = "1"
    e.pop("LANGRRT_MODEL_DIR", None)
    return e


@pytest.mark.parametrize("doc", RUN_DOCS)
def test_every_command_shown_runs_and_prints_what_the_document_shows(doc, env, tmp_path):
    for name in ("export", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    found = blocks((ROOT / doc).read_text())
    ran = 0
    for b in found:
        where = f"{doc}:{b['line']}"
        if b["marker"].startswith("not run"):
            assert b["marker"].removeprefix("not run:").strip(), f"{where}: a not-run block says why"
            continue
        if b["lang"] == "python":
            r = subprocess.run([sys.executable, "-c", b["body"]], cwd=tmp_path, env=env, capture_output=True,
                               text=True, timeout=600)
            assert r.returncode == 0, f"{where}: the python block fails:\n{r.stderr[-2000:]}"
            ran += 1
            continue
        cmds = commands(b["body"])
        assert cmds, f"{where}: an sh block with no `$ ` command"
        for cmd, status, shown in cmds:
            before = sorted(tmp_path.rglob("*"))
            r = subprocess.run(["bash", "-c", cmd], cwd=tmp_path, env=env, capture_output=True, text=True,
                               timeout=600)
            assert r.returncode == status, f"{where}: `{cmd}` exited {r.returncode}, not {status}:\n{r.stderr[-2000:]}"
            if status:
                lines = r.stderr.strip().splitlines()
                assert len(lines) == 1 and lines[0].startswith("error: ") and r.stdout == "", \
                    f"{where}: `{cmd}` fails without one clear line: {r.stderr!r}"
                assert sorted(tmp_path.rglob("*")) == before, f"{where}: `{cmd}` failed and wrote something"
            if b["marker"] == "output checked":
                printed = r.stdout.rstrip("\n").split("\n") if r.stdout.strip() else []
                assert matches(shown, printed), f"{where}: `{cmd}` printed\n{r.stdout}\nnot what is shown:\n" + \
                    "\n".join(shown)
            ran += 1
    assert ran >= 5, f"{doc}: only {ran} commands run"


#: The project's own words, which a newcomer's first screen does without (issue 47).
JARGON = ("five_six", "patient phrase", "peak head", "floor", "ceiling", "the default before")


def test_the_readme_is_a_front_door_in_a_newcomers_order():
    text = (ROOT / "README.md").read_text()
    lines = text.split("\n")
    assert len(lines) <= 300
    assert lines[3:5] == ["make demo    # set everything up, then run the main job on the bundled defaults",
                          "make test    # set everything up, then run the tests (pytest + ctest)"]
    first_screen = "\n".join(lines[:60])
    assert "|---" not in first_screen, "a results table on the README's first screen"
    assert not [w for w in JARGON if w.lower() in first_screen.lower()], "jargon on the README's first screen"
    heads = [h for h in lines if h.startswith("## ")]
    assert heads[0] == "## Your own command" and heads.index("## How good it is") > heads.index("## A five-minute tour")
    assert "<!-- copy:table:concepts -->" in text and "(paper)" in text


def test_the_readmes_results_table_is_the_one_make_tables_writes_into_docs():
    from langrrt.evaluation.tables import marked

    readme = marked((ROOT / "README.md").read_text(), "copy:table:concepts")
    docs = marked((ROOT / "docs" / "experiments.md").read_text(), "table:concepts")
    assert readme is not None and docs is not None and "RRT+Oracle" in docs
    assert readme == docs, "README.md's concepts table differs from docs/experiments.md's: copy it across"


def _design_sections() -> set[int]:
    return {int(n) for n in re.findall(r"^## (\d+)\. ", (ROOT / "docs" / "design.md").read_text(), re.M)}


def test_every_design_section_the_code_cites_is_in_docs_design():
    sections = _design_sections()
    assert sections == set(range(1, 9))
    cited: dict[int, list[str]] = {}
    files = [p for d in ("cpp", "python", "tests", "benchmarks") for p in (ROOT / d).rglob("*")
             if p.suffix in (".py", ".cpp", ".h", ".sh")] + [ROOT / "Makefile", ROOT / "CMakeLists.txt"]
    for path in files:
        for group in re.findall(r"DESIGN((?:\s*§\d+,?)+)", path.read_text(errors="replace")):
            for n in re.findall(r"§(\d+)", group):
                cited.setdefault(int(n), []).append(str(path.relative_to(ROOT)))
    assert cited, "no DESIGN citations found: the pattern is wrong"
    missing = {n: where for n, where in cited.items() if n not in sections}
    assert not missing, f"cited but not in docs/design.md: {missing}"


def _anchors(path: Path) -> set[str]:
    text = path.read_text()
    heads = re.findall(r"^#+ (.+)$", re.sub(r"```.*?```", "", text, flags=re.S), re.M)
    slugs = {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}
    return slugs | set(re.findall(r'<a id="([^"]+)"></a>', text))


def test_every_link_between_the_documents_resolves():
    docs = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    broken = []
    for doc in docs:
        text = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):
                continue
            file, _, anchor = target.partition("#")
            path = (doc.parent / file).resolve() if file else doc
            if not path.exists():
                broken.append(f"{doc.name}: {target} (no such file)")
            elif anchor and path.suffix == ".md" and anchor not in _anchors(path):
                broken.append(f"{doc.name}: {target} (no such section)")
    assert not broken, broken


def test_replace_marked_rewrites_between_the_markers_and_appends_what_is_missing(tmp_path):
    from langrrt.evaluation.tables import marked, replace_marked

    doc = tmp_path / "experiments.md"
    doc.write_text("# E\n\nbefore\n<!-- table:a -->\nold\n<!-- /table:a -->\nafter\n")
    replace_marked(doc, "table:a", "new\n")
    replace_marked(doc, "table:b", "second\n", heading="## b\n")
    text = doc.read_text()
    assert marked(text, "table:a") == "new\n" and marked(text, "table:b") == "second\n"
    assert text.startswith("# E\n\nbefore\n<!-- table:a -->\nnew\n<!-- /table:a -->\nafter\n") and "## b" in text
    fresh = tmp_path / "new" / "experiments.md"
    fresh.parent.mkdir()
    replace_marked(fresh, "table:a", "x\n")
    assert marked(fresh.read_text(), "table:a") == "x\n"


def test_make_tables_writes_under_docs_only(tmp_path, monkeypatch):
    """run_all on tiny runs (one episode a column, RRT+Oracle alone): the figures and
    experiments.md's tables land under --docs, the JSON under --results, and nothing else is
    written, the README least of all."""
    from langrrt.evaluation import tables

    real = tables.run_eval

    def tiny(name, planners, nodes, count, seed, workers, models, progress, budgets, results_dir, *rest):
        return real(name, ["oracle"], 60, 1, seed, 1, models, False, [20, 60] if budgets else None, results_dir)

    monkeypatch.setattr(tables, "run_eval", tiny)
    monkeypatch.chdir(tmp_path)
    readme = (ROOT / "README.md").read_bytes()
    docs, results = tmp_path / "docs", tmp_path / "results"
    tables.run_all(1, 7000, 1, {}, results, docs, progress=False)
    text = (docs / "experiments.md").read_text()
    for name in tables.EXPERIMENTS:
        assert "RRT+Oracle" in tables.marked(text, f"table:{name}"), name
        assert (docs / f"{name}.png").exists() and (results / f"{name}.json").exists()
    written = {p.relative_to(tmp_path).parts[0] for p in tmp_path.rglob("*") if p.is_file()}
    assert written == {"docs", "results"}
    assert (ROOT / "README.md").read_bytes() == readme
