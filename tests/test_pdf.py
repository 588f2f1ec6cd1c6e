"""Check the PDF of the whole book (``make pdf``, ``book/_tools/build_pdf.py``).

The PDF is ``_build/pdf/etmpc-book.pdf`` (override with ``ETMPC_PDF``). Its text
is extracted with pypdf and checked:

* every page listed in ``_toc.yml`` (root, chapters, sections) is in it: the
  page's title, i.e. its first ``#`` heading (notebook: first markdown cell;
  ``.md``: first heading outside front matter and code fences), is both in the
  PDF's outline (bookmarks, made by Chromium from the headings) and in the text;
* no TeX nor Markdown table reached the reader as plain text: ``$$``,
  ``\\frac``, ``\\begin{``, ``| --- |``, ``| — |`` occur
  no more often than in what the book shows verbatim (notebook code cells and
  their text outputs, code blocks of the ``.md`` pages) -- i.e. MathJax
  typeset every formula before printing.

Titles are compared with all whitespace removed (the PDF breaks long headings
over lines and its outline drops the break) and NFKC-normalised (ligatures),
with Sphinx's smart quotes undone.

Without the PDF (or without pypdf) the tests are skipped, except under CI
(``CI`` set), where they fail. ``make test`` does not run this file (the PDF is
built afterwards, by ``make pdf``).

Two more tests print a tiny page with ``build_pdf.print_pdf`` (they need
Chromium, not the book): the print waits for a slow typeset (a condition, not
a fixed time), and a typeset that never ends fails at the print's deadline,
saying so.
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
import unicodedata
from functools import lru_cache
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
PDF = Path(os.environ.get("ETMPC_PDF") or REPO / "_build" / "pdf" / "etmpc-book.pdf").resolve()
sys.path.insert(0, str(REPO / "book" / "_tools"))
import build_pdf  # noqa: E402 - book/_tools/build_pdf.py
from local_browser import Deadline  # noqa: E402

# TeX, or a Markdown table as text. ("$\\" is checked by the browser test, which can tell
# code from prose: in the PDF's text a signature's default label looks like prose.)
RAW_TEX = ("$$", "\\frac", "\\begin{", "| --- |", "| — |")


def _ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def _skip_or_fail(reason: str) -> None:
    if _ci():
        pytest.fail(reason + " -- required when CI is set", pytrace=False)
    pytest.skip(reason)


# --------------------------------------------------------------------------
# what the book should contain
# --------------------------------------------------------------------------


def _toc_files() -> list[str]:
    """Every ``file:`` of ``_toc.yml`` (root first), in order, without suffix."""
    toc = yaml.safe_load((REPO / "_toc.yml").read_text(encoding="utf-8"))
    files = [toc["root"]]

    def walk(node):
        if isinstance(node, dict):
            if "file" in node:
                files.append(node["file"])
            for key in ("parts", "chapters", "sections"):
                for child in node.get(key, []) or []:
                    walk(child)
        elif isinstance(node, list):
            for child in node:
                walk(child)

    walk({k: v for k, v in toc.items() if k != "root"})
    return [str(f).removesuffix(".md").removesuffix(".ipynb") for f in files]


def _source(docname: str) -> Path:
    for suffix in (".ipynb", ".md"):
        path = REPO / f"{docname}{suffix}"
        if path.is_file():
            return path
    raise FileNotFoundError(f"_toc.yml lists {docname!r}, but neither .ipynb nor .md exists")


def _markdown_and_code(path: Path) -> tuple[list[str], list[str]]:
    """(markdown text outside code fences, verbatim text) of a page."""
    markdown: list[str] = []
    verbatim: list[str] = []
    if path.suffix == ".ipynb":
        nb = json.loads(path.read_text(encoding="utf-8"))
        for cell in nb["cells"]:
            src = "".join(cell["source"])
            if cell["cell_type"] == "markdown":
                md, code = _split_fences(src)
                markdown.append(md)
                verbatim.extend(code)
            elif cell["cell_type"] == "code":
                verbatim.append(src)
                for out in cell.get("outputs", []):
                    text = out.get("text") or out.get("data", {}).get("text/plain", "")
                    verbatim.append("".join(text) if isinstance(text, list) else text)
    else:
        text = path.read_text(encoding="utf-8")
        if text.startswith("---\n"):  # front matter
            end = text.find("\n---", 4)
            text = text[end + 4:] if end >= 0 else text
        md, code = _split_fences(text)
        markdown.append(md)
        verbatim.extend(code)
    return markdown, verbatim


_FENCE = re.compile(r"^(\s*)(`{3,}|~{3,}|:{3,})(.*)$")


def _split_fences(text: str) -> tuple[str, list[str]]:
    """Markdown outside ``` / ~~~ fences, and the fenced blocks' bodies.

    Fenced directives (```{math}, ```{eval-rst}) are neither: their bodies are
    rendered, not shown verbatim, and hold no page title.
    """
    outside: list[str] = []
    blocks: list[str] = []
    fence = None
    body: list[str] = []
    directive = False
    for line in text.splitlines():
        m = _FENCE.match(line)
        if fence is None:
            if m and m.group(2)[0] in "`~":
                fence, directive, body = m.group(2), m.group(3).strip().startswith("{"), []
                if directive and m.group(3).strip().startswith(("{code", "{code-block")):
                    directive = False
                continue
            outside.append(line)
        else:
            if m and m.group(2).startswith(fence) and not m.group(3).strip():
                if not directive:
                    blocks.append("\n".join(body))
                fence = None
                continue
            body.append(line)
    return "\n".join(outside), blocks


def _plain_title(heading: str) -> str:
    """Markdown heading text -> the text the reader sees."""
    t = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # [text](link)
    t = re.sub(r"\{[a-z:-]+\}`([^`]*)`", r"\1", t)  # {role}`text`
    t = t.replace("`", "").replace("**", "").replace("*", "")
    t = re.sub(r"\s*\(\w[\w-]*\)=\s*$", "", t)  # trailing (label)=
    return t.strip()


@lru_cache(maxsize=None)
def book_titles() -> tuple[tuple[str, str], ...]:
    """((docname, title), ...) for every page of ``_toc.yml``."""
    out = []
    for doc in _toc_files():
        markdown, _ = _markdown_and_code(_source(doc))
        title = None
        for md in markdown:
            for line in md.splitlines():
                m = re.match(r"^#\s+(.+?)\s*#*\s*$", line)
                if m:
                    title = _plain_title(m.group(1))
                    break
            if title:
                break
        if not title:
            raise AssertionError(f"{_source(doc)}: no '# ' heading found (its page title)")
        out.append((doc, title))
    return tuple(out)


@lru_cache(maxsize=None)
def verbatim_tex_counts() -> dict[str, int]:
    """How often each RAW_TEX string occurs in what the book shows verbatim."""
    counts = dict.fromkeys(RAW_TEX, 0)
    for doc in _toc_files():
        _, verbatim = _markdown_and_code(_source(doc))
        for text in verbatim:
            for s in RAW_TEX:
                counts[s] += text.count(s)
    return counts


# --------------------------------------------------------------------------
# what the PDF contains
# --------------------------------------------------------------------------

_QUOTES = str.maketrans({"\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"'})


def _squash(text: str) -> str:
    """NFKC, straight quotes, no whitespace at all."""
    text = unicodedata.normalize("NFKC", text).translate(_QUOTES)
    return re.sub(r"\s+", "", text)


@pytest.fixture(scope="module")
def pdf():
    if not PDF.is_file():
        _skip_or_fail(f"{PDF} does not exist: run `make pdf` first")
    try:
        from pypdf import PdfReader
    except ImportError as exc:  # pinned in requirements.txt
        _skip_or_fail(f"pypdf not importable: {exc}")
    reader = PdfReader(PDF)
    pages = [page.extract_text() or "" for page in reader.pages]

    outline: list[str] = []

    def walk(items):
        for item in items:
            if isinstance(item, list):
                walk(item)
            else:
                outline.append(item.title)

    walk(reader.outline)
    return {"pages": pages, "outline": outline}


def test_pdf_has_pages(pdf):
    assert len(pdf["pages"]) > len(book_titles()), (
        f"{PDF} has {len(pdf['pages'])} pages for {len(book_titles())} book pages"
    )


@pytest.mark.parametrize("doc", [d for d, _ in book_titles()])
def test_page_title_in_pdf(pdf, doc):
    title = dict(book_titles())[doc]
    want = _squash(title)
    problems = []
    if not any(want in _squash(entry) for entry in pdf["outline"]):
        problems.append(
            f"not a bookmark (PDF outline has {len(pdf['outline'])} entries, "
            f"e.g. {pdf['outline'][:5]})"
        )
    if not any(want in _squash(text) for text in pdf["pages"]):
        problems.append("not in the text of any page")
    if problems:
        pytest.fail(f"{doc}: title {title!r} " + "; ".join(problems), pytrace=False)


def test_cover_and_page_numbered_contents(pdf):
    """Issue 26, item 5: a cover (the thesis, the authors, the commit) and contents whose page numbers are
    the sheets on which the outline says each book page starts."""
    cover = _squash(pdf["pages"][0])
    for words in ("Eqtami", "Event-BasedModelPredictiveControllers", "Builtfromcommit"):
        assert words in cover, f"the cover lacks {words!r}: {pdf['pages'][0][:300]!r}"
    contents = "".join(_squash(t) for t in pdf["pages"][1:4])
    assert "Contents" in contents
    from pypdf import PdfReader

    reader = PdfReader(PDF)
    starts = {}

    def walk(items):
        for item in items:
            if isinstance(item, list):
                walk(item)
            else:
                starts.setdefault(_squash(item.title).rstrip("#\u00b6"), reader.get_destination_page_number(item) + 1)

    walk(reader.outline)
    missing = []
    for _, title in book_titles():
        want = _squash(title)
        page = next((p for t, p in starts.items() if t.endswith(want)), None)
        if page is None or f"{want}{page}" not in contents:
            missing.append((title, page))
    assert not missing, f"contents without the right page number: {missing[:5]}"


@pytest.mark.parametrize("tex", RAW_TEX)
def test_no_raw_tex(pdf, tex):
    allowed = verbatim_tex_counts()[tex]
    hits = []
    for i, text in enumerate(pdf["pages"], start=1):
        for m in re.finditer(re.escape(tex), text):
            hits.append(f"page {i}: ...{text[max(0, m.start() - 60):m.end() + 60]!r}...")
    assert len(hits) <= allowed, (
        f"{tex!r} occurs {len(hits)} times in the PDF's text but only {allowed} times in "
        f"the book's code cells, outputs and code blocks: TeX printed untypeset "
        f"(MathJax not finished, or math outside $...$):\n  " + "\n  ".join(hits[:15])
    )


# --------------------------------------------------------------------------
# print_pdf waits on conditions (a tiny page, no book needed)
# --------------------------------------------------------------------------

# A stand-in for MathJax: its initial typeset (MathJax.startup.promise) ends
# after TYPESET_MS, putting the text TYPESET_DONE into the one formula; or never.
TYPESET_MS = 1500
_TINY_PAGE = """<!doctype html><html><head><meta charset="utf-8"><script>
window.MathJax = {startup: {promise: %s}};
</script></head><body><div class="bd-article"><span id="document-intro"></span><h1>Tiny</h1>
<p>Before <span class="math">x</span> after.</p></div></body></html>"""
_TYPESET = (
    "new Promise(r => setTimeout(() => {"
    " const c = document.createElement('mjx-container'); c.textContent = 'TYPESET_DONE';"
    " document.querySelector('span.math').replaceChildren(c); r(); }, %d))" % TYPESET_MS
)


def _tiny_site(tmp_path: Path, promise: str) -> Path:
    page = tmp_path / "_build" / "singlehtml" / "intro.html"
    page.parent.mkdir(parents=True)
    page.write_text(_TINY_PAGE % promise, encoding="utf-8")
    return page


def _chromium() -> str:
    try:
        import playwright.sync_api  # noqa: F401 - pinned in requirements.txt
        return build_pdf.find_chromium()
    except (ImportError, build_pdf.PdfBuildError) as exc:
        _skip_or_fail(f"cannot print: {exc}")


def test_print_waits_for_typeset(tmp_path):
    """The print starts once the (slow) typeset is done: its text is in the PDF."""
    chromium = _chromium()
    out = tmp_path / "tiny.pdf"
    t0 = time.monotonic()
    n_docs, n_math, _ = build_pdf.print_pdf(_tiny_site(tmp_path, _TYPESET), out, chromium,
                                            deadline=Deadline.start(120))
    assert time.monotonic() - t0 >= TYPESET_MS / 1000 * 0.8
    assert (n_docs, n_math) == (1, 1)
    from pypdf import PdfReader
    assert "TYPESET_DONE" in "".join(pg.extract_text() or "" for pg in PdfReader(out).pages)


def test_print_fails_at_its_deadline(tmp_path):
    """A typeset that never ends: no PDF, an error at the deadline that says what it waited for."""
    chromium = _chromium()
    out = tmp_path / "never.pdf"
    t0 = time.monotonic()
    with pytest.raises(build_pdf.PdfBuildError, match="MathJax typesetting not done"):
        build_pdf.print_pdf(_tiny_site(tmp_path, "new Promise(() => {})"), out, chromium,
                            deadline=Deadline.start(3))
    assert time.monotonic() - t0 < 60
    assert not out.exists()


def test_print_deadline_from_environment(monkeypatch):
    """The print's deadline scales with ETMPC_BROWSER_TIMEOUT; a bad value is a PdfBuildError naming it."""
    monkeypatch.setenv("ETMPC_BROWSER_TIMEOUT", "30")
    assert build_pdf.print_deadline().seconds == 30 * build_pdf.PDF_TIMEOUT_FACTOR
    monkeypatch.setenv("ETMPC_BROWSER_TIMEOUT", "soon")
    with pytest.raises(build_pdf.PdfBuildError, match="ETMPC_BROWSER_TIMEOUT"):
        build_pdf.print_deadline()
