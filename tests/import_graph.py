"""The import graph of the ``tin`` package, read from the source (nothing is imported).

Every ``import`` and ``from ... import`` in a module counts, at module level or inside a
function (a lazy import is still a dependency at run time); those under ``if
TYPE_CHECKING:`` do not (they never run). A module is a file: a
package's ``__init__.py`` is the package's own module. Run it to print the summary that
``docs/architecture.md`` quotes (``--check``: exit 1 when the contract is broken)::

    python tests/import_graph.py [--check]

The contract that ``tests/test_architecture.py`` checks is built on :func:`import_graph`.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass, field
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1] / "tin"


@dataclass(frozen=True)
class Import:
    """One import of ``target`` (a tin module) by ``source``; ``names`` are the names
    taken from it (``from target import a, b``), empty for ``import target``."""

    source: str
    target: str
    names: tuple[str, ...]
    line: int
    lazy: bool


@dataclass
class Graph:
    modules: list[str]
    imports: list[Import] = field(default_factory=list)

    @property
    def edges(self) -> set[tuple[str, str]]:
        return {(i.source, i.target) for i in self.imports if i.source != i.target}


def module_name(path: Path, root: Path = PACKAGE_ROOT) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph(root: Path = PACKAGE_ROOT) -> Graph:
    """Every tin module under ``root`` and every import between two of them."""
    files = sorted(root.rglob("*.py"))
    modules = {module_name(p, root): p for p in files}
    graph = Graph(sorted(modules))
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        is_package = path.name == "__init__.py"
        typing_only = {
            id(n)
            for f in ast.walk(tree)
            if isinstance(f, ast.If) and "TYPE_CHECKING" in ast.unparse(f.test)
            for n in ast.walk(f)
        }
        lazy_nodes = {
            id(n)
            for f in ast.walk(tree)
            if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
            for n in ast.walk(f)
        }
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            lazy = id(node) in lazy_nodes
            if isinstance(node, ast.Import):
                for alias in node.names:
                    target = _known(alias.name, modules)
                    if target:
                        graph.imports.append(Import(name, target, (), node.lineno, lazy))
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(name, is_package, node)
                if not (base == "tin" or base.startswith("tin.")):
                    continue
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    if sub in modules:  # from tin.pkg import module
                        graph.imports.append(Import(name, sub, (), node.lineno, lazy))
                    else:
                        target = _known(base, modules)
                        if target:
                            graph.imports.append(
                                Import(name, target, (alias.name,), node.lineno, lazy)
                            )
    return graph


def _known(dotted: str, modules: dict[str, Path]) -> str | None:
    while dotted:
        if dotted in modules:
            return dotted
        dotted = dotted.rpartition(".")[0]
    return None


def cycles(edges: set[tuple[str, str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    succ: dict[str, list[str]] = {}
    for a, b in edges:
        succ.setdefault(a, []).append(b)
        succ.setdefault(b, [])
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in succ[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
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

    sys.setrecursionlimit(10_000)
    for v in sorted(succ):
        if v not in index:
            visit(v)
    return sorted(out)


def package_of(module: str) -> str:
    """``tin.surface.model`` -> ``surface``; a top-level module is its own package
    (``tin.raster`` -> ``raster``), ``tin`` itself -> ``tin``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "tin"


def private_crossings(graph: Graph) -> list[Import]:
    """Imports that reach into another package's private parts.

    An underscored module (``tin.mesh.scan``) or name (``_band_unit``) is private to
    the package that holds it (for a top-level module such as ``tin.raster``, to that
    module). The top-level ``tin._*`` modules (``_files``, ``_checks``, ``_version``, ...)
    are the shared private helpers of the whole of tin: any tin module may import their
    public names.
    """
    found = []
    for imp in graph.imports:
        if package_of(imp.source) == package_of(imp.target):
            continue
        parts = imp.target.split(".")
        shared_helper = len(parts) == 2 and parts[1].startswith("_")
        private_module = any(p.startswith("_") for p in parts[2:])
        private_names = [n for n in imp.names if n.startswith("_") and not n.startswith("__")]
        if (private_module and not shared_helper) or private_names:
            found.append(imp)
    return found


LAYERS: tuple[tuple[str, ...], ...] = (
    ("__main__",),
    ("cli",),
    ("_warmup",),
    ("pipeline",),
    ("tiling",),
    ("surface",),
    ("analysis", "interpolate"),
    ("mesh",),
    ("ground",),
    ("io", "filters"),
    ("delaunay",),
    ("raster",),
    ("ordering", "predicates"),
    (
        "_arrays", "_checks", "_files", "_slices", "_threads", "_version", "crs", "errors",
        "progress", "suggest", "units",
    ),
)  # fmt: skip
"""tin's layers, top first (the picture in ``docs/architecture.md``). A package may import
its own modules and any package of a lower layer; never one of a higher layer, nor
another package of its own layer. ``tin`` itself (the lazy public face) is above all;
the shared helpers of the last layer may import each other (the cycle check still
holds)."""


def layer_of(package: str) -> int:
    for k, names in enumerate(LAYERS):
        if package in names:
            return k
    raise KeyError(f"package {package!r} is in no layer of tests/import_graph.py LAYERS")


def layer_violations(graph: Graph) -> list[Import]:
    """Imports that go up a layer, or across to another package of the same layer."""
    found = []
    for imp in graph.imports:
        a, b = package_of(imp.source), package_of(imp.target)
        if a == b or a == "tin":
            continue
        shared = layer_of(a) == layer_of(b) == len(LAYERS) - 1
        if layer_of(b) <= layer_of(a) and not shared:
            found.append(imp)
    return found


def private_attribute_uses(root: Path = PACKAGE_ROOT) -> list[tuple[str, int, str]]:
    """Reads of another package's private members: ``obj._name`` (``obj`` not ``self`` or
    ``cls``) where ``_name`` is an attribute or method that only classes of *other*
    packages define. Returns ``(module, line, expression)``."""
    defined: dict[str, set[str]] = {}
    trees = {}
    for path in sorted(root.rglob("*.py")):
        module = module_name(path, root)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        trees[module] = tree
        for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
            for node in ast.walk(cls):
                if isinstance(node, ast.FunctionDef):
                    name = node.name
                elif (
                    isinstance(node, ast.Attribute)
                    and isinstance(node.value, ast.Name)
                    and node.value.id == "self"
                ):
                    name = node.attr
                else:
                    continue
                if name.startswith("_") and not name.startswith("__"):
                    defined.setdefault(name, set()).add(package_of(module))
    found = []
    for module, tree in trees.items():
        package = package_of(module)
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")):
                continue
            if node.attr.startswith("__"):
                continue
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                continue
            owners = defined.get(node.attr, set())
            if owners and package not in owners:
                found.append((module, node.lineno, ast.unparse(node)))
    return found


def main() -> None:
    graph = import_graph()
    edges = graph.edges
    comps = cycles(edges)
    pkg_edges = {(package_of(a), package_of(b)) for a, b in edges if package_of(a) != package_of(b)}
    print(f"modules: {len(graph.modules)}")
    print(f"import edges between modules: {len(edges)}")
    print(f"package edges: {len(pkg_edges)}")
    print(f"cycles (strongly connected groups of modules): {len(comps)}")
    for comp in comps:
        print("  " + " <-> ".join(comp))
    pkg_cycles = cycles(pkg_edges)
    print(f"package cycles: {len(pkg_cycles)}")
    for comp in pkg_cycles:
        print("  " + " <-> ".join(comp))
    priv = private_crossings(graph)
    print(f"private names imported across packages: {len(priv)}")
    for imp in priv:
        what = ", ".join(imp.names) or imp.target
        print(f"  {imp.source}:{imp.line} -> {imp.target} ({what})")
    attrs = private_attribute_uses()
    print(f"private members read across packages: {len(attrs)}")
    for module, line, text in attrs:
        print(f"  {module}:{line} {text}")
    layers = layer_violations(graph)
    print(f"imports against the layers: {len(layers)}")
    for imp in layers:
        print(f"  {imp.source}:{imp.line} -> {imp.target}")
    if "--check" in sys.argv and (comps or priv or attrs or layers):
        sys.exit("the import contract is broken (see above)")


if __name__ == "__main__":
    main()
