"""The import graph of stresscorr.samples has no cycle, and the child script imports nothing of ours.

Every ``from .x import`` counts, also inside functions: a deferred import only hides a cycle.
Imports under ``if TYPE_CHECKING:`` (annotations only) do not count.
"""

import ast
from pathlib import Path

import stresscorr.samples

PACKAGE = Path(stresscorr.samples.__file__).parent


def _imports(path: Path) -> tuple[set[str], set[str]]:
    """(sibling modules imported, absolute modules imported) outside ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text())
    hidden = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            hidden.update(id(sub) for stmt in node.body for sub in ast.walk(stmt))
    siblings, absolute = set(), set()
    for node in ast.walk(tree):
        if id(node) in hidden:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level == 0:
                absolute.add(node.module)
            elif node.level == 1 and node.module:
                siblings.add(node.module.split(".")[0])
            elif node.level == 1:
                siblings.update(alias.name for alias in node.names)
            else:
                absolute.add("stresscorr." + (node.module or ""))
        elif isinstance(node, ast.Import):
            absolute.update(alias.name for alias in node.names)
    return siblings, absolute


def _graph() -> dict[str, set[str]]:
    modules = {p.stem for p in PACKAGE.glob("*.py")}
    return {p.stem: _imports(p)[0] & modules for p in PACKAGE.glob("*.py") if p.stem != "__init__"}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_import_cycle_in_samples():
    graph = _graph()
    assert {"driver", "jamming", "process", "systems"} <= set(graph)
    assert _cycle(graph) is None, f"import cycle: {' -> '.join(_cycle(graph))}"
    # the launcher every LAMMPS run goes through lives below the driver
    assert "process" in graph["jamming"] and "driver" not in graph["jamming"]


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_runner_imports_nothing_from_the_package():
    siblings, absolute = _imports(PACKAGE / "runner.py")
    assert not siblings
    assert not any(m.split(".")[0] == "stresscorr" for m in absolute if m)
