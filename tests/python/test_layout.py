"""The package's layout: no import cycle between its modules, counting the imports made inside
functions too (a lazy import hides a cycle at run time, not from a reader)."""

import ast
from pathlib import Path

import langrrt

PACKAGE = Path(langrrt.__file__).resolve().parent


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = ("langrrt",) + path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


#: The compiled extensions: modules of the package that import nothing of it.
EXTENSIONS = ("langrrt._core", "langrrt._torch")


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports anywhere in its text."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in list(modules) + list(EXTENSIONS)}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[:len(package.split(".")) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                # `from pkg import sub` imports the submodule; `from mod import name`, the module.
                subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in graph]
                targets = subs if len(subs) == len(node.names) else subs + [mod]
            for t in targets:
                if t in graph and t != name:
                    graph[name].add(t)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as a list of modules (first == last), or None."""
    colour, stack = {}, []

    def visit(m):
        colour[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if colour.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in colour:
                found = visit(n)
                if found:
                    return found
        stack.pop()
        colour[m] = 2
        return None

    for m in sorted(graph):
        if m not in colour:
            found = visit(m)
            if found:
                return found
    return None


def test_the_package_has_no_import_cycle():
    graph = import_graph()
    assert "langrrt.models.network" in graph["langrrt.models.cache"]  # the walk sees imports
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def test_the_cycle_finder_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_the_stages_do_not_reach_back():
    """Episodes know nothing of models, planning or evaluation; models nothing of evaluation."""
    graph = import_graph()
    for module, deps in graph.items():
        if module.startswith("langrrt.episodes"):
            assert not {d for d in deps if d.startswith(("langrrt.models", "langrrt.planning", "langrrt.evaluation"))}, module
        if module.startswith("langrrt.models"):
            assert not {d for d in deps if d.startswith("langrrt.evaluation")}, module
