"""Headless Chromium on a local server: shared by the browser test and the PDF build.

``tests/test_browser.py`` (every page of the HTML build) and
``book/_tools/build_pdf.py`` (the singlehtml page printed to PDF) open the book
the same way: Debian's Chromium with no network but ``127.0.0.1``
(:data:`CHROMIUM_ARGS`), the files served by :func:`serve` on a free local port.

Both wait on conditions, never on a fixed time or on "network idle": a page is
opened with ``wait_until="domcontentloaded"`` and :func:`wait_until_ready`
then polls, until one :class:`Deadline`, for the load event, every image
complete, MathJax's initial typeset done, the web fonts loaded and no request
in flight (:class:`RequestTracker`). The deadline is ``$ETMPC_BROWSER_TIMEOUT``
seconds (:func:`browser_timeout_s`, default 120 s): an upper bound for a busy
machine, not an expectation (an idle one needs about a second per page).
"""

from __future__ import annotations

import functools
import http.server
import math
import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

__all__ = [
    "CHROMIUM_ARGS", "DEFAULT_TIMEOUT_S", "IMAGE_PROBE", "MATH_PROBE", "MATH_SELECTOR", "READY_PROBE",
    "TIMEOUT_ENV", "Deadline", "PageReady", "RequestTracker", "browser_timeout_s", "is_local",
    "offline_guard", "serve", "wait_until_ready",
]

# The overall deadline of one page (browser test) or one step (PDF build), in
# seconds; ``$ETMPC_BROWSER_TIMEOUT`` overrides it.
TIMEOUT_ENV = "ETMPC_BROWSER_TIMEOUT"
DEFAULT_TIMEOUT_S = 120.0
# How often wait_until_ready looks at the page.
POLL_MS = 100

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


# page.evaluate(READY_PROBE, MATH_SELECTOR): one look at the page, nothing awaited
# (wait_until_ready polls it). Makes lazy images eager, forces a layout (which
# starts the downloads of the fonts the page uses, so that document.fonts.status
# is 'loading' until they arrive), and on its first look at a loaded MathJax
# records in window.__etmpcMathJax when MathJax.startup.promise (the initial
# typeset) settles: 'pending', 'done' or 'error: ...'.
READY_PROBE = r"""
(selector) => {
  const imgs = Array.from(document.images);
  for (const img of imgs) { if (img.loading === 'lazy') img.loading = 'eager'; }
  const mj = window.MathJax;
  const loaded = !!(mj && mj.startup && mj.startup.promise);
  if (loaded && window.__etmpcMathJax === undefined) {
    window.__etmpcMathJax = 'pending';
    mj.startup.promise.then(() => { window.__etmpcMathJax = 'done'; },
                            (e) => { window.__etmpcMathJax = 'error: ' + e; });
  }
  if (document.body) void document.body.offsetHeight;
  return {
    readyState: document.readyState,
    redirect: Array.from(document.querySelectorAll('meta[http-equiv]'))
        .some(m => m.httpEquiv.toLowerCase() === 'refresh'),
    imagesPending: imgs.filter(img => !img.complete)
        .map(img => img.currentSrc || img.src || img.getAttribute('src') || '(no src)'),
    images: imgs.length,
    hasMath: document.querySelector(selector) !== null,
    mathjaxScripts: Array.from(document.scripts).map(x => x.src).filter(x => /mathjax/i.test(x)),
    mathjax: loaded ? window.__etmpcMathJax : 'not loaded',
    fonts: document.fonts.status,
  };
}
"""


def browser_timeout_s(default: float = DEFAULT_TIMEOUT_S) -> float:
    """The overall deadline in seconds: ``$ETMPC_BROWSER_TIMEOUT``, else ``default``.

    Raises
    ------
    ValueError
        If the variable is set but is not a positive, finite number of seconds.
    """
    raw = os.environ.get(TIMEOUT_ENV, "").strip()
    if not raw:
        return default
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(
            f"{TIMEOUT_ENV}={raw!r} is not a positive number of seconds: set it to e.g. "
            f"{TIMEOUT_ENV}=300 (a busy machine) or unset it (default {default:g} s)"
        )
    return value


@dataclass(frozen=True)
class Deadline:
    """A point in time (``time.monotonic``) by which a wait must be over.

    Attributes
    ----------
    seconds : float
        The time allowed, from :meth:`start`.
    end : float
        ``time.monotonic()`` at the deadline.
    """

    seconds: float
    end: float

    @classmethod
    def start(cls, seconds: float) -> Deadline:
        """A deadline ``seconds`` from now."""
        if not (math.isfinite(seconds) and seconds > 0):
            raise ValueError(f"seconds={seconds!r}: a deadline needs a positive, finite number of seconds")
        return cls(seconds=seconds, end=time.monotonic() + seconds)

    def remaining_s(self) -> float:
        """Seconds left (0 once passed)."""
        return max(0.0, self.end - time.monotonic())

    def remaining_ms(self) -> int:
        """Milliseconds left, at least 1 (Playwright reads a timeout of 0 as "no timeout")."""
        return max(1, round(self.remaining_s() * 1000))

    def expired(self) -> bool:
        """Whether the deadline has passed."""
        return time.monotonic() >= self.end


class RequestTracker:
    """The requests of one page: those in flight, and the local ones that failed.

    ``RequestTracker().attach(page)`` listens to the page's ``request``,
    ``requestfinished`` and ``requestfailed`` events.
    """

    def __init__(self) -> None:
        self.pending: dict[object, str] = {}
        self.failed: list[str] = []

    def attach(self, page) -> RequestTracker:
        """Listen to ``page``'s requests; returns ``self``."""
        page.on("request", lambda r: self.pending.__setitem__(r, r.url))
        page.on("requestfinished", lambda r: self.pending.pop(r, None))
        page.on("requestfailed", self._on_failed)
        return self

    def _on_failed(self, request) -> None:
        self.pending.pop(request, None)
        if is_local(request.url):  # others are offline violations, listed by offline_guard
            self.failed.append(f"{request.url} ({request.failure})")


@dataclass(frozen=True)
class PageReady:
    """What :func:`wait_until_ready` found.

    Attributes
    ----------
    ok : bool
        Every condition held before the deadline.
    seconds : float
        Time spent waiting.
    missing : tuple of str
        When not ``ok``: the conditions that still did not hold at the end.
    gave_up : str or None
        Why the wait stopped before the deadline (a condition that can no longer
        become true, e.g. MathJax's script failed), else ``None``.
    state : dict
        The last :data:`READY_PROBE` result.
    """

    ok: bool
    seconds: float
    missing: tuple[str, ...]
    gave_up: str | None
    state: dict

    def describe(self) -> str:
        """One line for a failure message."""
        why = self.gave_up or f"deadline of {self.seconds:.0f} s passed (${TIMEOUT_ENV} sets it)"
        return f"page not ready after {self.seconds:.1f} s, {why}: " + "; ".join(self.missing)


def _missing(state: dict, tracker: RequestTracker) -> list[str]:
    """The conditions of :func:`wait_until_ready` that do not hold in ``state``."""
    out = []
    if state["redirect"]:
        out.append("the page redirects (<meta http-equiv=refresh>): waiting for the page it leads to")
    if state["readyState"] != "complete":
        out.append(f"document.readyState is {state['readyState']!r} (no load event yet)")
    if state["imagesPending"]:
        out.append(f"{len(state['imagesPending'])} of {state['images']} images not complete: "
                   f"{state['imagesPending'][:5]}")
    if (state["hasMath"] or state["mathjax"] != "not loaded") and state["mathjax"] != "done":
        out.append(f"MathJax typesetting not done ({state['mathjax']})")
    if state["fonts"] != "loaded":
        out.append(f"document.fonts.status is {state['fonts']!r}")
    if tracker.pending:
        out.append(f"{len(tracker.pending)} requests in flight: {sorted(tracker.pending.values())[:5]}")
    return out


def _hopeless(state: dict, tracker: RequestTracker) -> str | None:
    """Why the page can no longer become ready, or ``None``."""
    if state["mathjax"].startswith("error"):
        return f"MathJax's initial typeset failed ({state['mathjax']})"
    failed = [u for u in state["mathjaxScripts"] if any(u in f for f in tracker.failed)]
    if failed:
        return f"MathJax's script did not load: {failed}"
    if state["hasMath"] and state["readyState"] == "complete" and state["mathjax"] == "not loaded" \
            and not tracker.pending:
        return f"the page has math but no MathJax after its load event (scripts: {state['mathjaxScripts']})"
    return None


def wait_until_ready(page, deadline: Deadline, tracker: RequestTracker,
                     math_selector: str = MATH_SELECTOR, poll_ms: int = POLL_MS) -> PageReady:
    """Poll ``page`` until it is ready to be checked or printed, or ``deadline`` passes.

    Ready means, all at one look: the load event has fired
    (``document.readyState == 'complete'``), every ``<img>`` is complete (loaded
    or failed: whether it *loaded* is :data:`IMAGE_PROBE`'s check), MathJax's
    initial typeset is done if the page has math (``math_selector``) or loads
    MathJax, ``document.fonts.status == 'loaded'`` after a layout, and
    ``tracker`` has no request in flight. A page that redirects (``<meta
    http-equiv="refresh">``, as the book's ``index.html``) is not ready: the
    page it leads to is, once it is. Nothing here waits on Playwright's
    "networkidle" or on a fixed time.

    Returns
    -------
    PageReady
        Never raises on a timeout: ``ok`` is false and ``missing`` says what
        did not happen.
    """
    t0 = time.monotonic()
    state = {}
    while True:
        try:
            state = page.evaluate(READY_PROBE, math_selector)
        except Exception as exc:  # playwright.sync_api.Error, imported by the caller
            if "context was destroyed" not in str(exc) or deadline.expired():
                raise
            page.wait_for_timeout(min(poll_ms, deadline.remaining_ms()))  # navigating: look again
            continue
        missing = _missing(state, tracker)
        gave_up = _hopeless(state, tracker) if missing else None
        if not missing or gave_up or deadline.expired():
            return PageReady(ok=not missing, seconds=time.monotonic() - t0, missing=tuple(missing),
                             gave_up=gave_up, state=state)
        page.wait_for_timeout(min(poll_ms, deadline.remaining_ms()))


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
