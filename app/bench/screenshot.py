"""A PNG of the viewer as a browser shows it, taken with headless Chromium (for the README).

    python -m app.bench.screenshot docs/screenshot.png [--seed 0] [--objects 8]
    python -m app.bench.screenshot docs/app.png --app "pick up the bowl" --objects 10

Starts `SceneView` on a free loopback port, opens it in Debian's Chromium through Playwright
(software WebGL, a fresh profile, nothing downloaded), waits until the browser has drawn the
point cloud, and saves the page. With --app: `refground app` instead, once it has asked about
the command and drawn the relevancy-clustering plot.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import numpy as np
from playwright.sync_api import Page, sync_playwright
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

from app.web.config import ViewConfig, ViewError
from app.web.view import SceneView
from sim.errors import SimError

CHROMIUM = Path("/usr/bin/chromium")
# Software WebGL (SwiftShader) and no background traffic: reference/probes.md "Installing".
CHROMIUM_ARGS = (
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)
SIZE = (1280, 800)


@contextmanager
def chromium_page(url: str, size: tuple[int, int] = SIZE) -> Iterator[Page]:
    """A headless Chromium page (width x height pixels) with `url` open, in a throwaway profile."""
    if not CHROMIUM.is_file():
        raise ViewError(f"{CHROMIUM} is missing; install Debian's chromium package.")
    with (
        tempfile.TemporaryDirectory(prefix="refground-chromium-") as profile,
        sync_playwright() as playwright,
    ):
        context = playwright.chromium.launch_persistent_context(
            profile,
            executable_path=str(CHROMIUM),
            headless=True,
            args=list(CHROMIUM_ARGS),
            viewport={"width": size[0], "height": size[1]},
        )
        try:
            page = context.pages[0] if context.pages else context.new_page()
            page.goto(url)
            yield page
        finally:
            context.close()


def wait_for_cloud(view: SceneView, page: Page, timeout: float = 120.0) -> None:
    """Blocks until the page shows the panel and its client has drawn the point cloud.

    The panel is built after the first cloud is sent, so its "Pick" button proves the client has
    the cloud; two consecutive renders requested from the browser (what its WebGL canvas draws)
    that agree and are not empty prove it is on screen.
    """
    deadline = time.monotonic() + timeout
    page.get_by_role("button", name="Pick").wait_for(timeout=timeout * 1000)
    previous: np.ndarray | None = None
    while time.monotonic() < deadline:
        clients = list(view.server.get_clients().values())
        if clients:
            left = max(1.0, deadline - time.monotonic())
            image = clients[0].get_render(200, 320, transport_format="png", timeout=left)
            drawn = np.mean(image[..., 3] > 0) > 0.05
            if drawn and previous is not None and np.abs(image - previous).mean() < 1.0:
                return
            previous = image.astype(np.float32)
        time.sleep(0.5)
    raise TimeoutError(f"the browser did not draw the point cloud within {timeout:.0f} s.")


def dismiss_notifications(page: Page, quiet: float = 1.0, timeout: float = 15.0) -> None:
    """Closes the client's toasts (headless Chromium gets "Software WebGL rendering detected")
    until none has been shown for `quiet` seconds: a toast may come after the page looks
    ready, and one counted before it came used to be waited on without being closed."""
    close = page.locator(".mantine-Notification-closeButton")
    toasts = page.locator(".mantine-Notification-root")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if close.count():
            # The first each time (the rest move up as one closes); it may go by itself.
            with contextlib.suppress(PlaywrightTimeoutError):
                close.first.click(timeout=2000)
            continue
        try:
            toasts.first.wait_for(state="attached", timeout=quiet * 1000)
        except PlaywrightTimeoutError:
            return
    raise TimeoutError(f"the app's notifications were still showing after {timeout:.0f} s.")


def _png_path(out: str | Path) -> Path:
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise ViewError(f"the screenshot must be a .png file, got {out}.")
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def _save(page: Page, out: Path) -> Path:
    """The page as a PNG at `out`, written atomically (a temp file beside it, then renamed)."""
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=out.parent)
    os.close(fd)
    try:
        page.screenshot(path=tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return out


def screenshot(
    out: str | Path, cfg: ViewConfig | None = None, size: tuple[int, int] = SIZE
) -> Path:
    """Saves a width x height PNG of the viewer of scene `cfg` at `out` (atomically); its path."""
    out = _png_path(out)
    cfg = replace(cfg or ViewConfig(), host="127.0.0.1", port=0)
    with SceneView(cfg) as view, chromium_page(view.url, size) as page:
        wait_for_cloud(view, page)
        dismiss_notifications(page)
        return _save(page, out)


def app_screenshot(
    out: str | Path,
    command: str,
    seed: int = 0,
    objects: int = 10,
    size: tuple[int, int] = (1280, 900),
) -> Path:
    """Saves a PNG of `refground app` on scene `seed` asking about `command` (once the question
    is up and the clustering plot drawn) at `out`; its path."""
    from app.ui.app import AppConfig, RobotApp

    out = _png_path(out)
    cfg = AppConfig(seed=seed, objects=objects, port=0, speak=False)
    with RobotApp(cfg) as app, chromium_page(app.url, size) as page:
        app.wait_ready(180)
        page.get_by_role("button", name="Send").wait_for(timeout=180_000)
        dismiss_notifications(page)
        app.send(command)
        app.wait_idle(120)
        app.wait_idle(120)  # the plot is drawn after the turn
        page.get_by_text("Red: the kept").wait_for(timeout=60_000)
        page.wait_for_timeout(1500)
        return _save(page, out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.bench.screenshot", description=__doc__)
    parser.add_argument("out", help="PNG file to write")
    parser.add_argument("--seed", type=int, default=ViewConfig.seed)
    parser.add_argument("--objects", type=int, default=ViewConfig.objects)
    parser.add_argument("--app", metavar="COMMAND", help="the app asking about COMMAND instead")
    args = parser.parse_args(argv)
    try:
        if args.app:
            path = app_screenshot(args.out, args.app, args.seed, args.objects)
        else:
            path = screenshot(args.out, ViewConfig(seed=args.seed, objects=args.objects))
    except (ViewError, SimError) as exc:
        print(f"screenshot: error: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
