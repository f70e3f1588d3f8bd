"""The shape of the code (CONTRIBUTING.md; issue "The house, round two"): no import cycle among msdata's
modules, no module over 1000 lines (the numba kernels aside), no function over 60 lines; in the
pipeline's stages, no import of an msdata module inside a function without a ``# lazy:`` reason.

Read from the source with :mod:`ast` over ``msdata/**/*.py``; every import statement counts, at module
level, inside a function or under ``if TYPE_CHECKING``. What breaks a rule today is listed below with
the rule; each list may only shrink: the test also fails when a listed entry keeps the rule, so that
it is taken off (the lists stay honest, and nothing new joins them unnoticed).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "msdata"
MAX_MODULE_LINES = 1000
MAX_FUNCTION_LINES = 60
KERNELS = "msdata/svc/_kernels*.py"
"""The numba kernels, exempt from the module size (one compiled unit each)."""
STAGES = "msdata/pipeline/*.py"
"""The pipeline's stages: their msdata imports sit at module top, or say why not (``# lazy:``)."""
LAZY_MARK = "# lazy:"

# Modules over MAX_MODULE_LINES today, being split by responsibility (issue 24, "Session split by
# responsibility" and "Small, acyclic modules"). Take a module off when it drops under the limit.
LONG_MODULES: frozenset[str] = frozenset()  # none left (issue 24)

# Functions over MAX_FUNCTION_LINES today (def line to last line, docstring included), as
# "path::qualified name". Take a function off when it is shortened or split.
LONG_FUNCTIONS: frozenset[str] = frozenset()  # none left (issue 24)


def module_files(root: Path, package: str) -> dict[str, Path]:
    """Dotted module name → file, for every ``.py`` file of ``root/package`` (a package as its name)."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imported(module: str, is_package: bool, node: ast.Import | ast.ImportFrom, known: set[str]) -> set[str]:
    """The known modules an import statement of ``module`` names: ``from p import m`` names ``p.m``
    when that is a module, else ``p`` (as import-linter reads it); relative imports resolved."""
    if isinstance(node, ast.Import):
        return {a.name for a in node.names if a.name in known}
    base = node.module or ""
    if node.level:
        here = module.split(".") if is_package else module.split(".")[:-1]
        here = here[: len(here) - (node.level - 1)]
        base = ".".join(here + ([node.module] if node.module else []))
    return {f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names} & known


def import_graph(files: Mapping[str, Path]) -> dict[str, set[str]]:
    """Module → the package's modules it imports, every import statement counted."""
    known = set(files)
    graph: dict[str, set[str]] = {}
    for module, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        targets: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                targets |= _imported(module, path.name == "__init__.py", node, known)
        graph[module] = targets - {module}
    return graph


def cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = stack[stack.index(v) :]
                del stack[stack.index(v) :]
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def functions(tree: ast.AST, prefix: str = "") -> Iterator[tuple[str, int]]:
    """(qualified name, lines from ``def`` to the last line) of every function, nested ones included."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            name = prefix + node.name
            yield name, (node.end_lineno or node.lineno) - node.lineno + 1
            yield from functions(node, name + ".")
        elif isinstance(node, ast.ClassDef):
            yield from functions(node, prefix + node.name + ".")
        else:
            yield from functions(node, prefix)


@pytest.fixture(scope="module")
def files() -> dict[str, Path]:
    return module_files(ROOT, PACKAGE)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def test_no_import_cycle(files: dict[str, Path]) -> None:
    graph = import_graph(files)
    found = cycles(graph)
    described = [" ".join(f"{m} -> {sorted(graph[m] & set(c))};" for m in c) for c in found]
    assert found == [], "import cycles: " + "\n".join(described)


def test_the_cycle_check_sees_imports_inside_functions_and_relative_ones(tmp_path: Path) -> None:
    """Not blind: a cycle closed by a relative import inside a function is found, and the graph of
    msdata holds an import made inside a function (msdata.template's lazy msdata.session)."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    for name in ("__init__.py", "sub/__init__.py", "c.py"):
        (pkg / name).write_text("", encoding="utf-8")
    (pkg / "a.py").write_text("import pkg.sub.b\nfrom pkg import c\n", encoding="utf-8")
    (pkg / "sub" / "b.py").write_text("def f():\n    from .. import a\n", encoding="utf-8")
    graph = import_graph(module_files(tmp_path, "pkg"))
    assert graph["pkg.a"] == {"pkg.sub.b", "pkg.c"} and graph["pkg.sub.b"] == {"pkg.a"}
    assert cycles(graph) == [["pkg.a", "pkg.sub.b"]]
    assert cycles({"x": {"y"}, "y": {"z"}, "z": set()}) == []
    assert "msdata.session" in import_graph(module_files(ROOT, PACKAGE))["msdata.template"]


def test_no_module_over_1000_lines_but_the_known_ones(files: dict[str, Path]) -> None:
    kernels = {_rel(p) for p in ROOT.glob(KERNELS)}
    assert kernels, KERNELS
    lines = {_rel(p): len(p.read_text(encoding="utf-8").splitlines()) for p in files.values()}
    long = {f for f, n in lines.items() if n > MAX_MODULE_LINES and f not in kernels}
    assert long - LONG_MODULES == set(), f"over {MAX_MODULE_LINES} lines: split by responsibility"
    shortened = {f: lines.get(f) for f in LONG_MODULES - long}
    assert not shortened, (
        f"no longer over {MAX_MODULE_LINES} lines (or gone): take off LONG_MODULES {shortened}"
    )


def test_no_function_over_60_lines_but_the_known_ones(files: dict[str, Path]) -> None:
    lengths = {}
    for path in files.values():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        lengths |= {f"{_rel(path)}::{name}": n for name, n in functions(tree)}
    long = {f for f, n in lengths.items() if n > MAX_FUNCTION_LINES}
    new = {f: lengths[f] for f in long - LONG_FUNCTIONS}
    assert not new, f"over {MAX_FUNCTION_LINES} lines: split {new}"
    shortened = {f: lengths.get(f) for f in LONG_FUNCTIONS - long}
    assert not shortened, (
        f"no longer over {MAX_FUNCTION_LINES} lines (or gone): take off LONG_FUNCTIONS {shortened}"
    )


def bare_lazy_imports(source: str) -> list[str]:
    """The imports of an msdata module (absolute or relative) inside a function of ``source`` with no
    ``# lazy:`` comment on their lines or the line before, as ``"line: text"``."""
    lines = source.splitlines()
    bare = []
    for fn in ast.walk(ast.parse(source)):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.ImportFrom):
                names = [f".{node.module or ''}"] if node.level else [node.module or ""]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            if not any(n.startswith(".") or n.split(".")[0] == PACKAGE for n in names):
                continue
            said = lines[node.lineno - 2 : node.end_lineno or node.lineno]
            if not any(LAZY_MARK in line for line in said):
                bare.append(f"{node.lineno}: {lines[node.lineno - 1].strip()}")
    return bare


def test_stage_imports_inside_functions_say_why() -> None:
    stages = sorted(ROOT.glob(STAGES))
    assert len(stages) > 10, STAGES
    bare = {_rel(p): found for p in stages if (found := bare_lazy_imports(p.read_text(encoding="utf-8")))}
    assert not bare, (
        f"move these imports to module top, or say why not on the line (`{LAZY_MARK} numba (start-up)`, "
        f"`{LAZY_MARK} import cycle with msdata.X`): {bare}"
    )


def test_the_lazy_import_check_is_not_blind() -> None:
    source = (
        "import numpy\n"
        "from msdata.errors import Finding\n"
        "def f():\n"
        "    import pandas\n"
        "    from msdata.svc import fit  # lazy: msdata.svc (start-up)\n"
        "    # lazy: import cycle with msdata.b\n"
        "    from msdata.b import (\n"
        "        g,\n"
        "    )\n"
        "    from msdata.frames import rotate\n"
        "    import msdata.io\n"
        "    from . import sibling\n"
    )
    assert bare_lazy_imports(source) == [
        "10: from msdata.frames import rotate",
        "11: import msdata.io",
        "12: from . import sibling",
    ]
