"""The documents stand alone: every file they cite is in the repository, and every citation of
a section of docs/method.md or docs/genset.md (in the docs or in code) names a section that
exists."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# a cited document: a path-like word ending in .md (links and plain mentions alike)
MD_REF = re.compile(r"(?<![\w/.-])([\w./-]*[\w-]+\.md)\b")
#: files the docs and code name as outputs of a command, not as documents to read
OUTPUTS = {"REPORT.md",   # written by `rempc reproduce`
           "bench.md"}    # written by tests/bench/test_sets.py into a temporary folder
#: source, build and script files, whose comments and docstrings cite documents too
SOURCES = [*(ROOT / "python").rglob("*.py"), *(ROOT / "python").rglob("*.pyi"),
           *(ROOT / "rust").rglob("*.rs"), *(ROOT / "rust").rglob("Cargo.toml"),
           *(ROOT / "tests").rglob("*.py"), *(ROOT / "examples").glob("*.py"),
           *(ROOT / "scripts").glob("*"), ROOT / ".ci" / "run", ROOT / "pyproject.toml",
           ROOT / "Cargo.toml"]
SECTION_REF = re.compile(r"\b(method|genset)\.md\]?(?:\([^)]*\))?\s*§\s*(\d+)")


def _sections(name: str) -> set[int]:
    text = (ROOT / "docs" / f"{name}.md").read_text(encoding="utf-8")
    return {int(n) for n in re.findall(r"^## §(\d+) ", text, flags=re.M)}


def test_method_and_genset_have_their_fixed_sections():
    assert _sections("method") == set(range(1, 10))
    assert _sections("genset") == set(range(1, 7))


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_cited_document_is_in_the_repository(doc):
    text = doc.read_text(encoding="utf-8")
    missing = []
    for ref in set(MD_REF.findall(text)) - OUTPUTS:
        candidates = [doc.parent / ref, ROOT / ref, ROOT / "docs" / ref]
        if not any(c.is_file() for c in candidates):
            missing.append(ref)
    assert not missing, f"{doc.name} cites files that are not in the repository: {missing}"


def test_every_document_cited_in_code_is_in_the_repository():
    missing = []
    for f in SOURCES:
        if "target" in f.relative_to(ROOT).parts or not f.is_file():
            continue
        for ref in set(MD_REF.findall(f.read_text(encoding="utf-8"))) - OUTPUTS:
            if not any(c.is_file() for c in (f.parent / ref, ROOT / ref, ROOT / "docs" / ref)):
                missing.append(f"{f.relative_to(ROOT)}: {ref}")
    assert not missing, f"code cites documents that are not in the repository: {missing}"


def test_every_section_citation_exists():
    files = [*DOCS, *(ROOT / "python").rglob("*.py"), *(ROOT / "rust").rglob("*.rs"),
             *(ROOT / "examples").glob("*.py"), *(ROOT / "tests").rglob("*.py")]
    sections = {"method": _sections("method"), "genset": _sections("genset")}
    bad = []
    for f in files:
        for name, num in SECTION_REF.findall(f.read_text(encoding="utf-8")):
            if int(num) not in sections[name]:
                bad.append(f"{f.relative_to(ROOT)}: {name}.md §{num}")
    assert not bad, f"citations of sections that do not exist: {bad}"
