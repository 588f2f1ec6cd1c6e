"""Headless Chromium on a local server: shared by the browser test and the PDF build.

``tests/test_browser.py`` (every page of the HTML build) and
``book/_tools/build_pdf.py`` (the singlehtml page printed to PDF) open the book
the same way: Debian's Chromium with no network but ``127.0.0.1``
(:data:`CHROMIUM_ARGS`), the files served by :func:`serve` on a free local port.
"""

from __future__ import annotations

import functools
import http.server
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlsplit

__all__ = ["CHROMIUM_ARGS", "IMAGE_PROBE", "MATH_PROBE", "MATH_SELECTOR", "is_local", "offline_guard", "serve"]

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    # Belt and braces for "offline": Chromium cannot resolve any host name at
    # all, so nothing (page or browser-internal) can reach out by name.
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
]


# page.evaluate(IMAGE_PROBE, timeout_ms): every <img> made eager and decoded (or
# timed out); returns the ones that did not load, as {src, ok, complete,
# naturalWidth, timedOut}.
IMAGE_PROBE = """
async (timeoutMs) => {
  const imgs = Array.from(document.images);
  for (const img of imgs) { if (img.loading === 'lazy') img.loading = 'eager'; }
  const settle = (img) => new Promise(resolve => {
    const done = () => img.decode().then(() => resolve(true), () => resolve(false));
    if (img.complete) { done(); return; }
    img.addEventListener('load', done, {once: true});
    img.addEventListener('error', () => resolve(false), {once: true});
  });
  const timer = new Promise(r => setTimeout(() => r('timeout'), timeoutMs));
  const decoded = await Promise.race([Promise.all(imgs.map(settle)), timer]);
  return imgs.map((img, i) => {
    const src = img.currentSrc || img.src || img.getAttribute('src') || '(no src)';
    const decodedOk = decoded !== 'timeout' && decoded[i];
    const isSvg = /\\.svg(\\?|#|$)/i.test(src) || src.startsWith('data:image/svg');
    // SVGs without intrinsic size may legitimately report naturalWidth 0.
    const ok = img.complete && (img.naturalWidth > 0 || (isSvg && decodedOk));
    return {src: src, ok: ok, complete: img.complete, naturalWidth: img.naturalWidth,
            timedOut: decoded === 'timeout'};
  }).filter(r => !r.ok);
}
"""


# The formulas of a page (top-level elements only: a .math inside a .math is the
# same formula).
MATH_SELECTOR = "span.math, div.math"

# page.evaluate(MATH_PROBE, [MATH_SELECTOR, timeout_ms]): waits for MathJax to load and
# finish typesetting and the web fonts; returns {ok, error} or {ok, version,
# mathElements, containers, bad (elements without exactly one mjx-container),
# merrors, undefinedMacros (the noundefined extension's red text), fontErrors}.
MATH_PROBE = r"""
async (args) => {
  const [selector, timeoutMs] = args;
  const sleep = (ms) => new Promise(r => setTimeout(r, ms));
  const timeout = (ms, what) => new Promise((_, rej) =>
      setTimeout(() => rej(new Error('timed out after ' + ms + ' ms waiting for ' + what)), ms));
  const t0 = Date.now();
  while (!(window.MathJax && MathJax.startup && MathJax.startup.promise)) {
    if (Date.now() - t0 > timeoutMs) {
      return {ok: false, error: 'MathJax never loaded (window.MathJax=' +
              (window.MathJax ? JSON.stringify(Object.keys(window.MathJax)) : 'undefined') + ')'};
    }
    await sleep(50);
  }
  try {
    await Promise.race([MathJax.startup.promise, timeout(timeoutMs, 'MathJax.startup.promise')]);
    await Promise.race([document.fonts.ready, timeout(timeoutMs, 'document.fonts.ready')]);
  } catch (e) {
    return {ok: false, error: String(e)};
  }
  // Top-level math elements only (a .math inside a .math is the same formula).
  const all = Array.from(document.querySelectorAll(selector));
  const math = all.filter(el => !(el.parentElement && el.parentElement.closest(selector)));
  const perElement = math.map(el => el.querySelectorAll('mjx-container').length);
  const bad = [];
  math.forEach((el, i) => {
    if (perElement[i] !== 1) {
      bad.push({containers: perElement[i], text: el.textContent.trim().slice(0, 120)});
    }
  });
  const containers = document.querySelectorAll('mjx-container').length;
  const merrors = Array.from(document.querySelectorAll('mjx-merror')).map(
      e => (e.getAttribute('data-mjx-error') || e.textContent).slice(0, 200));
  // The noundefined extension (in tex-chtml.js) renders an unknown macro as
  // red text instead of an error: find those in the internal MathML.
  const undefinedMacros = [];
  try {
    for (const item of MathJax.startup.document.math) {
      const mml = MathJax.startup.toMML(item.root);
      const re = /<mtext mathcolor="[^"]*">(\\[A-Za-z@]+)<\/mtext>/g;
      let m;
      while ((m = re.exec(mml)) !== null) undefinedMacros.push(m[1]);
    }
  } catch (e) {
    undefinedMacros.push('(could not inspect MathML: ' + e + ')');
  }
  const fontErrors = Array.from(document.fonts)
      .filter(f => f.status === 'error').map(f => f.family);
  return {
    ok: true,
    version: MathJax.version,
    mathElements: math.length,
    containers: containers,
    bad: bad,
    merrors: merrors,
    undefinedMacros: undefinedMacros,
    fontErrors: fontErrors,
  };
}
"""


def is_local(url: str) -> bool:
    """Whether a request stays on this machine (127.0.0.1, or a data/blob/about/javascript URL)."""
    parts = urlsplit(url)
    if parts.scheme in ("data", "blob", "about", "javascript"):
        return True
    return parts.scheme in ("http", "https", "ws", "wss") and parts.hostname == "127.0.0.1"


def offline_guard(offline: list, fulfil=None):
    """A playwright route handler: local requests go through, any other is aborted and listed.

    ``fulfil(route) -> bool``, if given, is asked first and may answer a request itself
    (returning ``True`` when it did).
    """
    def guard(route):
        url = route.request.url
        if fulfil is not None and fulfil(route):
            return
        if is_local(url):
            route.continue_()
        else:
            offline.append(url)
            route.abort("blockedbyclient")
    return guard


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    """Static files of ``directory``; with ``root_page``, that file is served at ``/``.

    Sphinx's singlehtml builder writes the page to ``<root>.html`` (here
    ``book/intro.html``) but computes its links to ``_static/``, ``_images/``
    as if it were at the top of the site, so it is served at ``/``.
    """

    def __init__(self, *args, root_page: str | None = None, **kwargs):
        self._root_page = root_page
        super().__init__(*args, **kwargs)

    def translate_path(self, path: str) -> str:
        if self._root_page is not None and urlsplit(path).path in ("/", "/index.html"):
            return self._root_page
        return super().translate_path(path)

    def log_message(self, format, *args):  # noqa: A002 - stdlib signature
        pass


class _QuietServer(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def handle_error(self, request, client_address):
        pass  # Chromium closing keep-alive sockets early is not our business


@contextmanager
def serve(directory: Path, root_page: Path | None = None, *, name: str = "book-http") -> Iterator[str]:
    """Serve ``directory`` on 127.0.0.1 (a free port), ``root_page`` (if given) at ``/``.

    Yields the base URL.
    """
    handler = functools.partial(_QuietHandler, directory=str(directory),
                                root_page=None if root_page is None else str(root_page))
    server = _QuietServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, name=name, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)
