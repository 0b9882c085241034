"""The package's shape: no import cycle, imports only down the layers of docs/architecture.md,
no module reaching into another's private names, no module over MAX_LINES lines without the
reason in its docstring.

The import graph is read from the source with ``ast``: every ``import`` and ``from ...
import`` anywhere in a module counts, the lazy ones inside functions included (they are the
ones that hide cycles). An edge goes to the module imported, or to the package whose
``__init__`` is imported. The checks run on a small synthetic package first, so that a
checker that sees nothing cannot pass.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "dzvload"
MAX_LINES = 800
#: The phrase a long module's docstring carries before its reason.
LONG_REASON = "Why this module is long:"


def modules(root: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of the package at *root*."""
    out = {}
    for p in sorted(root.rglob("*.py")):
        parts = list(p.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _base(name: str, path: Path, node: ast.ImportFrom) -> str | None:
    if not node.level:
        return node.module
    parts = name.split(".")
    if path.name != "__init__.py":
        parts = parts[:-1]
    parts = parts[: len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def import_graph(root: Path) -> tuple[dict[str, set[str]], list[tuple[str, str, str]]]:
    """Edges between the package's modules, and the private names one module takes from another.

    Returns ``(edges, private)``: ``edges[a]`` holds the modules *a* imports; ``private``
    lists ``(importer, module, name)`` for each ``_name`` (not dunder) imported from, or
    read as an attribute of, another module of the package.
    """
    mods = modules(root)
    edges: dict[str, set[str]] = defaultdict(set)
    private = []
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        aliases: dict[str, str] = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                base = _base(name, path, node)
                if base is None:
                    continue
                for a in node.names:
                    full = f"{base}.{a.name}"
                    if full in mods:
                        edges[name].add(full)
                        aliases[a.asname or a.name] = full
                    elif base in mods:
                        edges[name].add(base)
                        if _private(a.name) and base != name:
                            private.append((name, base, a.name))
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in mods:
                        edges[name].add(a.name)
                        if a.asname:
                            aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and _private(node.attr) and aliases[node.value.id] != name):
                private.append((name, aliases[node.value.id], node.attr))
    for a in edges:
        edges[a].discard(a)
    return dict(edges), sorted(set(private))


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    nodes = sorted(set(edges) | {b for bs in edges.values() for b in bs})
    for start in nodes:
        if start in index:
            continue
        work = [(start, iter(sorted(edges.get(start, ()))))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def long_modules(root: Path) -> list[tuple[str, int]]:
    """Modules over MAX_LINES lines whose docstring gives no reason (``LONG_REASON``)."""
    out = []
    for name, path in modules(root).items():
        text = path.read_text(encoding="utf-8")
        n = text.count("\n")
        if n > MAX_LINES and LONG_REASON not in (ast.get_docstring(ast.parse(text)) or ""):
            out.append((name, n))
    return out


#: The layers of docs/architecture.md, top first, by the package's top-level names; an
#: import goes to the same top-level name or to a lower layer. The package's own
#: ``__init__`` (the version) is below everything.
LAYERS = [
    {"cli", "commands"},
    {"sweep", "report"},
    {"run"},
    {"study", "sweepspec"},
    {"sim", "shapers", "filters", "maneuvers", "metrics", "fatigue", "handling", "piecewise"},
    {"models", "aero"},
    {"errors", "validation", "yamlio", "outputs", "blas", "digests", "guard"},
    {""},
]


def layer(module: str) -> int:
    top = module.split(".")[1] if "." in module else ""
    return next(i for i, names in enumerate(LAYERS) if top in names)


def upward(edges: dict[str, set[str]]) -> list[tuple[str, str]]:
    """The imports ``(importer, imported)`` that go up from the importer's layer."""
    out = []
    for a, bs in edges.items():
        for b in bs:
            if layer(b) < layer(a):
                out.append((a, b))
    return sorted(out)


@pytest.fixture()
def toy(tmp_path):
    """A package with one cycle (a -> b -> a, b's import lazy), one private import and one long module."""
    pkg = tmp_path / "toy"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from toy.sub.c import C\n")
    (pkg / "a.py").write_text("from toy import b\n")
    (pkg / "b.py").write_text("def f():\n    from toy.a import _hidden\n    return _hidden\n")
    (pkg / "sub" / "c.py").write_text("from . import d\nC = d._x\n")
    (pkg / "sub" / "d.py").write_text('"""Short."""\n' + "x = 1\n" * (MAX_LINES + 1))
    return pkg


def test_the_checks_see_a_cycle_a_private_import_and_a_long_module(toy):
    edges, private = import_graph(toy)
    assert edges["toy.a"] == {"toy.b"} and edges["toy.b"] == {"toy.a"}
    assert edges["toy.sub"] == {"toy.sub.c"} and edges["toy.sub.c"] == {"toy.sub.d"}
    assert cycles(edges) == [["toy.a", "toy.b"]]
    assert private == [("toy.b", "toy.a", "_hidden"), ("toy.sub.c", "toy.sub.d", "_x")]
    assert long_modules(toy) == [("toy.sub.d", MAX_LINES + 2)]
    d = toy / "sub" / "d.py"
    d.write_text(d.read_text().replace('"""Short."""', f'"""Short.\n\n{LONG_REASON} a test."""'))
    assert long_modules(toy) == []


def test_no_import_cycle():
    edges, _ = import_graph(PACKAGE)
    assert len(edges) > 50  # the walk saw the package
    assert cycles(edges) == []


def test_no_module_imports_another_modules_private_names():
    _, private = import_graph(PACKAGE)
    assert private == []


def test_imports_only_go_down_the_layers():
    edges, _ = import_graph(PACKAGE)
    assert {m.split(".")[1] for m in edges if "." in m} <= set().union(*LAYERS)
    assert upward(edges) == []
    assert upward({"dzvload.models.laws": {"dzvload.sim.loop"}}) == [("dzvload.models.laws", "dzvload.sim.loop")]


def test_no_long_module_without_a_reason():
    assert long_modules(PACKAGE) == []
