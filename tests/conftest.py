"""Shared test fixtures: repository paths, the BARN folder beside the checkout, an unwritable folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BARN_DIR = REPO.parent / "shared" / "barn"


@pytest.fixture
def barn_dir() -> Path:
    if not (BARN_DIR / "cylinder_files").is_dir():
        pytest.skip(f"BARN dataset not found at {BARN_DIR}")
    return BARN_DIR


def unwritable_folder(tmp: Path) -> Path | None:
    """A folder this process cannot write in: ``tmp/ro`` at mode 555, or for root (who ignores
    modes) ``/sys``; None when root can write even there."""
    if os.geteuid() != 0:
        d = tmp / "ro"
        d.mkdir()
        d.chmod(0o555)
        return d
    try:
        fd = os.open("/sys/.cerlp-probe", os.O_CREAT | os.O_WRONLY)
    except OSError:
        return Path("/sys")
    os.close(fd)
    os.unlink("/sys/.cerlp-probe")
    return None



# -- a real browser: Debian's chromium driven by playwright (no browser download is possible here) --
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
# The rerun web viewer needs WebGL: the GPU-less software path (DESIGN.md: checked here).
CHROMIUM_WEBGL_ARGS = [a for a in CHROMIUM_ARGS if a != "--disable-gpu"] + [
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def _launch_chromium(args: list[str]):
    """(playwright, browser); skips outside CI where chromium or playwright is absent, fails in CI."""
    missing = None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing = "the playwright Python package is not installed (pip install playwright)"
    if missing is None and not CHROMIUM.is_file():
        missing = f"{CHROMIUM} is not installed (apt-get install chromium)"
    if missing:
        if os.environ.get("CI") == "true":
            pytest.fail(f"browser test in CI: {missing}; .ci/run installs both")
        pytest.skip(f"no browser: {missing}")
    pw = sync_playwright().start()
    return pw, pw.chromium.launch(executable_path=str(CHROMIUM), args=args)


def _chromium(args):
    pw, b = _launch_chromium(args)
    yield b
    b.close()
    pw.stop()


@pytest.fixture
def browser():
    yield from _chromium(CHROMIUM_ARGS)


@pytest.fixture
def webgl_browser():
    yield from _chromium(CHROMIUM_WEBGL_ARGS)


def offline(page) -> list[str]:
    """Refuse every request that leaves the machine (fonts, telemetry): the tests need none, and a
    blocked DNS lookup would only slow the page. Returns the list the refused URLs are added to."""
    refused: list[str] = []

    def route(r):
        url = r.request.url
        if url.startswith(("file:", "data:", "blob:", "http://127.0.0.1", "http://localhost")):
            r.continue_()
        else:
            refused.append(url)
            r.abort()

    page.route("**/*", route)
    return refused
