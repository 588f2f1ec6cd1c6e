"""Build a PDF of the whole book, offline: Sphinx ``singlehtml`` + Chromium print.

Usage (from the repository root; ``make pdf`` runs exactly this)::

    .venv/bin/python book/_tools/build_pdf.py

Two steps:

1. ``jupyter-book build . --builder singlehtml -W -n --keep-going
   --path-output _build/pdf`` renders every page of ``_toc.yml`` into one HTML
   page, ``_build/pdf/_build/singlehtml/<root>.html``, from the committed,
   executed notebooks (``execute_notebooks: off``). It has its own Sphinx
   environment (``_build/pdf/_build/.doctrees``), so it never touches the one
   of ``make book`` (``_build/.doctrees``); a second run only re-reads changed
   pages.
2. That page is served on ``127.0.0.1`` (a local HTTP server; every other host
   is blocked, as in ``tests/test_browser.py``), opened in Debian's headless
   Chromium (``$CHROMIUM_PATH``, else ``/usr/bin/chromium``; never
   ``playwright install``), and printed with Playwright's ``page.pdf`` once
   MathJax has finished typesetting (``MathJax.startup.promise``), the web
   fonts are loaded, every image is decoded and no request is in flight: the
   page is opened at ``domcontentloaded`` and these conditions are polled
   (``local_browser.wait_until_ready``), never a fixed wait or "network idle".
   The whole print has one deadline, :data:`PDF_TIMEOUT_FACTOR` times
   ``$ETMPC_BROWSER_TIMEOUT`` (default 120 s, so 20 min: an upper bound for a
   busy machine; an idle one needs well under a minute). Print CSS (below) hides the
   navigation, sidebars and buttons, wraps code, starts every page of the
   book on a new sheet and keeps figures whole.

The PDF opens with a cover (title, the thesis it accompanies, the authors, the
commit and its date) and a contents page whose page numbers come from a first
print: the page is printed once, the sheet on which each book page starts is
read from that PDF's outline (pypdf), the numbers are written into the contents
and the page is printed again (the contents keep their length, so the numbers
hold).

The PDF is written to ``_build/pdf/etmpc-book.pdf`` (``--output``). The build
fails (exit status 1, reason on stderr) when a request leaves 127.0.0.1 or
fails, when MathJax reports an error or leaves a formula untypeset, when an
image does not load, or when something is wider than the printed text column
(it would be cut at the margin): a PDF with holes is not written.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from local_browser import (  # noqa: E402 - the same folder
    CHROMIUM_ARGS, IMAGE_PROBE, MATH_PROBE, MATH_SELECTOR, Deadline, RequestTracker, browser_timeout_s,
    offline_guard, serve, wait_until_ready)

REPO = Path(__file__).resolve().parents[2]
DEFAULT_WORK_DIR = REPO / "_build" / "pdf"
DEFAULT_OUTPUT = DEFAULT_WORK_DIR / "etmpc-book.pdf"


# Files the singlehtml page asks for that its builder never writes, served
# empty (any other missing file fails the build):
# - searchindex.js: the theme's search script; singlehtml has no search index;
# - sphinx-codeautolink.css: the extension adds it to every page but copies it
#   (and links code) only for the html/dirhtml builders.
KNOWN_ABSENT = {
    "/searchindex.js": "text/javascript",
    "/_static/sphinx-codeautolink.css": "text/css",
}

# The single page holds every page of the book (every formula, every image):
# its deadline, for opening, typesetting, checking and printing together, is
# this many times that of one page of the browser test ($ETMPC_BROWSER_TIMEOUT).
PDF_TIMEOUT_FACTOR = 10

# A4 with room for the page-number footer.
PAGE_WIDTH_MM = 210.0
MARGIN_MM = {"top": 16.0, "bottom": 18.0, "left": 14.0, "right": 14.0}
PDF_MARGIN = {side: f"{mm:g}mm" for side, mm in MARGIN_MM.items()}
# The page is laid out (and checked for overflow) at the printed text width,
# in CSS px (96 per inch): 182 mm -> 688 px.
PRINT_WIDTH_PX = round((PAGE_WIDTH_MM - MARGIN_MM["left"] - MARGIN_MM["right"]) / 25.4 * 96)
FOOTER_TEMPLATE = (
    '<div style="width:100%; font-size:8pt; color:#555; text-align:center; '
    'font-family:sans-serif;"><span class="pageNumber"></span> / '
    '<span class="totalPages"></span></div>'
)

# Print rules added to the page before printing (the book's own CSS is for
# the screen; pydata-sphinx-theme already hides some chrome with d-print-none).
PRINT_CSS = """
@media print {
  html { font-size: 10.5pt; }
  .bd-header, .bd-header-article, .bd-sidebar-primary, .bd-sidebar-secondary,
  .bd-footer, .bd-footer-article, .bd-footer-content, .prev-next-area,
  .header-article, #pst-back-to-top, .pst-scrollable-table-container + .headerlink,
  .headerlink, .copybtn, .search-button, .theme-switch-button,
  .sidebar-toggle, .ledger-filter, .skip-link, #pst-skip-link,
  #jb-print-docs-body {   /* the theme's print title and un-numbered contents: the cover and contents replace them */
    display: none !important;
  }
  .bd-container, .bd-container__inner, .bd-main, .bd-content,
  .bd-article-container, .bd-article, .bd-page-width {
    display: block !important;
    max-width: none !important;
    width: auto !important;
    margin: 0 !important;
    padding: 0 !important;
    overflow: visible !important;
  }
  /* Code and printed outputs wrap: nothing is cut at the right margin. */
  pre, .bd-article pre, .bd-article div.cell_input pre,
  div.highlight pre, div.output pre {
    white-space: pre-wrap !important;
    overflow-wrap: anywhere !important;
    overflow: visible !important;
    max-height: none !important;
    font-size: 8pt !important;
  }
  div.cell_output, div.output, .output_area, .highlight {
    overflow: visible !important;
    max-height: none !important;
  }
  /* Wide tables and display math shrink rather than overflow. */
  table { max-width: 100% !important; font-size: 8pt; }
  .pst-scrollable-table-container, .table-wrapper { overflow: visible !important; }
  mjx-container[display="true"] { overflow: visible !important; max-width: 100%; }
  img { max-width: 100% !important; height: auto !important; }
  /* Figures stay whole; long code, outputs and tables flow over pages (the
     theme's print rules, "avoid" on pre and div.highlight-*, would push a whole
     code cell to the next sheet and leave the rest of this one empty). */
  figure, img { break-inside: avoid; }
  pre, table, div.cell, div.cell_input, div.cell_output, .highlight,
  div[class*="highlight-"] {
    break-inside: auto !important;
  }
  tr, .admonition-title, .proof .admonition-title { break-inside: avoid; }
  p, li, pre { orphans: 3; widows: 3; }
  h1, h2, h3, h4, h5 { break-inside: avoid; break-after: avoid; }
  .etmpc-pdf-page-start { break-before: page; }
  /* the theme hides the article's first h1 in print (its print title repeats it); that title is hidden */
  .bd-main .bd-content .bd-article h1:first-of-type { display: block !important; }
  .etmpc-pdf-cover { break-after: page; text-align: center; padding-top: 30%; }
  .etmpc-pdf-cover .etmpc-pdf-title { font-size: 22pt; font-weight: bold; margin-bottom: 1.5em; }
  .etmpc-pdf-cover p { font-size: 12pt; margin: 0.6em 0; }
  .etmpc-pdf-contents { break-after: page; }
  .etmpc-pdf-contents ol { list-style: none; padding: 0; }
  .etmpc-pdf-contents li { display: flex; gap: 0.5em; margin: 0.25em 0; }
  .etmpc-pdf-contents li a { flex: 1 1 auto; }
  .etmpc-pdf-contents li .etmpc-pdf-pageno { flex: 0 0 3em; text-align: right; }
  a { color: inherit; text-decoration: none; }
}
"""

# Start each page of the book (singlehtml marks them <span id="document-...">)
# on a new sheet, and load every image eagerly.
_PREPARE_JS = r"""
(rootRel) => {
  // Links to "<root>.html#x" (how singlehtml writes some cross-references)
  // point at this very page: make them in-document links of the PDF.
  const selfPaths = new Set(['/', '/index.html', '/' + rootRel]);
  for (const a of document.querySelectorAll('a[href]')) {
    const url = new URL(a.getAttribute('href'), document.baseURI);
    if (url.origin === location.origin && selfPaths.has(url.pathname) && url.hash) {
      a.setAttribute('href', url.hash);
    }
  }
  for (const span of document.querySelectorAll('span[id^="document-"]')) {
    const next = span.nextElementSibling;
    if (next) next.classList.add('etmpc-pdf-page-start');
  }
  for (const img of document.images) {
    if (img.loading === 'lazy') img.loading = 'eager';
  }
  return document.querySelectorAll('span[id^="document-"]').length;
}
"""




# The cover and the contents, put before the first book page. The contents list
# the title (h1) of every book page, linked, with an empty page-number cell that
# _PAGE_NUMBERS_JS fills after the first print.
_FRONT_JS = r"""
(info) => {
  const art = document.querySelector('.bd-article') || document.body;
  const cover = document.createElement('section');
  cover.className = 'etmpc-pdf-cover';
  const h = document.createElement('div');     // not a heading: no bookmark of its own
  h.className = 'etmpc-pdf-title';
  h.textContent = info.title;
  cover.appendChild(h);
  for (const line of info.lines) {
    const p = document.createElement('p');
    p.textContent = line;
    cover.appendChild(p);
  }
  const contents = document.createElement('section');
  contents.className = 'etmpc-pdf-contents';
  const ch = document.createElement('h2');
  ch.textContent = 'Contents';
  contents.appendChild(ch);
  const ol = document.createElement('ol');
  const titles = [];
  // the root page (its first heading), then every page singlehtml marks with a span
  const starts = [];
  const first = art.querySelector('h1');
  if (first) starts.push([first.closest('section') || first, first]);
  for (const span of document.querySelectorAll('span[id^="document-"]')) {
    const sec = span.nextElementSibling;
    const head = sec && (sec.matches('h1, h2, h3, h4') ? sec : sec.querySelector('h1, h2, h3, h4'));
    if (head) starts.push([span, head]);
  }
  for (const [target, head] of starts) {
    const title = Array.from(head.childNodes).filter(n => !(n.classList && n.classList.contains('headerlink')))
      .map(n => n.textContent).join('').trim();
    const li = document.createElement('li');
    li.style.paddingLeft = `${Math.max(0, Number(head.tagName.slice(1)) - 2) * 1.5}em`;   // sub-pages indented
    const a = document.createElement('a');
    a.href = '#' + target.id;
    a.textContent = title;
    const no = document.createElement('span');
    no.className = 'etmpc-pdf-pageno';
    no.textContent = '\u2007\u2007\u2007';    // figure spaces: the width of three digits
    li.append(a, no);
    ol.appendChild(li);
    titles.push(title);
  }
  contents.appendChild(ol);
  art.prepend(cover, contents);
  return titles;
}
"""

_PAGE_NUMBERS_JS = r"""
(numbers) => {
  const cells = document.querySelectorAll('.etmpc-pdf-contents .etmpc-pdf-pageno');
  numbers.forEach((n, i) => { if (cells[i]) cells[i].textContent = String(n); });
  return cells.length;
}
"""


def front_matter(repo: Path) -> dict:
    """The cover's text: the book's title and authors (``_config.yml``), the thesis, the commit and its date."""
    import yaml

    from etmpc.analysis.artifacts import _git   # git read as for the sweeps' provenance (and make mutants)

    cfg = yaml.safe_load((repo / "_config.yml").read_text(encoding="utf-8"))
    commit = _git("rev-parse", "--short=12", "HEAD") or "unknown commit"
    if _git("status", "--porcelain", "--untracked-files=no", "--", "book", "etmpc"):
        commit += "+changes"
    date = _git("log", "-1", "--format=%cs") or "undated"
    return {"title": str(cfg.get("title", "etmpc-book")),
            "lines": ["An executable, tested companion to A. Eqtami, Event-Based Model Predictive Controllers,",
                      "PhD thesis, National Technical University of Athens, 2013",
                      str(cfg.get("author", "")),
                      f"Built from commit {commit} of {date}"]}


def start_pages(pdf: Path, titles: list[str]) -> list[int]:
    """The 1-based sheet on which each of ``titles`` starts, from the outline of ``pdf`` (pypdf).

    An outline entry matches a title when their texts agree without whitespace;
    the first match after the previous title's sheet is taken.

    Raises
    ------
    PdfBuildError
        If a title has no outline entry (the contents would show a wrong number).
    """
    from pypdf import PdfReader

    reader = PdfReader(pdf)
    entries: list[tuple[str, int]] = []

    def walk(items):
        for item in items:
            if isinstance(item, list):
                walk(item)
            else:
                # a heading's permalink ("#") is part of its bookmark's text
                entries.append(("".join(item.title.split()).rstrip("#\u00b6"),
                                reader.get_destination_page_number(item) + 1))

    walk(reader.outline)
    out, last = [], 0
    for title in titles:
        want = "".join(title.split())
        page = next((p for t, p in entries if p >= last and t.endswith(want)), None)
        if page is None:
            raise PdfBuildError(f"no bookmark for the book page {title!r}: its page number is unknown")
        out.append(page)
        last = page
    return out


# Anything that would be cut at the right margin: a block whose content is
# wider than itself, or any element (formula, image, table) reaching past the
# text column. Run in print media at the printed width.
_OVERFLOW_JS = r"""
() => {
  const art = document.querySelector('.bd-article') || document.body;
  const right = art.getBoundingClientRect().right;
  const sel = 'pre, table, mjx-container, img, figure, div.cell_output, div.output, ' +
              'div.highlight, dl, p, li';
  const blocks = new Set(['PRE', 'TABLE', 'DIV', 'FIGURE', 'DL', 'P', 'LI']);
  const out = [];
  for (const el of art.querySelectorAll(sel)) {
    const r = el.getBoundingClientRect();
    if (r.width === 0 && r.height === 0) continue;   // not displayed
    const wide = blocks.has(el.tagName) && el.scrollWidth > el.clientWidth + 1;
    if (wide || r.right > right + 1) {
      const what = (el.textContent || el.currentSrc || '').trim().slice(0, 80);
      out.push(`${el.tagName.toLowerCase()} (${Math.round(r.width)} px wide, ` +
               `scrollWidth ${el.scrollWidth}): ${what}`);
    }
  }
  return out;
}
"""


class PdfBuildError(RuntimeError):
    """The PDF could not be built; the message says which step and why."""


@dataclass(frozen=True)
class PdfBuild:
    """What one build produced.

    Attributes
    ----------
    pdf : Path
        The PDF written.
    html : Path
        The single HTML page it was printed from.
    pages_in_book : int
        Book pages (``_toc.yml`` entries after the root) in the single page.
    math_elements : int
        Formulas MathJax typeset.
    images : int
        Images loaded.
    html_seconds, print_seconds : float
        Wall-clock time of the ``singlehtml`` build and of the print.
    """

    pdf: Path
    html: Path
    pages_in_book: int
    math_elements: int
    images: int
    html_seconds: float
    print_seconds: float


def _log(msg: str) -> None:
    print(f"build_pdf: {msg}", file=sys.stderr, flush=True)


def find_chromium() -> str:
    """Return the Chromium executable: ``$CHROMIUM_PATH``, else ``/usr/bin/chromium``.

    Raises
    ------
    PdfBuildError
        If it is not an executable file (install Debian's package with
        ``apt-get install -y chromium``, or set ``CHROMIUM_PATH``; never
        ``playwright install``).
    """
    candidate = os.environ.get("CHROMIUM_PATH") or "/usr/bin/chromium"
    if os.path.isfile(candidate) and os.access(candidate, os.X_OK):
        return candidate
    found = shutil.which("chromium")
    if found and not os.environ.get("CHROMIUM_PATH"):
        return found
    raise PdfBuildError(
        f"Chromium not found at {candidate!r}: set CHROMIUM_PATH or run "
        "`apt-get install -y chromium` (never `playwright install`)"
    )


def _root_docname(repo: Path) -> str:
    import yaml

    toc = yaml.safe_load((repo / "_toc.yml").read_text(encoding="utf-8"))
    return str(toc["root"]).removesuffix(".md").removesuffix(".ipynb")


def build_singlehtml(repo: Path, work_dir: Path) -> Path:
    """Run ``jupyter-book build --builder singlehtml`` into ``work_dir``.

    Warnings fail the build (``-W -n --keep-going``), as in ``make book``.

    Returns
    -------
    Path
        The single HTML page (``<work_dir>/_build/singlehtml/<root>.html``).
    """
    jb = Path(sys.executable).with_name("jupyter-book")
    if not jb.is_file():
        raise PdfBuildError(
            f"{jb} not found: run this script with the project's venv python "
            "(.venv/bin/python), where requirements.txt installs jupyter-book"
        )
    cmd = [
        str(jb), "build", str(repo), "--builder", "singlehtml",
        "--path-output", str(work_dir), "-W", "-n", "--keep-going",
    ]
    _log("$ " + " ".join(cmd))
    proc = subprocess.run(cmd, cwd=repo, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout[-6000:])
        raise PdfBuildError(
            f"the singlehtml build failed (exit status {proc.returncode}); "
            "its output is above"
        )
    page = work_dir / "_build" / "singlehtml" / f"{_root_docname(repo)}.html"
    if not page.is_file():
        raise PdfBuildError(f"the singlehtml build did not write {page}")
    return page


def print_deadline() -> Deadline:
    """The deadline of one print: :data:`PDF_TIMEOUT_FACTOR` x ``$ETMPC_BROWSER_TIMEOUT`` from now.

    Raises
    ------
    PdfBuildError
        If ``$ETMPC_BROWSER_TIMEOUT`` is not a positive number of seconds.
    """
    try:
        return Deadline.start(PDF_TIMEOUT_FACTOR * browser_timeout_s())
    except ValueError as exc:
        raise PdfBuildError(str(exc)) from None


def print_pdf(html: Path, pdf: Path, chromium: str, deadline: Deadline | None = None) -> tuple[int, int, int]:
    """Print the single HTML page ``html`` to ``pdf`` with headless Chromium.

    ``deadline`` (default :func:`print_deadline`) bounds the whole print: every
    wait polls its condition until then.

    Returns
    -------
    tuple of int
        (book pages in the single page, formulas typeset, images loaded).

    Raises
    ------
    PdfBuildError
        If a request leaves 127.0.0.1 or fails, MathJax errs or leaves a
        formula untypeset, an image does not load, or an element is wider
        than the printed text column.
    """
    from playwright.sync_api import sync_playwright

    site = html.parent
    while site.name != "singlehtml" and site != site.parent:
        site = site.parent
    rel = html.relative_to(site).as_posix()
    deadline = print_deadline() if deadline is None else deadline
    problems: list[str] = []
    offline: list[str] = []
    failed: list[str] = []

    with tempfile.TemporaryDirectory(prefix="etmpc-pdf-chromium-") as tmp, \
            serve(site, html) as base_url, sync_playwright() as p:
        env = dict(os.environ, HOME=tmp, XDG_CONFIG_HOME=tmp, XDG_CACHE_HOME=tmp)
        browser = p.chromium.launch(executable_path=chromium, headless=True,
                                    args=CHROMIUM_ARGS, env=env)
        try:
            context = browser.new_context(
                viewport={"width": PRINT_WIDTH_PX, "height": 1000}, color_scheme="light",
                reduced_motion="reduce", service_workers="block",
            )
            context.set_default_timeout(deadline.remaining_ms())

            def known_absent(route) -> bool:
                path = urlsplit(route.request.url).path
                if path in KNOWN_ABSENT and not (site / path.lstrip("/")).is_file():
                    route.fulfill(status=200, content_type=KNOWN_ABSENT[path], body="")
                    return True
                return False

            context.route("**/*", offline_guard(offline, fulfil=known_absent))
            page = context.new_page()
            requests = RequestTracker().attach(page)  # .failed: local requests that failed
            page.on("response", lambda r: failed.append(f"HTTP {r.status} {r.url}")
                    if r.status >= 400 else None)
            page.emulate_media(media="print")
            _log(f"opening {rel} as {base_url}/")
            page.goto(f"{base_url}/", wait_until="domcontentloaded", timeout=deadline.remaining_ms())
            page.add_style_tag(content=PRINT_CSS)
            n_docs = page.evaluate(_PREPARE_JS, rel)
            titles = page.evaluate(_FRONT_JS, front_matter(REPO))
            _log("waiting for the page: MathJax typesetting, images, fonts "
                 f"(deadline {deadline.seconds:.0f} s)")
            ready = wait_until_ready(page, deadline, requests)
            if ready.gave_up:
                raise PdfBuildError(ready.describe())
            if not ready.ok:
                problems.append(ready.describe())
            _log(f"page ready after {ready.seconds:.1f} s" if ready.ok else ready.describe())
            mj = (page.evaluate(MATH_PROBE, [MATH_SELECTOR, deadline.remaining_ms()])
                  if page.locator(MATH_SELECTOR).count() else
                  {"ok": True, "mathElements": 0, "bad": [], "merrors": []})
            if not mj["ok"]:
                problems.append(f"MathJax: {mj['error']}")
            else:
                if mj["bad"]:
                    problems.append(f"formulas not typeset exactly once: {mj['bad'][:10]}")
                if mj["merrors"]:
                    problems.append(f"MathJax errors: {mj['merrors'][:10]}")
                if mj.get("fontErrors"):
                    problems.append(f"web fonts failed to load: {mj['fontErrors']}")
            n_images = page.evaluate("document.images.length")
            broken = page.evaluate(IMAGE_PROBE, deadline.remaining_ms())
            if broken:
                problems.append("images not loaded: " + str(
                    [b["src"] + (" (timed out)" if b["timedOut"] else "") for b in broken][:10]))
            overflow = page.evaluate(_OVERFLOW_JS)
            if overflow:
                problems.append(
                    f"{len(overflow)} elements wider than the printed text width "
                    f"({PRINT_WIDTH_PX} px), would be clipped: {overflow[:10]}"
                )
            # Anything fetched lazily after the first look (a MathJax extension,
            # a font) has finished too, so that its failure counts.
            if ready.ok:
                settled = wait_until_ready(page, deadline, requests)
                if not settled.ok:
                    problems.append("after the checks: " + settled.describe())
            failed.extend(requests.failed)
            if offline:
                problems.append(f"requests leaving 127.0.0.1: {sorted(set(offline))[:10]}")
            if failed:
                problems.append(f"failed requests: {failed[:10]}")
            if problems:
                raise PdfBuildError("not printing: " + "; ".join(problems))
            _log(f"printing {mj.get('mathElements', 0)} formulas, "
                 f"{n_images} images to {pdf}")
            pdf.parent.mkdir(parents=True, exist_ok=True)
            page.set_default_timeout(deadline.remaining_ms())
            tmp_pdf = pdf.with_name(pdf.name + ".part")
            options = dict(format="A4", margin=PDF_MARGIN, print_background=True, display_header_footer=True,
                           header_template="<span></span>", footer_template=FOOTER_TEMPLATE,
                           outline=True, tagged=True)
            page.pdf(path=str(tmp_pdf), **options)        # first print: where each page starts
            page.evaluate(_PAGE_NUMBERS_JS, start_pages(tmp_pdf, titles))
            page.pdf(path=str(tmp_pdf), **options)
            tmp_pdf.replace(pdf)
            context.close()
        finally:
            browser.close()
    return n_docs, mj.get("mathElements", 0), n_images


def build_pdf(output: Path = DEFAULT_OUTPUT, work_dir: Path = DEFAULT_WORK_DIR,
              skip_html: bool = False) -> PdfBuild:
    """Build the singlehtml page (unless ``skip_html``) and print it to ``output``."""
    chromium = find_chromium()
    print_deadline()  # a bad $ETMPC_BROWSER_TIMEOUT fails now, not after the HTML build
    t0 = time.perf_counter()
    if skip_html:
        html = work_dir / "_build" / "singlehtml" / f"{_root_docname(REPO)}.html"
        if not html.is_file():
            raise PdfBuildError(f"--skip-html given but {html} does not exist")
    else:
        html = build_singlehtml(REPO, work_dir)
    t1 = time.perf_counter()
    n_docs, n_math, n_img = print_pdf(html, output, chromium)
    t2 = time.perf_counter()
    return PdfBuild(pdf=output, html=html, pages_in_book=n_docs, math_elements=n_math,
                    images=n_img, html_seconds=t1 - t0, print_seconds=t2 - t1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT,
                        help="the PDF to write (default: %(default)s)")
    parser.add_argument("--work-dir", type=Path, default=DEFAULT_WORK_DIR,
                        help="jupyter-book --path-output for the singlehtml build "
                             "(default: %(default)s)")
    parser.add_argument("--skip-html", action="store_true",
                        help="print the existing singlehtml page, do not rebuild it")
    args = parser.parse_args(argv)
    try:
        res = build_pdf(args.output.resolve(), args.work_dir.resolve(), args.skip_html)
    except PdfBuildError as exc:
        _log(f"error: {exc}")
        return 1
    except Exception as exc:  # Playwright's errors and timeouts
        if type(exc).__module__.startswith("playwright"):
            _log(f"error: Chromium/Playwright: {exc}")
            return 1
        raise
    size_mb = res.pdf.stat().st_size / 1e6
    _log(f"wrote {res.pdf} ({size_mb:.1f} MB): {res.pages_in_book} book pages, "
         f"{res.math_elements} formulas, {res.images} images; singlehtml "
         f"{res.html_seconds:.0f} s, print {res.print_seconds:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
