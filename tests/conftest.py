"""Fixtures shared by the viewer test modules: one real server per module, one tab per test."""

from __future__ import annotations

import pytest

from tests.viewer_fixtures import connect


@pytest.fixture(scope="module")
def app():
    """A real viser server on a free loopback port, serving the paper scene."""
    from viewer.app import start_server

    a = start_server("paper", port=0)
    yield a
    a.stop()


@pytest.fixture
def tab(app):
    """A connected fake browser tab: (browser, its session, its client id)."""
    browser, session, cid = connect(app)
    yield browser, session, cid
    browser.close()
