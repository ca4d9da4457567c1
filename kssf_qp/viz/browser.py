"""Headless Chromium (Debian's ``/usr/bin/chromium`` via Playwright) for screenshots.

Software WebGL (SwiftShader) so it works without a GPU. Playwright's own browser
downloads are never used: the system chromium is launched through ``executable_path``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from kssf_qp.errors import ConfigError

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]


def chromium_path() -> str:
    """Path of the system chromium; ConfigError naming how to install it if missing."""
    if Path(CHROMIUM).is_file():
        return CHROMIUM
    found = shutil.which("chromium")
    if found:
        return found
    raise ConfigError("chromium", "not found; install it with `apt-get install -y chromium`")


def launch_chromium(playwright):
    """Launch headless chromium from a ``sync_playwright()`` handle; returns the Browser."""
    return playwright.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)


def screenshot_recording(
    html_path: str | Path,
    png_path: str | Path,
    t_s: float = 0.0,
    size: tuple[int, int] = (1280, 800),
    timeout_ms: int = 120_000,
) -> Path:
    """Open a recording (``kssf_qp.viz.recording``), seek to ``t_s`` [s], save a PNG."""
    from playwright.sync_api import sync_playwright

    html = Path(html_path).resolve()
    out = Path(png_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as p:
        browser = launch_chromium(p)
        try:
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.goto(html.as_uri(), timeout=timeout_ms)
            page.wait_for_function(
                "() => window.kssfPlayer && (kssfPlayer.ready || kssfPlayer.error)",
                timeout=timeout_ms,
            )
            err = page.evaluate("() => kssfPlayer.error")
            if err:
                raise ConfigError(str(html), f"the recording's player failed: {err}")
            page.evaluate("t => kssfPlayer.seek(t)", float(t_s))
            page.wait_for_timeout(300)
            page.screenshot(path=str(out))
        finally:
            browser.close()
    return out
