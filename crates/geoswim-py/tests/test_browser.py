"""The HTML pages geoswim writes, checked in a real browser (headless Chromium via
chromedriver and selenium): the demo's ``index.html`` and a diagnosis ``report.html``.

For each page: it shows a figure, every ``<img>`` has loaded (``naturalWidth > 0``), every
inline ``<svg>`` figure has a size, every local link or resource
(``a[href]``, ``img[src]``, ``link[href]``, ``script[src]``, ``source[src]``, ``object[data]``)
names a file that exists, and the browser logged no console error and no page error.

Needs Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs them) and the
``selenium`` package (``scripts/test-python`` installs it); nothing is downloaded. Without them
the tests skip, except under ``CI=true``, where they fail.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlsplit

import pytest
from conftest import find_cli, unavailable

CHROMIUM_FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"]


def _unavailable(why: str) -> None:
    unavailable(f"{why}; the browser test")


def _find(names: list[str], fallbacks: list[str]) -> str | None:
    for name in names:
        found = shutil.which(name)
        if found:
            return found
    return next((f for f in fallbacks if os.access(f, os.X_OK)), None)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """A headless Chromium session driven by Debian's chromedriver (no download)."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _unavailable("the selenium package is not installed (pip install selenium)")
    chromium = _find(["chromium", "chromium-browser"], ["/usr/bin/chromium"])
    driver_bin = _find(["chromedriver"], ["/usr/bin/chromedriver", "/usr/lib/chromium/chromedriver"])
    if chromium is None or driver_bin is None:
        _unavailable(
            "headless Chromium needs Debian's chromium and chromium-driver "
            "(apt-get install chromium chromium-driver)"
        )
    options = webdriver.ChromeOptions()
    options.binary_location = str(chromium)
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument("--window-size=1400,1000")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=str(driver_bin)), options=options)
    driver.set_page_load_timeout(120)
    driver.set_script_timeout(120)
    try:
        yield driver
    finally:
        driver.quit()


# Resources a page refers to: (CSS selector, attribute).
REFERENCES = [
    ("a[href]", "href"),
    ("img[src]", "src"),
    ("link[href]", "href"),
    ("script[src]", "src"),
    ("source[src]", "src"),
    ("object[data]", "data"),
]


def local_targets(driver: Any, page: Path) -> list[tuple[str, Path]]:
    """(attribute text, file) for every reference of the page that is a local file."""
    from selenium.webdriver.common.by import By

    targets: list[tuple[str, Path]] = []
    for selector, attribute in REFERENCES:
        for element in driver.find_elements(By.CSS_SELECTOR, selector):
            raw = element.get_dom_attribute(attribute) or ""
            parts = urlsplit(raw)
            if parts.scheme not in ("", "file") or (not parts.path and parts.fragment):
                continue  # http(s), mailto, data: or an anchor on the same page
            if not parts.path:
                continue
            path = Path(unquote(parts.path))
            targets.append((raw, path if path.is_absolute() else page.parent / path))
    return targets


def check_page(driver: Any, page: Path) -> None:
    """Loads ``page`` and asserts images, local links and a clean console."""
    assert page.is_file(), f"{page} does not exist"
    driver.get_log("browser")  # drop entries of earlier pages
    driver.get(page.resolve().as_uri())
    driver.execute_async_script(
        """
        const done = arguments[arguments.length - 1];
        // lazy images load only when scrolled to: load them all, as a reader scrolling would
        for (const i of document.images) { i.loading = "eager"; }
        const pending = Array.from(document.images).filter(i => !i.complete)
            .map(i => new Promise(r => { i.onload = r; i.onerror = r; }));
        Promise.all(pending).then(() => done(true));
        """
    )
    images = driver.execute_script(
        "return Array.from(document.images).map(i => [i.getAttribute('src'), i.naturalWidth]);"
    )
    broken = [src for src, width in images if not width]
    assert not broken, f"{page.name}: images that did not load: {broken}"
    # figures drawn inline (the diagnosis report embeds its SVGs) must take up room
    svgs = driver.execute_script(
        "return Array.from(document.querySelectorAll('body svg'))"
        ".filter(s => !s.parentElement.closest('svg'))"
        ".map(s => { const r = s.getBoundingClientRect(); return [r.width, r.height]; });"
    )
    assert images or svgs, f"{page.name} shows no image"
    empty = [size for size in svgs if not (size[0] > 0 and size[1] > 0)]
    assert not empty, f"{page.name}: inline SVG figures with no size: {empty}"
    missing = [raw for raw, target in local_targets(driver, page) if not target.exists()]
    assert not missing, f"{page.name}: links to files that do not exist: {missing}"
    errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
    assert not errors, f"{page.name}: console or page errors: {errors}"


@pytest.fixture(scope="module")
def report_html(demo_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The demo's diagnosis report, else one made here by ``synth`` + ``diagnose``."""
    found = sorted(demo_dir.glob("**/report.html"))
    if found:
        return found[0]
    binary = find_cli()
    assert binary is not None  # demo_dir has found it
    work = tmp_path_factory.mktemp("report")
    robot = ["--system", "piecewise", "--elongation", "quadratic:0.05", "--noise-mm", "0.3"]
    runs = [
        ["synth", *robot, "--gait", "lawnmower", "--extent", "3", "--lanes", "9",
         "--period", "20", "--periods", "1", "--out", str(work / "lawnmower.mcap")],
        ["synth", *robot, "--gait", "circle", "--radius", "2", "--period", "5",
         "--periods", "3", "--out", str(work / "circle.mcap")],
        ["diagnose", "--system", "piecewise", "--data", str(work / "lawnmower.mcap"),
         str(work / "circle.mcap"), "--out", str(work / "diag")],
    ]
    for args in runs:
        done = subprocess.run([binary, *args], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"geoswim {' '.join(args)} failed:\n{done.stderr}"
    return work / "diag" / "report.html"


def test_demo_index_renders(browser: Any, demo_dir: Path) -> None:
    check_page(browser, demo_dir / "index.html")


def test_diagnosis_report_renders(browser: Any, report_html: Path) -> None:
    check_page(browser, report_html)


def _png_1x1() -> bytes:
    """A valid 1 × 1 grey PNG."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(b"\x00\x80")) + chunk(b"IEND", b""))


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("<img src='missing.png' alt='x'>", "did not load"),
        ("<img src='ok.png' alt='x'><a href='nowhere.html'>x</a>", "do not exist"),
        ("<img src='ok.png' alt='x'><script>undefinedFunction()</script>", "console or page errors"),
        ("<a href='#top'>top</a>", "no image"),
    ],
)
def test_the_check_catches_broken_pages(
    browser: Any, tmp_path: Path, body: str, message: str
) -> None:
    """The check itself: each fault alone fails it; the same page without it passes."""
    (tmp_path / "ok.png").write_bytes(_png_1x1())
    page = tmp_path / "page.html"
    page.write_text(f"<!doctype html><html><body>{body}</body></html>")
    with pytest.raises(AssertionError, match=message):
        check_page(browser, page)
    page.write_text("<!doctype html><html><body><img src='ok.png' alt='x'></body></html>")
    check_page(browser, page)
