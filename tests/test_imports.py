"""The import graph of the whole package ``stresscorr`` has no cycle, and no module imports
from the package top.

The graph is read from the source with :mod:`ast`, nothing is imported. Its nodes are module
names (``stresscorr.samples.config``; a package is its ``__init__``: ``stresscorr.samples``).
An arrow ``a -> b`` is any import of ``b`` in ``a``:

* every import counts, also inside a function: a deferred import only hides a cycle; imports
  under ``if TYPE_CHECKING:`` (annotations only, never run) do not;
* relative imports are resolved against the importing module's package;
* ``from P import x`` is an arrow to the submodule ``P.x`` when ``x`` is one, else to ``P``
  (the names a package's ``__init__`` defines or re-exports);
* importing ``P.x`` is an arrow to ``P.x`` only: the parent packages that Python runs first are
  not arrows, or every module would sit in a circle with ``stresscorr/__init__.py``.

The package top (``stresscorr/__init__.py``) is the public face for users: it imports the
modules it re-exports, so a module that takes a name from it (``from .. import __version__``)
closes a loop through everything the top pulls in. The version lives in the leaf
``stresscorr._version``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "src"
TOP = "stresscorr"


# ---------------------------------------------------------------------- reading the graph
def _modules(source: Path = SOURCE, top: str = TOP) -> dict[str, Path]:
    """Module name -> file of every module of the package ``top`` under ``source``."""
    out = {}
    for path in sorted((source / top).rglob("*.py")):
        parts = list(path.relative_to(source).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _is_package(name: str, modules: dict[str, Path]) -> bool:
    return modules[name].name == "__init__.py"


def _type_checking_only(tree: ast.AST) -> set[int]:
    """Ids of the nodes under ``if TYPE_CHECKING:`` (its ``else`` runs, so it counts)."""
    hidden: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else test.attr if isinstance(test, ast.Attribute) else None
            if name == "TYPE_CHECKING":
                hidden.update(id(sub) for stmt in node.body for sub in ast.walk(stmt))
    return hidden


def _known(name: str, modules: dict[str, Path]) -> str | None:
    """The longest prefix of the dotted ``name`` that is a module of ours (None: not ours)."""
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in modules:
            return candidate
        parts.pop()
    return None


def _imports(name: str, modules: dict[str, Path]) -> list[tuple[str, int, str]]:
    """``(imported module, line, statement)`` for every import of ours in module ``name``."""
    tree = ast.parse(modules[name].read_text(), filename=str(modules[name]))
    hidden = _type_checking_only(tree)
    package = name if _is_package(name, modules) else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if id(node) in hidden:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                if (target := _known(alias.name, modules)) is not None:
                    out.append((target, node.lineno, ast.unparse(node)))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if (target := _known(source, modules)) is None:
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                hit = sub if target == source and sub in modules else target
                out.append((hit, node.lineno, ast.unparse(node)))
    return out


def import_graph(source: Path = SOURCE, top: str = TOP) -> dict[str, set[str]]:
    """Module -> the modules of ours it imports (see the module docstring for what counts)."""
    modules = _modules(source, top)
    return {name: {t for t, _, _ in _imports(name, modules)} - {name} for name in modules}


# ---------------------------------------------------------------------- finding the cycles
def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """The sets of modules that import each other in a loop (each sorted; the list sorted).

    Tarjan's algorithm, iterative. A module that imports itself is a component of one.
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []

    def enter(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)

    for root in sorted(graph):
        if root in index:
            continue
        enter(root)
        work = [(root, iter(sorted(graph.get(root, ()))))]
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    enter(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    component = []
                    while not component or component[-1] != node:
                        component.append(stack.pop())
                        on_stack.discard(component[-1])
                    if len(component) > 1 or node in graph.get(node, ()):
                        components.append(sorted(component))
    return sorted(components)


def shortest_loop(graph: dict[str, set[str]], component: list[str]) -> list[str]:
    """The shortest closed path ``[a, ..., a]`` through the component's first module ``a``
    (breadth-first, inside the component)."""
    members, start = set(component), component[0]
    previous: dict[str, str] = {}
    frontier = [start]
    while start not in previous:  # a component's first module lies on a loop: it is reached
        reached = []
        for node in frontier:
            for child in sorted(graph.get(node, ())):
                if child in members and child not in previous:
                    previous[child] = node
                    reached.append(child)
        frontier = reached
    path = [start]
    while (node := previous[path[-1]]) != start:
        path.append(node)
    return [start, *reversed(path[1:]), start]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One closed path per loop-forming component: its shortest loop through its first module."""
    return [shortest_loop(graph, component) for component in strongly_connected(graph)]


def _describe(component: list[str], graph: dict[str, set[str]]) -> str:
    """The component's modules, its shortest loop, and the import statements that make it."""
    modules = _modules()
    loop = shortest_loop(graph, component)
    lines = [f"{len(component)} modules: {', '.join(component)}", "  loop: " + " -> ".join(loop)]
    for a, b in zip(loop, loop[1:]):
        seen = sorted({(line, statement) for target, line, statement in _imports(a, modules) if target == b})
        lines += [f"    {modules[a].relative_to(ROOT)}:{line}: {statement}" for line, statement in seen]
    return "\n".join(lines)


# ---------------------------------------------------------------------- the checks
@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph()


def test_the_graph_is_read_from_the_whole_package(graph):
    assert {"stresscorr", "stresscorr.cli", "stresscorr.io", "stresscorr.theory", "stresscorr.samples",
            "stresscorr.samples.config", "stresscorr.samples.registry", "stresscorr._version"} <= set(graph)
    # relative, absolute, function-level and `from . import submodule` imports are all arrows
    assert "stresscorr.samples.runner" in graph["stresscorr.samples.process"]  # from . import runner
    assert "stresscorr.api" in graph["stresscorr"]  # inside __getattr__
    assert "stresscorr.io.errors" in graph["stresscorr.samples.driver"]  # from ..io.errors
    assert "stresscorr.samples.thermal" in graph["stresscorr.samples.driver"]  # inside a function


def test_no_import_cycle(graph):
    found = strongly_connected(graph)
    assert not found, "import cycle(s):\n" + "\n".join(_describe(c, graph) for c in found)


def test_no_module_imports_from_the_package_top():
    modules = _modules()
    offenders = [
        f"{modules[name].relative_to(ROOT)}:{line}: {statement}"
        for name in modules
        for target, line, statement in _imports(name, modules)
        if target == TOP and name != TOP
    ]
    assert not offenders, "imports from the package top (take the name from its own module):\n" + "\n".join(offenders)


def test_no_import_cycle_in_samples(graph):
    # the simulation side on its own: the config below every strategy that takes it
    samples = {name: {t for t in targets if t.startswith("stresscorr.samples.")}
               for name, targets in graph.items() if name.startswith("stresscorr.samples.")}
    assert {"stresscorr.samples.driver", "stresscorr.samples.jamming", "stresscorr.samples.process",
            "stresscorr.samples.systems"} <= set(samples)
    found = strongly_connected(samples)
    assert not found, "import cycle(s):\n" + "\n".join(_describe(c, graph) for c in found)
    # the strategies import the config (not only for annotations), and the config no strategy
    for strategy in ("systems", "preparations", "jamming", "packings", "walled", "process"):
        assert "stresscorr.samples.config" in samples[f"stresscorr.samples.{strategy}"], strategy
    assert samples["stresscorr.samples.config"] <= {"stresscorr.samples.areas", "stresscorr.samples.registry",
                                                    "stresscorr.samples.space"}


def test_the_launcher_lives_below_the_driver(graph):
    # every LAMMPS run goes through samples.process, which must not need the driver
    jamming = graph["stresscorr.samples.jamming"]
    assert "stresscorr.samples.process" in jamming and "stresscorr.samples.driver" not in jamming


def test_runner_imports_nothing_from_the_package():
    # the child's script runs under a bare interpreter, without the package on its path
    tree = ast.parse((SOURCE / TOP / "samples" / "runner.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert node.level == 0 and (node.module or "").split(".")[0] != TOP, ast.unparse(node)
        elif isinstance(node, ast.Import):
            assert all(alias.name.split(".")[0] != TOP for alias in node.names), ast.unparse(node)


def test_the_version_has_one_home_that_agrees_with_pyproject():
    import stresscorr
    from stresscorr._version import __version__

    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert __version__ == pyproject["project"]["version"] == "0.1.0"
    assert stresscorr.__version__ is __version__
    assert import_graph()["stresscorr._version"] == set()  # a leaf


# ---------------------------------------------------------------------- the checker itself
def test_the_cycle_finder_finds_cycles():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
    assert cycles({"a": {"a"}}) == [["a", "a"]]
    two = cycles({"a": {"b"}, "b": {"a", "c"}, "c": {"d"}, "d": {"c"}, "e": {"a"}})
    assert two == [["a", "b", "a"], ["c", "d", "c"]]
    # the shortest loop through the component's first module
    assert cycles({"a": {"b", "c"}, "b": {"c"}, "c": {"a"}}) == [["a", "c", "a"]]


def test_the_graph_reader_resolves_imports(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    files = {
        "__init__.py": "from .a import A\n",
        "a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import b\nA = 1\n",
        "b.py": "def f():\n    from .sub import c, NAME\n",
        "sub/__init__.py": "NAME = 1\n",
        "sub/c.py": "import pkg.a\nfrom .. import A\nfrom ..sub.d import x\n",
        "sub/d.py": "import numpy\nx = 1\n",
    }
    for name, text in files.items():
        (pkg / name).write_text(text)
    graph = import_graph(tmp_path, "pkg")
    assert graph == {
        "pkg": {"pkg.a"},
        "pkg.a": set(),  # under TYPE_CHECKING
        "pkg.b": {"pkg.sub.c", "pkg.sub"},  # a submodule, and a name of the package
        "pkg.sub": set(),
        "pkg.sub.c": {"pkg.a", "pkg", "pkg.sub.d"},
        "pkg.sub.d": set(),
    }
    assert cycles(graph) == []
    (pkg / "a.py").write_text("from .b import f\n")
    (pkg / "b.py").write_text("def f():\n    from .sub import c\n")
    assert cycles(import_graph(tmp_path, "pkg")) == [["pkg", "pkg.a", "pkg.b", "pkg.sub.c", "pkg"]]


def test_a_cycle_put_into_a_copy_of_the_package_is_found(tmp_path):
    """The check is not vacuous on the real graph: the loop pipeline <-> pipeline3d that the one-stack
    change removed (pipeline3d took the shared stages from pipeline, pipeline handed 3D samples to it
    inside a function), put back into a copy of the package, is found and is the only one."""
    import shutil

    shutil.copytree(SOURCE / TOP, tmp_path / TOP, ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / TOP / "pipeline3d.py").write_text("from .pipeline import finish_run\n")
    with open(tmp_path / TOP / "pipeline.py", "a") as fh:
        fh.write("\n\ndef _dispatch():\n    from .pipeline3d import finish_run\n")
    graph = import_graph(tmp_path, TOP)
    assert strongly_connected(graph) == [["stresscorr.pipeline", "stresscorr.pipeline3d"]]
    assert cycles(graph) == [["stresscorr.pipeline", "stresscorr.pipeline3d", "stresscorr.pipeline"]]
    assert strongly_connected(import_graph()) == []  # the package itself, unchanged
