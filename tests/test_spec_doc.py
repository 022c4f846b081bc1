"""Every citation of the task spec in the code points at a section of docs/pixmc_spec.md that exists (the code
cites it as "docs/pixmc_spec.md §N.N"; § marks nothing else)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "docs" / "pixmc_spec.md"
SECTION = re.compile(r"§(\d+(?:\.\d+)?)")
BARE = re.compile(r"\b[Ss]pec (?:section )?\d+(?:\.\d+)?\b|spec §")


def _code_files() -> list[Path]:
    folders = ("src", "conf", "benchmarks", "tests")
    return [p for d in folders for p in (ROOT / d).rglob("*") if p.suffix in (".py", ".yaml")]


def test_cited_sections_exist():
    sections = set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\. |^#{2,3} (\d+\.\d+) ", SPEC.read_text(), flags=re.M))
    headings = {a or b for a, b in sections}
    cited = {}
    for path in _code_files():
        text = path.read_text()
        if "§" in text:
            assert "docs/pixmc_spec.md" in text, f"{path} cites sections but not the document"
        for number in SECTION.findall(text):
            cited.setdefault(number, path.relative_to(ROOT))
    assert {"1.7", "2.1", "2.8", "3", "8"} <= set(cited)  # the check sees the citations
    missing = {number: str(path) for number, path in cited.items() if number not in headings}
    assert not missing, f"cited sections not in {SPEC.name}: {missing}"


def test_no_citation_without_the_document():
    bare = [
        f"{path.relative_to(ROOT)}:{n}"
        for path in _code_files()
        if path != Path(__file__)
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if BARE.search(line.replace("docs/pixmc_spec.md §", ""))
    ]
    assert not bare, f"'spec N.N' without docs/pixmc_spec.md: {bare}"
