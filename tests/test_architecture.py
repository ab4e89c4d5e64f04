"""docs/architecture.md is drawn from the code: its picture of the packages and their floors is
the import graph this test reads from the source, and its floor lists are the ones the
dependency test (tests/test_library.py) enforces. When an import runs against the floors, that
test fails; when the picture is stale, this one does and prints the graph to paste:
``python tests/test_architecture.py``."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "architecture.md"
BEGIN, END = "<!-- graph: begin (tests/test_architecture.py) -->", "<!-- graph: end -->"
sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_library import FLOORS, LAYERS, _imports_of  # noqa: E402


def rooms() -> list[str]:
    """Every package of the product, as a dotted name: the top-level layers, the floors inside
    ``workbench`` and each floor's subpackages (``workbench.apps.gui``)."""
    out = []
    for layer in LAYERS:
        if layer != "workbench":
            out.append(layer)
    for floor in FLOORS:
        out.append(f"workbench.{floor}")
        for init in sorted((ROOT / "workbench" / floor).glob("*/__init__.py")):
            out.append(f"workbench.{floor}.{init.parent.name}")
    return out


def room_of(module: str, names: list[str]) -> str | None:
    """The deepest room that holds ``module`` (None: outside the product, or the facade)."""
    best = None
    for room in names:
        if module == room or module.startswith(room + "."):
            if best is None or len(room) > len(best):
                best = room
    return best


def edges() -> set[tuple[str, str]]:
    """(importer room, imported room) for every import between two rooms."""
    names = rooms()
    out = set()
    for path in sorted(ROOT.glob("*/**/*.py")):
        rel = path.relative_to(ROOT)
        if rel.parts[0] not in LAYERS:
            continue
        module = ".".join(rel.with_suffix("").parts).removesuffix(".__init__")
        src = room_of(module, names)
        if src is None or "_generated" in rel.parts:
            continue
        for name in _imports_of(path, ROOT):
            dst = room_of(name, names)
            if dst is not None and dst != src and not dst.startswith(src + "."):
                out.add((src, dst))
    return out


def _node(room: str) -> str:
    return room.replace(".", "_").replace(" ", "_")


def graph() -> str:
    """The mermaid picture: one subgraph per floor (lowest at the bottom), an arrow per
    dependency between rooms (importer → imported)."""
    names = rooms()
    lines = ["```mermaid", "flowchart TB"]
    groups = [("apps", [r for r in names if r.startswith("workbench.apps")]),
              ("reports", [r for r in names if r.startswith("workbench.reports")]),
              ("batch", [r for r in names if r.startswith("workbench.batch")]),
              ("engine", [r for r in names if r.startswith("workbench.engine")]),
              ("lower layers", [r for r in names if not r.startswith("workbench")])]
    for title, members in groups:
        lines.append(f'  subgraph {_node(title)} ["{title}"]')
        lines.extend(f'    {_node(r)}["{r}"]' for r in members)
        lines.append("  end")
    lines.extend(f"  {_node(a)} --> {_node(b)}" for a, b in sorted(edges()))
    lines.append("```")
    return "\n".join(lines)


def test_the_architecture_picture_is_the_import_graph():
    text = DOC.read_text(encoding="utf-8")
    assert BEGIN in text and END in text, f"{DOC} needs the markers {BEGIN} … {END}"
    drawn = text.split(BEGIN, 1)[1].split(END, 1)[0].strip()
    assert drawn == graph(), ("docs/architecture.md is stale; the graph from the code is:\n"
                              + graph())


def test_the_document_names_the_floors_in_order():
    text = DOC.read_text(encoding="utf-8")
    line = next(x for x in text.splitlines() if x.startswith("Floors, lowest first:"))
    assert [w.strip(" `.") for w in line.split(":", 1)[1].split("→")] == (
        LAYERS[:-1] + [f"workbench.{f}" for f in FLOORS])


def test_every_edge_points_down():
    order = {r: i for i, r in enumerate(LAYERS[:-1] + [f"workbench.{f}" for f in FLOORS])}

    def floor(room: str) -> int:
        return order[".".join(room.split(".")[:2]) if room.startswith("workbench") else room]

    assert all(floor(a) >= floor(b) for a, b in edges()), sorted(
        (a, b) for a, b in edges() if floor(a) < floor(b))


if __name__ == "__main__":
    print(graph())
