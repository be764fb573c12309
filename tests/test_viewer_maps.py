"""The viewer opens the shipped ROS map like any scene: its robot radius is planned with."""

from __future__ import annotations

from planner.scene.cspace import clearance
from tests.support.viewer_fixtures import wait_for


def test_picker_offers_and_opens_the_ros_map(tab):
    browser, s, _ = tab
    assert "warehouse" in s.panels.scene.options
    browser.set_value(s.panels.scene, "warehouse")
    wait_for(lambda: s.scene.name == "warehouse")
    assert s.wait_idle(30)
    assert s.scene.radius == 0.1 and s.errors == 0
    assert sum(k.startswith("obstacles/") for k in s.drawing.nodes) == len(s.scene.obstacles)
    route = s.route
    assert route.reachable
    assert clearance(s.scene, route.global_opt.path) >= 0.1 - 1e-9
