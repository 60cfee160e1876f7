"""The import contract of tin's packages (``docs/architecture.md``), checked on the source.

Each test names what broke it. The graph, layers and checks are in
``tests/import_graph.py``; ``python tests/import_graph.py`` prints the whole picture.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from import_graph import (  # noqa: E402
    LAYERS,
    cycles,
    import_graph,
    layer_violations,
    package_of,
    private_attribute_uses,
    private_crossings,
)

GRAPH = import_graph()


def test_no_import_cycles_between_modules():
    assert cycles(GRAPH.edges) == []


def test_every_package_is_in_a_layer():
    packages = {package_of(m) for m in GRAPH.modules} - {"tin"}
    placed = {p for layer in LAYERS for p in layer}
    assert packages <= placed, sorted(packages - placed)


def test_imports_only_point_down_the_layers():
    bad = [f"{i.source}:{i.line} -> {i.target}" for i in layer_violations(GRAPH)]
    assert bad == []


def test_no_private_name_is_imported_from_another_package():
    bad = [f"{i.source}:{i.line} -> {i.target} {i.names}" for i in private_crossings(GRAPH)]
    assert bad == []


def test_no_package_reads_private_members_of_another():
    assert private_attribute_uses() == []


def test_the_checks_see_a_broken_contract(tmp_path):
    """The checks find what they are for: an upward import, a private name taken from
    another package, a private member read across packages, and a cycle."""
    root = tmp_path / "tin"
    (root / "mesh").mkdir(parents=True)
    (root / "surface").mkdir()
    (root / "__init__.py").write_text("")
    (root / "mesh" / "__init__.py").write_text("")
    (root / "surface" / "__init__.py").write_text("")
    (root / "mesh" / "lifted.py").write_text(
        "def f(tin):\n    from tin.surface.model import TIN, _hidden\n    return tin._cells\n"
    )
    (root / "surface" / "model.py").write_text(
        "from tin.mesh import lifted\n\nclass TIN:\n    def _cells(self):\n        pass\n"
    )
    graph = import_graph(root)
    assert [i.target for i in layer_violations(graph)] == ["tin.surface.model"] * 2
    assert [i.names for i in private_crossings(graph)] == [("_hidden",)]
    assert [u[2] for u in private_attribute_uses(root)] == ["tin._cells"]
    assert cycles(graph.edges) == [["tin.mesh.lifted", "tin.surface.model"]]
