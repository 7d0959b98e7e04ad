"""Fixtures for the app's tests: a viewer on a free loopback port and headless Chromium pages."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import ExitStack

import pytest
from playwright.sync_api import Page

from app.bench.screenshot import chromium_page
from app.web.config import ViewConfig
from app.web.view import SceneView


@pytest.fixture
def open_page() -> Iterator[Callable[[str], Page]]:
    """Opens URLs in headless Chromium (Debian's, fresh profile, 1280x800), closed afterwards."""
    with ExitStack() as stack:
        yield lambda url: stack.enter_context(chromium_page(url))


@pytest.fixture
def scene_view() -> Iterator[SceneView]:
    """The viewer of scene 0 (8 objects) served in-process on a free 127.0.0.1 port."""
    with SceneView(ViewConfig(seed=0, objects=8, port=0)) as view:
        yield view
