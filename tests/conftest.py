"""Fixtures shared by the viewer test modules: one real server per module, one tab per test."""

from __future__ import annotations

import os
import tempfile

import pytest

from tests.support.viewer_fixtures import connect

# Servers started without a scenes_dir (and their subprocesses) must not read or write the
# user's real scene directory.
os.environ["ANTLINK_SCENES_DIR"] = tempfile.mkdtemp(prefix="antlink-test-scenes-")


def _starts_chromium(module) -> bool:
    """True for a test module that uses the Chromium helpers (tests/support/chromium.py)."""
    return any(getattr(v, "__module__", None) == "tests.support.chromium"
               for v in vars(module).values())


def pytest_collection_modifyitems(config, items):
    """Mark every test of a module that starts Chromium ``browser`` (the quick loop leaves
    them out: ``-m "not browser and not slow"``), so a new browser test cannot miss it."""
    for item in items:
        module = getattr(item, "module", None)
        if module is not None and _starts_chromium(module):
            item.add_marker(pytest.mark.browser)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    """A real viser server on a free loopback port, serving the paper scene (its user scene
    directory a temporary one)."""
    from viewer.app import start_server

    a = start_server("paper", port=0, scenes_dir=tmp_path_factory.mktemp("userscenes"))
    yield a
    a.stop()


@pytest.fixture
def tab(app):
    """A connected fake browser tab: (browser, its session, its client id)."""
    browser, session, cid = connect(app)
    yield browser, session, cid
    browser.close()
