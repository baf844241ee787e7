"""Drive Debian's headless Chromium with Playwright to look at a running inspector.

Used by ``scripts/screenshot_inspector.py`` and the browser tests. Playwright is a test
dependency, imported only here; the browser is the system one (never downloaded).
"""

from __future__ import annotations

import contextlib
import io
import logging
import time
from pathlib import Path

import numpy as np

from suctionkit.errors import ConfigError, require

log = logging.getLogger(__name__)

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
)


@contextlib.contextmanager
def open_page(url: str, width_px: int = 1280, height_px: int = 800, timeout_s: float = 30.0):
    """A Playwright page showing ``url`` in headless Chromium, once its 3D canvas exists.

    Parameters
    ----------
    url : str
    width_px, height_px : int
        Viewport size.
    timeout_s : float
        How long to wait for the page and its canvas.

    Yields
    ------
    playwright.sync_api.Page
    """
    if not CHROMIUM.exists():
        raise ConfigError(f"no browser at {CHROMIUM}; install Debian's `chromium` package")
    sync_api = require("playwright.sync_api", "test")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page(viewport={"width": width_px, "height": height_px})
            page.goto(url, timeout=timeout_s * 1e3)
            page.wait_for_selector("canvas", timeout=timeout_s * 1e3)
            yield page
        finally:
            browser.close()


def capture_canvas(page) -> np.ndarray:
    """The 3D canvas's pixels, ``(H, W, 3) uint8`` (the largest canvas on the page)."""
    from PIL import Image

    canvases = page.locator("canvas")
    sizes = [
        (box["width"] * box["height"] if box else 0.0)
        for box in (canvases.nth(i).bounding_box() for i in range(canvases.count()))
    ]
    png = canvases.nth(int(np.argmax(sizes))).screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def wait_for_canvas_change(page, before: np.ndarray, timeout_s: float = 10.0, min_pixels=50):
    """Poll the canvas until at least ``min_pixels`` pixels differ from ``before``.

    Returns
    -------
    (H, W, 3) uint8
        The changed canvas, or the last capture if nothing changed within ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        after = capture_canvas(page)
        if after.shape != before.shape or count_changed_pixels(before, after) >= min_pixels:
            return after
        if time.monotonic() > deadline:
            return after
        page.wait_for_timeout(200)


def wait_for_stable_canvas(page, timeout_s: float = 30.0, max_pixels: int = 20) -> np.ndarray:
    """Poll the canvas until two captures in a row differ in at most ``max_pixels`` pixels
    and it is not blank (the scene has arrived and drawn), or until ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    before = capture_canvas(page)
    while True:
        page.wait_for_timeout(200)
        after = capture_canvas(page)
        settled = after.shape == before.shape and count_changed_pixels(before, after) <= max_pixels
        if (settled and count_foreground_pixels(after) > 0) or time.monotonic() > deadline:
            return after
        before = after


def dismiss_notifications(page) -> None:
    """Close viser's toasts (e.g. "Software WebGL rendering detected") before a screenshot."""
    buttons = page.locator(".mantine-Notification-closeButton, button.mantine-CloseButton-root")
    for i in range(buttons.count()):
        with contextlib.suppress(Exception):
            buttons.nth(i).click(timeout=1000)


def count_changed_pixels(a: np.ndarray, b: np.ndarray, tolerance: int = 8) -> int:
    """Number of pixels whose largest channel difference exceeds ``tolerance``."""
    diff = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=-1)
    return int(np.sum(diff > tolerance))


def count_foreground_pixels(image: np.ndarray, tolerance: int = 8) -> int:
    """Pixels that differ from the image's most common colour (the background)."""
    flat = image.reshape(-1, image.shape[-1])
    colors, counts = np.unique(flat, axis=0, return_counts=True)
    background = colors[np.argmax(counts)].astype(np.int16)
    return int(np.sum(np.abs(flat.astype(np.int16) - background).max(axis=1) > tolerance))
