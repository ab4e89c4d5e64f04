"""docs/thesis-notes.md is the repository's own reference: every id the product cites is defined.

Ids, and how the notes define them — a Markdown heading or list item whose text *starts* with
the id (optionally behind ``**``, ``_`` or a backtick), outside fenced code blocks:

* errata ``E1`` … ``E34`` (e.g. ``### E7 — conventional quadrotor designed on 1.7 kg``);
* topic sections ``§<n>[.<m>…]`` (e.g. ``## §10 — Scaling``) and the decisions section ``§R``;
* reproduction decisions ``R<n>`` (e.g. ``### R3 — soft state bounds …``).

How the product cites them (``models/``, ``controllers/``, ``planner/``, ``workbench/``,
``static/`` and ``README.md``; ``.py``, ``.toml``, ``.md``, ``.json``):

* an erratum by its bare id ``E<n>`` — a token of its own: no letter, digit, ``_`` or ``#``
  right before the ``E`` (so ``1E10``, ``0xE5``, ``#E51`` are not citations) and no letter,
  digit or ``_`` right after the number; linter codes in ``noqa`` comments (``E731``) are not
  citations;
* a section or decision behind ``thesis-notes`` (or ``thesis-notes.md``): ``thesis-notes
  §14.4``, ``thesis-notes R3``, and lists and ranges after it, ``thesis-notes §11.4, §12.2``,
  ``thesis-notes §14.1–§14.3`` (a range of siblings stands for every sibling in it).

A cited section also needs its parents (citing §15.1.2 needs §15.1 and §15).
"""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTES = ROOT / "docs" / "thesis-notes.md"
PRODUCT_DIRS = ("models", "controllers", "planner", "workbench", "static", "tests", "docs")
PRODUCT_FILES = ("README.md",)
SKIP_FILES = {"tests/test_thesis_notes.py", "docs/thesis-notes.md"}
"""This file's own examples of citations, and the notes themselves."""
SUFFIXES = (".py", ".toml", ".md", ".json")
SKIP_DIRS = {"__pycache__", ".venv", "node_modules"}
N_ERRATA = 34

_SECTION = r"§(?:\d+(?:\.\d+)*|R)"
_ID = rf"(?:E\d+|R\d+|{_SECTION})"
_END = r"(?![A-Za-z0-9_])"

DEFINITION = re.compile(
    rf"^[ \t]*(?:#{{1,6}}[ \t]+|(?:[-*+]|\d+[.)])[ \t]+)[*_`]*(?P<id>{_ID}){_END}", re.M)
FENCE = re.compile(r"^[ \t]*(```|~~~).*?^[ \t]*\1[ \t]*$", re.M | re.S)

ERRATUM = re.compile(rf"(?<![A-Za-z0-9_#])E(?P<n>\d+){_END}")
NOQA = re.compile(r"noqa\b[^\n]*")
NOTES_CITE = re.compile(r"thesis-notes(?:\.md)?")
NOTES_TOKEN = re.compile(
    rf"[ \t]*(?P<sep>,|;|/|–|—|-|\band\b|\bor\b|\()?[ \t]*(?P<id>{_SECTION}|R\d+|E\d+){_END}")
# The outside document: "spec §12.1", "Spec §13", "the spec's §12.3", "spec [R]", "spec E15",
# "spec 14.5 [R]" — not "models/spec.py", "model.spec.x" or "ModelSpec".
OUTSIDE = re.compile(
    r"(?<![A-Za-z0-9_./\-])spec(?:(?:'s)?[ \t]*(?:§|\[R\])|[ \t]+E\d+\b|[ \t]+\d+\.\d+)",
    re.I)


def _product_files() -> list[Path]:
    files = [ROOT / name for name in PRODUCT_FILES if (ROOT / name).is_file()]
    for top in PRODUCT_DIRS:
        for path in sorted((ROOT / top).rglob("*")):
            rel = path.relative_to(ROOT)
            if (path.suffix in SUFFIXES and path.is_file() and rel.as_posix() not in SKIP_FILES
                    and not SKIP_DIRS.intersection(rel.parts)):
                files.append(path)
    return files


_TEXTS: dict[Path, str] = {}


def _texts() -> dict[Path, str]:
    if not _TEXTS:
        for path in _product_files():
            _TEXTS[path] = path.read_text(encoding="utf-8", errors="replace")
    return _TEXTS


def _where(path: Path, text: str, pos: int) -> str:
    return f"{path.relative_to(ROOT)}:{text.count(chr(10), 0, pos) + 1}"


def defined_ids(notes: str) -> list[str]:
    """Ids the notes define, in document order (duplicates kept)."""
    return [m["id"] for m in DEFINITION.finditer(FENCE.sub("", notes))]


def _expand(first: str, last: str) -> list[str]:
    """§a.b–§a.d → §a.b, §a.c, §a.d (siblings only; otherwise just the two ends)."""
    a, b = first[1:].split("."), last[1:].split(".")
    if ("R" in (a[-1], b[-1]) or len(a) != len(b) or a[:-1] != b[:-1]
            or not int(a[-1]) <= int(b[-1]) <= int(a[-1]) + 50):
        return [first, last]
    stem = ".".join(a[:-1]) + "." if len(a) > 1 else ""
    return [f"§{stem}{n}" for n in range(int(a[-1]), int(b[-1]) + 1)]


def cited_ids(text: str) -> list[tuple[str, int]]:
    """(id, position) of every citation of the notes in one file's text."""
    out: list[tuple[str, int]] = []
    scrubbed = NOQA.sub(lambda m: " " * len(m.group()), text)  # keep positions
    for m in ERRATUM.finditer(scrubbed):
        out.append((f"E{int(m['n'])}", m.start()))
    for head in NOTES_CITE.finditer(text):
        pos, previous = head.end(), None
        while (tok := NOTES_TOKEN.match(text, pos)) is not None:
            ident = tok["id"]
            if ident.startswith("E"):
                ident = f"E{int(ident[1:])}"
            if (previous and tok["sep"] in ("–", "-") and previous.startswith("§")
                    and ident.startswith("§")):
                out.extend((i, tok.start("id")) for i in _expand(previous, ident)[1:])
            else:
                out.append((ident, tok.start("id")))
            previous, pos = ident, tok.end()
    return out


def _parents(section: str) -> list[str]:
    parts = section[1:].split(".")
    return [f"§{'.'.join(parts[:i])}" for i in range(1, len(parts))]


def _notes() -> str:
    assert NOTES.is_file(), f"{NOTES.relative_to(ROOT)} is missing"
    return NOTES.read_text(encoding="utf-8")


def test_every_cited_id_is_defined_in_the_notes():
    defined = set(defined_ids(_notes()))
    missing: dict[str, list[str]] = defaultdict(list)
    for path, text in _texts().items():
        for ident, pos in cited_ids(text):
            for need in [ident] + (_parents(ident) if ident.startswith("§") else []):
                if need not in defined:
                    missing[need].append(_where(path, text, pos))
    report = "; ".join(f"{i} (cited at {', '.join(sorted(set(w))[:5])}"
                       f"{', …' if len(set(w)) > 5 else ''})" for i, w in sorted(missing.items()))
    assert not missing, f"cited but not defined in docs/thesis-notes.md: {report}"


def test_no_product_file_cites_the_outside_spec():
    """Citations go to docs/thesis-notes.md; /work/shared/spec.md is not in the repository."""
    hits = [f"{_where(path, text, m.start())}: {m.group()!r}"
            for path, text in _texts().items() for m in OUTSIDE.finditer(text)]
    assert not hits, (f"{len(hits)} citation(s) of the outside spec; cite `thesis-notes §…`, "
                      "`thesis-notes R…` or `E…` instead: " + "; ".join(hits))


def test_all_errata_are_defined():
    defined = set(defined_ids(_notes()))
    missing = [f"E{n}" for n in range(1, N_ERRATA + 1) if f"E{n}" not in defined]
    assert not missing, f"errata not defined in docs/thesis-notes.md: {', '.join(missing)}"


def test_each_id_is_defined_once_and_decisions_are_numbered_without_gaps():
    ids = defined_ids(_notes())
    twice = sorted({i for i in ids if ids.count(i) > 1})
    assert not twice, f"defined more than once: {', '.join(twice)}"
    extra = [i for i in ids if i.startswith("E") and not 1 <= int(i[1:]) <= N_ERRATA]
    assert not extra, f"errata beyond E{N_ERRATA}: {', '.join(extra)}"
    decisions = sorted(int(i[1:]) for i in ids if i.startswith("R"))
    assert decisions == list(range(1, len(decisions) + 1)), decisions
    assert "§R" in ids and decisions, "the notes need a §R section with decisions R1, R2, …"


def test_the_parsers_see_what_they_should():
    """The parsing rules on small samples (so that the checks above can fail for real)."""
    notes = ("## §12 — MPC\n### §12.1 — Formulation\n- E7 — quadrotor on 1.7 kg\n"
             "* **R2** — terminal cost\n```\n# §99 — inside a fence\n```\ntext §13 — no\n"
             "- E_ss is not an id\n")
    assert defined_ids(notes) == ["§12", "§12.1", "E7", "R2"]
    code = ("x = 1E10  # noqa: E731\ny = 0xE5  # E2 and (E14, E4/E5); E2E\n"
            "see thesis-notes §14.1–§14.3, §15.2 and R3; thesis-notes.md §4–§7\n"
            "docs/thesis-notes.md says\n")
    assert sorted(i for i, _ in cited_ids(code)) == sorted(
        ["E2", "E14", "E4", "E5", "§14.1", "§14.2", "§14.3", "§15.2", "R3",
         "§4", "§5", "§6", "§7"])
    assert _parents("§15.1.2") == ["§15", "§15.1"]
    for cited in ("spec §12.1", "Spec §13 (option)", "the spec's §12.3 weights", "spec [R]",
                  "spec E15", "spec 14.5 [R]"):
        assert OUTSIDE.search(cited), cited
    for fine in ("models/spec.py", "model.spec.appendage_states", "ModelSpec §3",
                 "the spec's 0.1 on the appendage", "thesis-notes §12.1"):
        assert not OUTSIDE.search(fine), fine
