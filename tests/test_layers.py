"""The package's import graph runs one way: no circles, and the library never
imports the paper's reproduction (issue 19).

Regression: claims and report imported the runner (``Results`` lived there)
that imported them, and experiments and parallel imported each other through
function-local imports. The graph is built from the sources with ``ast``, so
that an import inside a function or under ``TYPE_CHECKING`` counts too; the
checks run on the real package and on a synthetic one that holds a circle and
an arrow from the library up to the paper, which they must find.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pfpendulum

# The sources as committed (the installed copy is the same files, but the
# README and docs are only in the repository).
ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "python" / "pfpendulum"
APPLICATION = ("pfpendulum.paper", "pfpendulum.cli", "pfpendulum.__main__")
"""The modules that may import the paper: the paper itself and the command."""


def module_names(root: Path, package: str) -> dict[str, Path]:
    """Every module of the package under ``root``: its dotted name -> its file
    (the compiled core's stubs, ``_core.pyi``, for the core: it imports nothing
    of the package)."""
    out = {}
    for path in sorted([*root.rglob("*.py"), *root.rglob("*.pyi")]):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join([package, *parts])] = path
    return out


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """module -> the package's modules it imports, anywhere in its source.

    ``from X import name`` is an arrow to ``X.name`` when that is a module, else
    to ``X`` (whose namespace then must be complete when the line runs)."""
    modules = module_names(root, package)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        here = name if is_package else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = here.split(".")
                    anchor = anchor[: len(anchor) - (node.level - 1)]
                    base = ".".join([*anchor, *([base] if base else [])])
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.append(sub if sub in modules else base)
            for target in targets:
                # `import a.b.c` runs a, a.b and a.b.c: the deepest module is the arrow.
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The circles of the graph (one path for each strongly connected component
    of more than one module), by Tarjan's algorithm."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def arrows_up(graph: dict[str, set[str]], top: str, allowed: tuple[str, ...]) -> list[str]:
    """The arrows into ``top`` (a subpackage) from modules outside ``allowed``."""

    def inside(name: str, prefix: str) -> bool:
        return name == prefix or name.startswith(prefix + ".")

    return sorted(
        f"{m} -> {t}"
        for m, targets in graph.items()
        if not any(inside(m, a) for a in allowed)
        for t in targets
        if inside(t, top)
    )


def test_the_package_has_no_import_circle():
    graph = import_graph(PACKAGE, "pfpendulum")
    assert {"pfpendulum.paper.report", "pfpendulum._sweep.chunks"} <= set(graph)
    assert "pfpendulum.paper.results" in graph["pfpendulum.paper.report"]
    assert cycles(graph) == []


def test_no_library_module_imports_the_paper():
    graph = import_graph(PACKAGE, "pfpendulum")
    assert arrows_up(graph, "pfpendulum.paper", APPLICATION) == []
    # The command is the paper's other entry point.
    assert "pfpendulum.paper" in graph["pfpendulum.cli"]


def test_the_checks_find_a_circle_and_an_arrow_up(tmp_path):
    """A synthetic package as the real one was: the runner defines Results and
    imports the report, which imports Results from the runner inside a
    function; a library module imports the paper."""
    root = tmp_path / "pkg"
    (root / "paper").mkdir(parents=True)
    files = {
        "__init__.py": "from ._lib import x\n",
        "_lib.py": "def x():\n    from .paper.runner import Results\n    return Results\n",
        "paper/__init__.py": "",
        "paper/runner.py": "from . import report\n\nclass Results: ...\n",
        "paper/report.py": (
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .runner import Results\n"
        ),
    }
    for name, text in files.items():
        (root / name).write_text(text, encoding="utf-8")
    graph = import_graph(root, "pkg")
    assert cycles(graph) == [["pkg.paper.report", "pkg.paper.runner"]]
    assert arrows_up(graph, "pkg.paper", ("pkg.paper",)) == ["pkg._lib -> pkg.paper.runner"]


def test_dir_is_all_and_private_names():
    """``dir(pfpendulum)`` showed ``models``, ``draw`` and ``parallel``, which
    ``__all__`` does not list (issue 19): in a fresh interpreter, importing the
    package binds no public name beyond ``__all__``."""
    probe = "import pfpendulum, json; print(json.dumps(dir(pfpendulum)))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    names = set(ast.literal_eval(done.stdout.strip()))
    public = {n for n in names if not n.startswith("_")}
    assert public == set(pfpendulum.__all__) - {"__version__"}
    assert len(pfpendulum.__all__) == len(set(pfpendulum.__all__))


def pf_names(markdown: str) -> set[str]:
    """The ``pf.NAME`` attributes of a markdown text's python code blocks."""
    names = set()
    for block in markdown.split("```")[1::2]:
        if not block.startswith("python\n"):
            continue
        tree = ast.parse(textwrap.dedent(block.removeprefix("python\n")))
        names |= {
            node.attr
            for node in ast.walk(tree)
            if isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id == "pf"
        }
    return names


def test_all_holds_what_the_readme_uses():
    """Every ``pf.NAME`` of the README's and the docs' code is in ``__all__``."""
    root = ROOT
    used = set()
    for path in [root / "README.md", *sorted((root / "docs").glob("*.md"))]:
        used |= pf_names(path.read_text(encoding="utf-8"))
    assert {"Scenario", "sweep", "run_episode"} <= used  # the examples were read
    assert used <= set(pfpendulum.__all__), used - set(pfpendulum.__all__)
