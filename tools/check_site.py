#!/usr/bin/env python3
"""Open every page of the built documentation site in headless Chromium; fail on a console error.

    .venv/bin/mkdocs build --strict                # the site, into site/
    .venv/bin/pip install playwright               # the Python driver; the browser: below
    .venv/bin/python tools/check_site.py [--site site] [--shots site-shots]

Serves ``--site`` on a loopback port (a thread of this process; nothing else is contacted but
what the pages themselves load), opens each of its HTML pages (every ``index.html``,
sorted, the home page first), waits until its network is idle and a short settle, and records
console messages of type ``error``, uncaught page errors and failed requests (but those that
leaving the page aborts).
Saves screenshots of the home page and the API reference's index (and the first gallery page)
into ``--shots``. Exits 1 if any page had an error, listing them; 0 otherwise.

The browser: ``playwright install chromium`` where its download is reachable, else the
system's Chromium (``apt-get install chromium``), found as ``chromium`` / ``chromium-browser``
/ ``google-chrome`` on PATH or given with ``--chromium PATH``.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import shutil
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def pages(site: Path) -> list[str]:
    """URL paths of the site's pages ("/", "/model/", ...), the home page first."""
    out = []
    for index in sorted(site.rglob("index.html")):
        rel = index.parent.relative_to(site).as_posix()
        if rel.startswith(("assets", "search")):
            continue
        out.append("/" if rel == "." else f"/{rel}/")
    out.sort(key=lambda p: (p != "/", p))
    return out


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        pass


def serve(site: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    handler = functools.partial(_Quiet, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}"


def find_chromium(given: str | None) -> str | None:
    if given:
        return given
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None  # playwright's own, if installed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--site", default=str(ROOT / "site"), help="the built site (default: site/)")
    parser.add_argument("--shots", default=str(ROOT / "site-shots"), help="folder for the screenshots")
    parser.add_argument("--chromium", help="the Chromium executable (default: found on PATH, else playwright's)")
    parser.add_argument("--settle", type=float, default=0.5, help="seconds to wait after each page's load event")
    args = parser.parse_args(argv)
    site, shots = Path(args.site), Path(args.shots)
    if not (site / "index.html").exists():
        print(f"{site}: no index.html; build the site first: mkdocs build --strict", file=sys.stderr)
        return 2
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("needs playwright: pip install playwright", file=sys.stderr)
        return 2
    shots.mkdir(parents=True, exist_ok=True)
    server, base = serve(site)
    todo = pages(site)
    problems: dict[str, list[str]] = {}
    started = time.perf_counter()
    try:
        with sync_playwright() as p:
            executable = find_chromium(args.chromium)
            browser = p.chromium.launch(headless=True, executable_path=executable,
                                        args=["--no-sandbox", "--disable-gpu"])
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            current: list[str] = []
            page.on("console", lambda m: current.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
            page.on("pageerror", lambda e: current.append(f"page error: {e}"))
            # a request the next navigation aborts (net::ERR_ABORTED) is not the page's fault
            page.on("requestfailed", lambda r: current.append(f"request failed: {r.url} ({r.failure})")
                    if "ERR_ABORTED" not in (r.failure or "") else None)
            for path in todo:
                current.clear()
                response = page.goto(base + path, wait_until="networkidle", timeout=120_000)
                if response is None or response.status != 200:
                    current.append(f"HTTP {None if response is None else response.status}")
                page.wait_for_timeout(args.settle * 1000)
                if current:
                    problems[path] = list(current)
                name = {"/": "home", "/reference/": "api-reference", "/reference/simulation/": "api-simulation",
                        "/examples/paper_figures/": "gallery-paper-figures"}.get(path)
                if name:
                    page.screenshot(path=str(shots / f"{name}.png"), full_page=False)
            browser.close()
    finally:
        server.shutdown()
    for path, messages in problems.items():
        for message in messages:
            print(f"{path}: {message}")
    print(f"{len(todo)} pages opened in {time.perf_counter() - started:.1f} s, {len(problems)} with errors; "
          f"screenshots in {shots}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
