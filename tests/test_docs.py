"""Every ```python block of the user guide (``docs/**/*.md``) runs as a doctest.

The numbers in the guide are pendulab's output: each example is written as a doctest (``>>>``
lines followed by the output they print), so a change in pendulab that changes a number in the
guide fails here, with the page and the block number.

Two kinds of ```python block:

* a **doctest** — at least one ``>>>`` example; each block runs on its own (fresh globals), so every
  example in the guide can be copied and run as it stands;
* a **module listing** — first line ``# file: NAME.py``: a complete module that the page's doctests
  import (e.g. a user-defined plant). It is written to a temporary folder on ``sys.path`` before the
  page's doctests run, so the listing the reader copies is the code that is tested.

Blocks with neither (plain code sketches) are not allowed under ``docs/plants/`` and
``docs/design/``; elsewhere they are skipped.
"""

from __future__ import annotations

import doctest
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
#: folders whose Python blocks must all be doctests or listings
STRICT = ("plants", "design")
_FENCE = re.compile(r"^```python[^\n]*\n(.*?)^```", re.M | re.S)
_LISTING = re.compile(r"^# file: ([A-Za-z_][A-Za-z0-9_]*\.py)\s*$")
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


@dataclass(frozen=True)
class Block:
    page: Path
    number: int  # 1-based among the page's ```python blocks
    text: str
    line: int  # line of the opening fence

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(DOCS).as_posix()}#{self.number}"

    @property
    def listing(self) -> str | None:
        m = _LISTING.match(self.text.split("\n", 1)[0])
        return m.group(1) if m else None


def blocks(page: Path) -> list[Block]:
    text = page.read_text(encoding="utf-8")
    return [
        Block(page, i, m.group(1), text.count("\n", 0, m.start()) + 1)
        for i, m in enumerate(_FENCE.finditer(text), start=1)
    ]


def pages() -> list[Path]:
    return sorted(DOCS.rglob("*.md"))


def _doctest_blocks() -> list[Block]:
    out = []
    for page in pages():
        for b in blocks(page):
            if b.listing is None:
                out.append(b)
    return out


def _install_listings(page: Path, folder: Path) -> list[str]:
    names = []
    for b in blocks(page):
        if b.listing is not None:
            (folder / b.listing).write_text(b.text, encoding="utf-8")
            names.append(b.listing.removesuffix(".py"))
    return names


@pytest.mark.parametrize("block", _doctest_blocks(), ids=lambda b: b.id)
def test_block(block: Block, tmp_path: Path) -> None:
    parser = doctest.DocTestParser()
    examples = parser.get_examples(block.text)
    if not examples:
        if block.page.relative_to(DOCS).parts[0] in STRICT:
            pytest.fail(
                f"{block.id} (line {block.line}): a ```python block in docs/{'|'.join(STRICT)} must "
                "be a doctest (>>> lines with their output) or a listing starting '# file: NAME.py'"
            )
        pytest.skip(f"{block.id}: not a doctest")
    modules = _install_listings(block.page, tmp_path)
    sys.path.insert(0, str(tmp_path))
    try:
        test = doctest.DocTest(
            examples, {"__name__": "__docs__"}, block.id, str(block.page), block.line, block.text
        )
        runner = doctest.DocTestRunner(optionflags=FLAGS)
        report: list[str] = []
        runner.run(test, out=report.append, clear_globs=True)
        result = runner.summarize(verbose=False)
    finally:
        sys.path.remove(str(tmp_path))
        for name in modules:
            sys.modules.pop(name, None)
    if result.failed:
        pytest.fail(
            f"{block.id} (block {block.number} of {block.page.relative_to(DOCS)}, line "
            f"{block.line}): {result.failed} of {result.attempted} examples failed\n"
            + "".join(report),
            pytrace=False,
        )


def test_every_page_of_the_guide_is_linked_from_the_index() -> None:
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    missing = [
        p.relative_to(DOCS).as_posix()
        for p in pages()
        if p.name != "index.md" and p.relative_to(DOCS).as_posix() not in index
    ]
    assert not missing, f"pages not linked from docs/index.md: {missing}"


def test_listings_have_unique_module_names() -> None:
    seen: dict[str, str] = {}
    for page in pages():
        for b in blocks(page):
            if b.listing is not None:
                assert b.listing not in seen, f"{b.id} and {seen[b.listing]} both write {b.listing}"
                seen[b.listing] = b.id
