"""Render every page of the built book in headless Chromium and check it.

For each HTML page under ``_build/html`` (override with ``ETMPC_HTML_DIR``):

* every request succeeds (no ``requestfailed``, no HTTP status >= 400);
* no request goes anywhere but the local test server on 127.0.0.1 (the book
  must render offline: MathJax and fonts are vendored in ``_vendor/``);
* no uncaught JavaScript exception;
* if the page has math (``span.math`` / ``div.math`` as emitted by Sphinx's
  mathjax renderer and myst-nb ``text/latex`` outputs), MathJax loads, finishes
  its initial typeset, renders each math element into exactly one
  ``mjx-container``, produces no ``mjx-merror`` and no undefined macro (which
  MathJax's noundefined extension would show as red text), and its web fonts
  load;
* no TeX is left as plain text outside code (``\\begin{..}``, ``$$``, ``\\(``,
  ``\\[``), e.g. from an ``align`` block without myst's ``amsmath`` extension;
* every ``<img>`` loads (``complete && naturalWidth > 0``);
* nothing scrolls sideways at a 1280 x 900 viewport: no code cell and no output
  area has ``scrollWidth > clientWidth`` (code lines stay within 79 characters,
  printed outputs wrap).

One full-page screenshot of a chapter page is written to
``<html dir>/../screenshot_<name>.png`` (i.e. ``_build/`` by default).

Chromium comes from Debian (``apt-get install chromium``), never from
``playwright install``. Its path is ``$CHROMIUM_PATH`` or ``/usr/bin/chromium``.
Without it these tests are skipped, except under CI (``CI`` set), where they fail.

Waiting: a page is opened at ``domcontentloaded``; then the checks wait on
conditions (the load event, every image complete, MathJax's initial typeset,
the web fonts, no request in flight: ``local_browser.wait_until_ready``),
polled until one deadline per page, ``$ETMPC_BROWSER_TIMEOUT`` seconds
(default 120 s). Nothing waits on "network idle" or a fixed time, so a busy
machine makes the test slower, not red. One Chromium serves the whole session.
"""

from __future__ import annotations

import contextlib
import http.server
import os
import re
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "book" / "_tools"))
from local_browser import (  # noqa: E402 - shared with book/_tools/build_pdf.py
    CHROMIUM_ARGS, IMAGE_PROBE, MATH_PROBE, MATH_SELECTOR, TIMEOUT_ENV, Deadline, RequestTracker,
    browser_timeout_s, is_local, offline_guard, serve, wait_until_ready)
HTML_DIR = Path(os.environ.get("ETMPC_HTML_DIR") or REPO / "_build" / "html").resolve()
SCREENSHOT_DIR = HTML_DIR.parent

EXCLUDED_PAGES = {"search.html", "genindex.html"}
_MATH_CLASS_RE = re.compile(r'<(?:span|div)\b[^>]*\bclass="(?:[^"]*\s)?math(?:\s[^"]*)?"')

# Uncaught page errors that are known, harmless upstream bugs. Keep this list
# short and specific: anything else fails the page.
KNOWN_HARMLESS_JS_ERRORS = [
    # jupyter-book 1.0.4 + sphinx-thebe 0.3.1 on Sphinx 7.4 emit the inline
    # `const THEBE_JS_URL = ...` <script> twice in every page's <head>; the
    # second copy throws, the first one already defined the constants.
    re.compile(r"^Identifier '(THEBE_JS_URL|thebe_selector\w*)' has already been declared$"),
]

VIEWPORT = {"width": 1280, "height": 900}


def _ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def _collect_pages() -> list[str]:
    if not HTML_DIR.is_dir():
        return []
    pages = []
    for path in HTML_DIR.rglob("*.html"):
        rel = path.relative_to(HTML_DIR)
        # _static/, _sources/, _images/, _sphinx_design_static/, .doctrees ...
        if any(part.startswith(("_", ".")) for part in rel.parts[:-1]):
            continue
        if rel.as_posix() in EXCLUDED_PAGES:
            continue
        pages.append(rel.as_posix())
    return sorted(pages)


def _pick_screenshot_page(pages: list[str]) -> str | None:
    for rel in pages:
        if "ch02" in rel:
            return rel
    for rel in pages:
        text = (HTML_DIR / rel).read_text(encoding="utf-8", errors="replace")
        if _MATH_CLASS_RE.search(text):
            return rel
    return pages[0] if pages else None


PAGES = _collect_pages()
SCREENSHOT_PAGE = _pick_screenshot_page(PAGES)


# --------------------------------------------------------------------------
# fixtures
# --------------------------------------------------------------------------


@pytest.fixture(scope="session")
def chromium_path() -> str:
    candidate = os.environ.get("CHROMIUM_PATH") or "/usr/bin/chromium"
    if not (os.path.isfile(candidate) and os.access(candidate, os.X_OK)):
        found = shutil.which("chromium")
        if found and not os.environ.get("CHROMIUM_PATH"):
            candidate = found
        else:
            reason = (
                f"Chromium not found at {candidate!r} (set CHROMIUM_PATH or "
                "`apt-get install -y chromium`; never `playwright install`)"
            )
            if _ci():
                pytest.fail(reason + " -- required when CI is set", pytrace=False)
            pytest.skip(reason)
    return candidate


@pytest.fixture(scope="session")
def timeout_s() -> float:
    """The deadline of one page, in seconds (``$ETMPC_BROWSER_TIMEOUT``, default 120)."""
    try:
        return browser_timeout_s()
    except ValueError as exc:
        pytest.fail(str(exc), pytrace=False)


def _new_context(browser, timeout_s: float, **kwargs):
    """A fresh context (cookies, cache) whose every Playwright call may take up to ``timeout_s``."""
    context = browser.new_context(viewport=VIEWPORT, service_workers="block", **kwargs)
    context.set_default_timeout(timeout_s * 1000)
    return context


@contextlib.contextmanager
def _ready_page(browser, base_url: str, rel: str, timeout_s: float, viewport: dict):
    """A page of the book at ``viewport``, opened and ready (load, images, MathJax, fonts), closed after."""
    deadline = Deadline.start(timeout_s)
    context = browser.new_context(viewport=viewport, service_workers="block")
    context.set_default_timeout(timeout_s * 1000)
    try:
        page = context.new_page()
        requests = RequestTracker().attach(page)
        page.goto(f"{base_url}/{rel}", wait_until="domcontentloaded", timeout=deadline.remaining_ms())
        ready = wait_until_ready(page, deadline, requests)
        assert ready.ok, ready.describe()
        yield page
    finally:
        context.close()


@pytest.fixture(scope="session")
def base_url():
    if not HTML_DIR.is_dir():
        pytest.fail(f"{HTML_DIR} does not exist: run `make book` first", pytrace=False)
    with serve(HTML_DIR) as url:
        yield url


@pytest.fixture(scope="session")
def browser(chromium_path):
    try:
        from playwright import sync_api
    except ImportError as exc:  # it is pinned in requirements.txt
        reason = f"playwright (Python package) not importable: {exc}"
        if _ci():
            pytest.fail(reason + " -- required when CI is set", pytrace=False)
        pytest.skip(reason)
    with tempfile.TemporaryDirectory(prefix="etmpc-chromium-") as tmp:
        # XDG/HOME dirs keep Chromium from touching the real profile/cache.
        env = dict(os.environ, HOME=tmp, XDG_CONFIG_HOME=tmp, XDG_CACHE_HOME=tmp)
        with sync_api.sync_playwright() as p:
            b = p.chromium.launch(
                executable_path=chromium_path,
                headless=True,
                args=CHROMIUM_ARGS,
                env=env,
            )
            try:
                yield b
            finally:
                b.close()


# --------------------------------------------------------------------------
# in-page probes (MATH_PROBE and IMAGE_PROBE: local_browser.py)
# --------------------------------------------------------------------------

# TeX that reached the reader as plain text: e.g. a top-level \begin{align}
# without myst's "amsmath" extension, or \(..\) in a page without MathJax.
_RAW_TEX_PROBE = r"""
() => {
  const skip = 'pre, code, kbd, samp, script, style, noscript, textarea, template, ' +
               'mjx-container, .math, .highlight, .sig';   // .sig: a signature's code (defaults)
  // TeX left untypeset, and a Markdown table shown as text (| --- | rows, a $\ of its TeX)
  const re = /\\(begin|end)\{[A-Za-z*]+\}|\$\$|\\\(|\\\)|\\\[|\\\]|\|\s*(---|—)\s*\||\$\\/;
  const hits = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  let node;
  while ((node = walker.nextNode()) !== null) {
    const el = node.parentElement;
    if (!el || el.closest(skip)) continue;
    if (re.test(node.nodeValue)) hits.push(node.nodeValue.trim().slice(0, 120));
  }
  return hits;
}
"""



# A cross-reference to an unnumbered target renders as its bare kind ("Assumption ").
_EMPTY_XREF_PROBE = r"""
() => Array.from(document.querySelectorAll('article a, .bd-article a'))
  .map(a => (a.textContent || '').trim())
  .filter(t => /^(Assumption|Proposition|Theorem|Lemma|Definition|Corollary|Remark|Algorithm|Figure|Fig\.|Table)$/
    .test(t) || t === 'Equation')
"""

# Code cells and output areas that would need a horizontal scroll bar.
_OVERFLOW_PROBE = """
() => {
  const sel = ['div.cell_input pre', 'div.cell_output pre', 'div.cell_output .output',
               'div.highlight pre', 'div.output pre'].join(', ');
  return Array.from(document.querySelectorAll(sel))
    .filter(el => el.scrollWidth > el.clientWidth + 1)
    .map(el => {
      const line = (el.textContent || '').split('\\n')
        .reduce((a, b) => (b.length > a.length ? b : a), '');
      return `${el.tagName.toLowerCase()}.${(el.className || '').split(' ')[0]}: ` +
             `${el.scrollWidth} > ${el.clientWidth} px, longest line ` +
             `${line.length} chars: ${line.slice(0, 60)}`;
    });
}
"""


# --------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------

# A 1x1 PNG, and pages whose readiness comes late: a slow image (the server
# holds it back) and a stand-in for MathJax whose initial typeset takes a while
# or never ends. wait_until_ready must wait for each and only for them.
_PNG_1PX = bytes.fromhex(
    "89504e470d0a1a0a0000000d49484452000000010000000108060000001f15c489"
    "0000000b49444154789c6360000200000500017a5eab3f0000000049454e44ae426082"
)
SLOW_S = 1.5
_FAKE_MATHJAX = "<script>window.MathJax = {startup: {promise: %s}};</script>"
_SLOW_PAGES = {
    "/slow.html": (
        "<!doctype html><html><head>"
        + _FAKE_MATHJAX % f"new Promise(r => setTimeout(r, {SLOW_S * 1000:.0f}))"
        + '</head><body><p><span class="math">x</span></p><img src="slow.png" loading="lazy"'
        ' style="margin-top:3000px"></body></html>'
    ),
    "/never.html": (
        "<!doctype html><html><head>" + _FAKE_MATHJAX % "new Promise(() => {})"
        + '</head><body><p><span class="math">x</span></p></body></html>'
    ),
}


class _SlowHandler(http.server.BaseHTTPRequestHandler):
    def do_GET(self):  # noqa: N802 - stdlib name
        if self.path == "/slow.png":
            time.sleep(SLOW_S)
            body, ctype = _PNG_1PX, "image/png"
        elif self.path in _SLOW_PAGES:
            body, ctype = _SLOW_PAGES[self.path].encode(), "text/html"
        else:
            self.send_error(404)
            return
        self.send_response(200)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format, *args):  # noqa: A002 - stdlib signature
        pass


@pytest.fixture(scope="module")
def slow_site():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _SlowHandler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, name="slow-http", daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)


def test_browser_timeout_from_environment(monkeypatch):
    """ETMPC_BROWSER_TIMEOUT sets the deadline; a bad value is an error that names the variable."""
    monkeypatch.delenv(TIMEOUT_ENV, raising=False)
    assert browser_timeout_s() == 120.0
    monkeypatch.setenv(TIMEOUT_ENV, " 300 ")
    assert browser_timeout_s() == 300.0
    for bad in ("abc", "0", "-5", "inf", "nan"):
        monkeypatch.setenv(TIMEOUT_ENV, bad)
        with pytest.raises(ValueError, match=TIMEOUT_ENV):
            browser_timeout_s()


def test_wait_until_ready_waits_for_image_and_typeset(browser, slow_site):
    """Opened at domcontentloaded, the page is ready only once the slow image and the typeset are done."""
    context = _new_context(browser, 60)
    try:
        page = context.new_page()
        requests = RequestTracker().attach(page)
        page.goto(f"{slow_site}/slow.html", wait_until="domcontentloaded")
        ready = wait_until_ready(page, Deadline.start(60), requests)
        assert ready.ok, ready.describe()
        assert ready.seconds >= SLOW_S * 0.8, ready
        state = page.evaluate(
            "() => [document.images[0].complete, document.images[0].naturalWidth, window.__etmpcMathJax,"
            " document.readyState]")
        assert state == [True, 1, "done", "complete"]
        assert page.evaluate(IMAGE_PROBE, 1000) == []
    finally:
        context.close()


def test_wait_until_ready_stops_at_the_deadline(browser, slow_site):
    """A typeset that never ends fails at the deadline (not earlier, not a fixed 30 s) and says what is missing."""
    context = _new_context(browser, 60)
    try:
        page = context.new_page()
        requests = RequestTracker().attach(page)
        page.goto(f"{slow_site}/never.html", wait_until="domcontentloaded")
        t0 = time.monotonic()
        ready = wait_until_ready(page, Deadline.start(2.0), requests)
        waited = time.monotonic() - t0
        assert not ready.ok and ready.gave_up is None
        assert 1.9 <= waited < 15, waited
        assert any("MathJax typesetting not done (pending)" in m for m in ready.missing), ready.missing
        assert "ETMPC_BROWSER_TIMEOUT" in ready.describe()
    finally:
        context.close()


if PAGES:

    @pytest.mark.parametrize("rel", PAGES)
    def test_page_renders_offline(rel, browser, base_url, timeout_s):
        problems: list[str] = []
        offline: list[str] = []
        bad_status: list[str] = []
        js_errors: list[str] = []
        console_errors: list[str] = []

        deadline = Deadline.start(timeout_s)
        context = _new_context(browser, timeout_s, color_scheme="light", reduced_motion="reduce")
        try:

            context.route("**/*", offline_guard(offline))
            page = context.new_page()
            requests = RequestTracker().attach(page)  # .failed: local requests that failed
            failed = requests.failed
            page.on(
                "response",
                lambda r: bad_status.append(f"{r.status} {r.url}") if r.status >= 400 else None,
            )
            page.on("websocket", lambda ws: None if is_local(ws.url) else offline.append(ws.url))
            page.on(
                "pageerror",
                lambda exc: None
                if any(rx.search(str(exc)) for rx in KNOWN_HARMLESS_JS_ERRORS)
                else js_errors.append(str(exc)),
            )
            page.on(
                "console",
                lambda m: console_errors.append(m.text) if m.type == "error" else None,
            )

            url = f"{base_url}/{rel}"
            response = page.goto(url, wait_until="domcontentloaded", timeout=deadline.remaining_ms())
            if response is None or not response.ok:
                problems.append(
                    f"page itself: {response.status if response else 'no response'} {url}"
                )
            ready = wait_until_ready(page, deadline, requests)
            if not ready.ok:
                problems.append(ready.describe())

            n_math = page.locator(MATH_SELECTOR).count()
            if n_math:
                if ready.gave_up or not ready.state["mathjaxScripts"]:
                    # Do not sit out the deadline when MathJax cannot come.
                    res = {"ok": False, "error": ready.gave_up or "no MathJax script in the page"}
                else:
                    res = page.evaluate(MATH_PROBE, [MATH_SELECTOR, deadline.remaining_ms()])
                if not res["ok"]:
                    problems.append(f"MathJax: {res['error']} ({n_math} math elements on page)")
                else:
                    if res["containers"] != res["mathElements"] or res["bad"]:
                        problems.append(
                            f"MathJax rendered {res['containers']} mjx-container for "
                            f"{res['mathElements']} math elements; elements without exactly "
                            f"one container: {res['bad'][:10]}"
                        )
                    if res["merrors"]:
                        problems.append(f"MathJax mjx-merror: {res['merrors'][:10]}")
                    if res["undefinedMacros"]:
                        problems.append(
                            f"undefined TeX macros: {sorted(set(res['undefinedMacros']))}"
                        )
                    if res["fontErrors"]:
                        problems.append(f"web fonts failed to load: {res['fontErrors']}")

            raw_tex = page.evaluate(_RAW_TEX_PROBE)
            if raw_tex:
                problems.append(f"unrendered TeX in page text: {raw_tex[:10]}")

            empty_refs = page.evaluate(_EMPTY_XREF_PROBE)
            if empty_refs:
                problems.append(f"cross-references without a number or a title: {empty_refs[:10]}")

            broken_imgs = page.evaluate(IMAGE_PROBE, deadline.remaining_ms())
            if broken_imgs:
                srcs = [
                    b["src"] + (" (timed out)" if b["timedOut"] else "") for b in broken_imgs
                ]
                problems.append(f"images not loaded (complete && naturalWidth > 0): {srcs}")

            overflow = page.evaluate(_OVERFLOW_PROBE)
            if overflow:
                problems.append(f"sideways scrolling at 1280x900: {overflow[:10]}")

            if rel == SCREENSHOT_PAGE:
                name = rel[: -len(".html")].replace("/", "_")
                SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(SCREENSHOT_DIR / f"screenshot_{name}.png"), full_page=True)
            # Anything fetched lazily after the first look (a MathJax extension,
            # a font) has finished too, so that its failure counts.
            if ready.ok:
                settled = wait_until_ready(page, deadline, requests)
                if not settled.ok:
                    problems.append("after the checks: " + settled.describe())
        finally:
            context.close()

        if offline:
            problems.append(f"requests leaving 127.0.0.1 (book must be offline): {sorted(set(offline))}")
        if failed:
            problems.append(f"failed requests: {failed}")
        if bad_status:
            problems.append(f"HTTP status >= 400: {bad_status}")
        if js_errors:
            problems.append(f"uncaught JavaScript errors: {js_errors}")
        if problems:
            if console_errors:
                problems.append(f"(console errors: {console_errors[:10]})")
            pytest.fail(f"{rel}:\n  - " + "\n  - ".join(problems), pytrace=False)

else:

    def test_book_pages_present():
        if not HTML_DIR.is_dir():
            pytest.fail(f"{HTML_DIR} does not exist: run `make book` first", pytrace=False)
        pytest.fail(
            f"no HTML pages found under {HTML_DIR} (excluding {sorted(EXCLUDED_PAGES)} and "
            "_static/, _sources/ ...): run `make book` first",
            pytrace=False,
        )


if (HTML_DIR / "book" / "ledger.html").is_file():

    def test_ledger_table_filters_and_sorts(browser, base_url, timeout_s):
        """The entries table of the ledger page: the search box, the status menu and a sort (book/_js/ledger.js)."""
        with _ready_page(browser, base_url, "book/ledger.html", timeout_s, VIEWPORT) as page:
            rows = "table.ledger-entries tbody tr"
            total = page.locator(rows).count()
            assert total > 10
            page.fill(".ledger-filter input[type=search]", "ch02.mu")
            shown = page.eval_on_selector_all(f"{rows}:not([hidden])", "rs => rs.map(r => r.textContent)")
            assert 1 <= len(shown) < total and all("ch02.mu" in t for t in shown)
            page.fill(".ledger-filter input[type=search]", "")
            page.select_option(".ledger-filter select[aria-label='show one status']", "reproduced")
            st = page.eval_on_selector_all(f"{rows}:not([hidden]) .ledger-status", "es => es.map(e => e.textContent)")
            assert st and set(st) == {"reproduced"}
            page.select_option(".ledger-filter select[aria-label='show one status']", "")
            assert page.locator(f"{rows}:not([hidden])").count() == total
            page.click("table.ledger-entries thead th >> nth=3")     # sort by status
            st = page.eval_on_selector_all(f"{rows} .ledger-status", "es => es.map(e => e.textContent)")
            assert st == sorted(st)
            assert page.locator("#ledger-chapter-2").count() == 1    # the chapter pages link here
            # ... and it sits in Chapter 2's first row (a <span> in a <tr> is moved out of the table)
            for ch in range(1, 11):
                row = page.eval_on_selector(f"#ledger-chapter-{ch}", "el => (el.closest('tr') || {}).id || null")
                assert row is not None and row.startswith(f"ledger-ch{ch:02d}-"), (
                    f"#ledger-chapter-{ch} is not in a row of Chapter {ch} (it is in {row!r})")
            # the chapter menu, and the filters in the address
            page.select_option(".ledger-filter select[aria-label='show one chapter']", "2")
            ids = page.eval_on_selector_all(f"{rows}:not([hidden])", "rs => rs.map(r => r.id)")
            assert ids and all(i.startswith("ledger-ch02-") for i in ids)
            assert "chapter=2" in page.url
            page.goto(f"{base_url}/book/ledger.html?status=differs&chapter=2", wait_until="domcontentloaded")
            page.wait_for_selector(".ledger-filter")
            shown = page.eval_on_selector_all(
                f"{rows}:not([hidden])", "rs => rs.map(r => [r.id, r.querySelector('.ledger-status').textContent])")
            assert shown and all(i.startswith("ledger-ch02-") and st == "differs" for i, st in shown)
            # a count of the summary shows its entries
            page.click("table.ledger-summary td.ledger-count-link >> nth=0")
            status = page.eval_on_selector(".ledger-filter select[aria-label='show one status']", "s => s.value")
            assert status and f"status={status}" in page.url

    def test_ledger_layout_full_width_sticky_header_and_cards(browser, base_url, timeout_s):
        """Issue 26: the ledger uses the page's width (no empty right rail), its header stays below the
        theme's sticky bar when the page scrolls, no formula is clipped (they scroll in their cells), long
        notes are one click away, and below 700 px every entry is a card that fits the screen."""
        for width in (1280, 390):
            with _ready_page(browser, base_url, "book/ledger.html", timeout_s, {"width": width, "height": 900}) \
                    as page:
                info = page.evaluate(_LEDGER_LAYOUT_PROBE)
                assert info["docWidth"] <= width + 1, f"the ledger scrolls sideways at {width} px: {info}"
                assert info["clippedMath"] == 0, info
                assert info["cutBadges"] == 0, info
                assert info["clamped"] > 10 and info["buttons"] == info["clamped"], info
                if width == 1280:
                    assert info["tableWidth"] > 900, f"the entries table is squeezed: {info}"
                    assert not info["rightRail"], info
                    assert abs(info["headerTop"] - info["barBottom"]) <= 2, f"the header does not stick: {info}"
                else:
                    assert info["headerDisplay"] == "none" and info["rowDisplay"] == "block", info
                    assert info["labelled"], "a card's cells do not carry their column's title"
                # a note opens and closes
                cell = page.locator("table.ledger-entries td.ledger-clamp >> nth=0")
                h0 = cell.bounding_box()["height"]
                cell.locator("button.ledger-more").click()
                assert cell.bounding_box()["height"] > h0
                assert cell.locator("button.ledger-more").get_attribute("aria-expanded") == "true"


# The ledger's layout (issue 26): measured after the page's scripts ran.
_LEDGER_LAYOUT_PROBE = r"""
() => {
  const t = document.querySelector('table.ledger-entries');
  const maths = Array.from(t.querySelectorAll('span.math'));
  const badges = Array.from(t.querySelectorAll('.ledger-status'));
  const rail = document.querySelector('.bd-sidebar-secondary');
  const out = {
    docWidth: document.documentElement.scrollWidth,
    tableWidth: t.getBoundingClientRect().width,
    rightRail: !!rail && getComputedStyle(rail).display !== 'none' && rail.getBoundingClientRect().width > 0,
    clippedMath: maths.filter(m => m.scrollWidth > m.clientWidth + 1
                                   && getComputedStyle(m).overflowX !== 'auto').length,
    cutBadges: badges.filter(b => b.getBoundingClientRect().right > innerWidth + 1).length,
    clamped: t.querySelectorAll('td.ledger-clamp').length,
    buttons: t.querySelectorAll('td.ledger-clamp > button.ledger-more').length,
    headerDisplay: getComputedStyle(t.tHead).display,
    rowDisplay: getComputedStyle(t.tBodies[0].rows[0]).display,
    labelled: Array.from(t.tBodies[0].rows[0].cells).every(c => c.getAttribute('data-label')),
  };
  window.scrollTo(0, t.getBoundingClientRect().top + window.scrollY + 3000);
  const bar = document.querySelector('.bd-header-article');
  out.barBottom = bar ? bar.getBoundingClientRect().bottom : 0;
  out.headerTop = t.tHead.rows[0].cells[0].getBoundingClientRect().top;
  return out;
}
"""

_SIDEWAYS_PROBE = r"""
() => document.documentElement.scrollWidth
"""


if (HTML_DIR / "book" / "ledger.html").is_file():

    @pytest.mark.parametrize("rel", ["book/ch02_event_triggered_discrete_time.html", "book/ledger.html",
                                     "book/savings.html"])
    def test_no_sideways_scrolling_at_390_px(rel, browser, base_url, timeout_s):
        """Issue 26, item 6: a chapter, the ledger and the savings page fit a 390 px screen."""
        with _ready_page(browser, base_url, rel, timeout_s, {"width": 390, "height": 844}) as page:
            width = page.evaluate(_SIDEWAYS_PROBE)
        assert width <= 391, f"{rel} is {width} px wide at a 390 px viewport: it scrolls sideways"


# Visible code, as a share of the article's height (closed <details> of hide-input cells left out).
_CODE_SHARE_PROBE = r"""
() => {
  const art = document.querySelector('article.bd-article') || document.querySelector('.bd-article');
  let code = 0;
  art.querySelectorAll('div.cell_input').forEach(el => {
    if (!el.closest('details:not([open])')) code += el.getBoundingClientRect().height;
  });
  return code / art.getBoundingClientRect().height;
}
"""

CHAPTER_PAGES = [p for p in PAGES if re.match(r"book/ch\d\d_", p)]

if CHAPTER_PAGES:

    @pytest.mark.parametrize("rel", CHAPTER_PAGES)
    def test_code_is_at_most_15_percent_of_a_chapter_page(rel, browser, base_url, timeout_s):
        """Issue 26, item 3: a chapter's default view shows prose, figures and results; code (long cells and
        plumbing are hide-input) takes at most 15 % of its height, and stays one click away."""
        with _ready_page(browser, base_url, rel, timeout_s, VIEWPORT) as page:
            share = page.evaluate(_CODE_SHARE_PROBE)
        assert share <= 0.15, f"{rel}: visible code is {share:.0%} of the page (at most 15 %)"
