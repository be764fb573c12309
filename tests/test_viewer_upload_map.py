"""Uploading a ROS map to a real server through the websocket (issue 17 item 5, issue 22).

viser's upload button sends one file at a time: a map comes as one zip of its YAML and image,
or as the YAML and the image one after the other (either first). The YAML's ``image:`` is
read from the upload only; zips are limited; whatever the browser sends, the session keeps
working.
"""

from __future__ import annotations

import io
import json
import logging
import math
import zipfile

import numpy as np
import pytest
import shapely

from planner.formats.load import load_scene
from tests.support.slam_map import FREE_S, FREE_T, ROOM, slam_pgm, slam_yaml, zip_bytes
from tests.support.viewer_fixtures import send_upload, wait_for

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")


def upload(browser, handle, name: str, content: bytes, parts: int = 2) -> None:
    """Two parts by default: a map bundle arrives in pieces."""
    send_upload(browser, handle, name, content, parts)


def bodies(browser) -> list[str]:
    return [str((m.get("props") or {}).get("body", ""))
            for m in browser.of_type("NotificationShowMessage")]


def opened(s, name: str = "lab") -> None:
    wait_for(lambda: s.scene.name == name)
    assert s.wait_idle(60)


def check_working(s) -> None:
    assert s.alive and s.errors == 0


def test_zip_of_a_slam_map_opens_with_s_and_t_placed(tab, app):
    browser, s, _ = tab
    assert s.wait_idle(30)
    upload(browser, s.panels.edit.upload, "tb-lab.zip",
           zip_bytes({"lab.yaml": slam_yaml(), "lab.pgm": slam_pgm()}))
    opened(s)
    check_working(s)
    assert s.entry == "user/tb-lab" and (app.store.dir / "tb-lab.json").exists()
    wait_for(lambda: "S and T placed" in browser.notifications())
    placed = next(b for b in bodies(browser) if "placed S at" in b)
    assert "lab.yaml has no start or target" in placed and "drag them" in placed
    start, target = s.endpoints["S"], s.endpoints["T"]
    room = shapely.box(*ROOM)
    assert room.contains(shapely.Point(start)) and room.contains(shapely.Point(target))
    assert math.dist(start, target) >= 0.75 * (ROOM[2] - ROOM[0])
    assert f"S at ({start[0]:g}, {start[1]:g})" in placed
    assert s.route.reachable
    # it reopens from the scene directory with the same S and T
    again = load_scene(app.store.dir / "tb-lab.json")
    assert (again.start, again.target) == (start, target)


def test_zip_with_start_and_target_in_its_yaml_keeps_them(tab):
    browser, s, _ = tab
    assert s.wait_idle(30)
    extra = f"start: [{FREE_S[0]}, {FREE_S[1]}]\ntarget: [{FREE_T[0]}, {FREE_T[1]}]\n"
    upload(browser, s.panels.edit.upload, "maps.zip",  # in a folder, as zip tools make them
           zip_bytes({"maps/": b"", "maps/lab.yaml": slam_yaml(extra=extra),
                      "maps/lab.pgm": slam_pgm()}))
    opened(s)
    check_working(s)
    assert s.endpoints == {"S": FREE_S, "T": FREE_T}
    assert "S and T placed" not in browser.notifications()


@pytest.mark.parametrize("first", ["yaml", "image"])
def test_yaml_and_image_one_after_the_other(tab, first):
    browser, s, _ = tab
    assert s.wait_idle(30)
    files = {"yaml": ("lab.yaml", slam_yaml()), "image": ("lab.pgm", slam_pgm())}
    order = [first, "image" if first == "yaml" else "yaml"]
    upload(browser, s.panels.edit.upload, *files[order[0]])
    wait_for(lambda: "Map upload" in browser.notifications())
    want = "now upload its image lab.pgm" if first == "yaml" else "now upload the map's YAML"
    assert any(want in b for b in bodies(browser)), bodies(browser)
    assert s.scene.name == "paper"  # half a map opens nothing
    upload(browser, s.panels.edit.upload, *files[order[1]])
    opened(s)
    check_working(s)
    assert s.entry.startswith("user/lab")


def test_two_files_waiting_are_both_served_by_one_request(tab):
    """Upload requests coalesce (the latest wins) while the worker is busy; the files wait
    in the panel's inbox, so a YAML and its image that arrive before the worker serves the
    first both count."""
    from viser import UploadedFile

    browser, s, _ = tab
    assert s.wait_idle(30)
    uploads = s.panels.edit.uploads
    uploads.put(UploadedFile("lab.yaml", slam_yaml()), None)
    uploads.put(UploadedFile("lab.pgm", slam_pgm()), None)
    s.request("upload", None, None)
    opened(s)
    check_working(s)


def test_a_scene_file_in_a_zip(tab):
    browser, s, _ = tab
    assert s.wait_idle(30)
    maze = load_scene("maze").to_dict()
    upload(browser, s.panels.edit.upload, "maze.zip", zip_bytes({"maze.json": json.dumps(
        maze).encode()}))
    opened(s, "maze")
    check_working(s)
    assert s.scene.to_dict()["obstacles"] == maze["obstacles"]


def _bomb() -> bytes:
    """A zip that declares its true size: 3 MiB of zeros in ~3 KiB."""
    return zip_bytes({"lab.yaml": slam_yaml(), "lab.pgm": b"\0" * (3 * 1024 * 1024)})


def _lying_bomb() -> bytes:
    """A zip whose central directory says its member is small: zipfile stops at the declared
    size and finds the CRC wrong; never more than the limit is inflated."""
    data = bytearray(_bomb())
    real = (3 * 1024 * 1024).to_bytes(4, "little")
    k = data.rfind(real)  # the central directory's uncompressed size of lab.pgm
    data[k:k + 4] = (1000).to_bytes(4, "little")
    return bytes(data)


def _cut() -> bytes:
    data = zip_bytes({"lab.yaml": slam_yaml(), "lab.pgm": slam_pgm()})
    return data[:len(data) // 2]


def _png(img) -> bytes:
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(img).save(out, format="PNG")
    return out.getvalue()


def _pixel_bomb() -> bytes:
    """36 million free cells in a 50 KiB PNG (the loader's limit: 4 million)."""
    return zip_bytes({"m.yaml": slam_yaml("m.png"), "m.png": _png(
        np.full((6000, 6000), 254, np.uint8))})


def _noise() -> bytes:
    """600 x 600 cells of noise: 76 000 runs of occupied cells the loader would union for
    seconds (the viewer takes 25 000)."""
    rng = np.random.default_rng(3)
    return zip_bytes({"m.yaml": slam_yaml("m.png"), "m.png": _png(
        np.where(rng.random((600, 600)) < 0.3, 0, 254).astype(np.uint8))})


def _evil_member() -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        zf.writestr("lab.yaml", slam_yaml())
        zf.writestr(zipfile.ZipInfo("../../lab.pgm"), slam_pgm())
    return out.getvalue()


REFUSALS = {
    "absolute image": ("abs.zip", lambda tmp: zip_bytes({
        "lab.yaml": slam_yaml(str(tmp / "lab.pgm")), "lab.pgm": slam_pgm()}),
        "must be a relative name inside the upload"),
    "dot-dot image": ("up.zip", lambda tmp: zip_bytes({
        "lab.yaml": slam_yaml("../lab.pgm"), "lab.pgm": slam_pgm()}), "no '..'"),
    "image not in the zip": ("half.zip", lambda tmp: zip_bytes({"lab.yaml": slam_yaml()}),
                             "lab.pgm is not in the upload"),
    "zip bomb": ("bomb.zip", lambda tmp: _bomb(), "more than the upload limit"),
    "lying zip bomb": ("liar.zip", lambda tmp: _lying_bomb(), "liar.zip: not a readable zip"),
    "too many members": ("many.zip", lambda tmp: zip_bytes(
        {f"f{k}.txt": b"x" for k in range(9)}), "9 files, more than the limit of 8"),
    "member leaving the bundle": ("evil.zip", lambda tmp: _evil_member(), "'..' in the path"),
    "not a zip": ("junk.zip", lambda tmp: b"PK\x03\x04 this is no zip" * 50,
                  "not a readable zip"),
    "truncated zip": ("cut.zip", lambda tmp: _cut(), "not a readable zip"),
    "wrong image": ("text.zip", lambda tmp: zip_bytes({"lab.yaml": slam_yaml(),
                                                       "lab.pgm": b"hello, not pixels"}),
                    "not a readable image"),
    "two maps": ("two.zip", lambda tmp: zip_bytes({"a.yaml": slam_yaml(), "b.yaml": slam_yaml(),
                                                   "lab.pgm": slam_pgm()}), "2 map YAML files"),
    "bad yaml": ("bad.zip", lambda tmp: zip_bytes({"lab.yaml": b"image: [unclosed\n",
                                                   "lab.pgm": slam_pgm()}), "invalid YAML"),
    "yaml with absolute image, alone": ("lab.yaml", lambda tmp: slam_yaml("/etc/passwd"),
                                        "must be a relative name"),
    "empty zip": ("empty.zip", lambda tmp: b"", "not a readable zip"),
    "pixel bomb": ("pixels.zip", lambda tmp: _pixel_bomb(),
                   "6000 x 6000 cells, more than the viewer's upload limit of 4000000 cells"),
    "noise": ("noise.zip", lambda tmp: _noise(), "more than the viewer's upload limit of 25000"),
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_refused_uploads_leave_the_session_working(tab, tmp_path, caplog, case):
    name, make, words = REFUSALS[case]
    # a valid image beside the test: an absolute image name would open it if it were read
    (tmp_path / "lab.pgm").write_bytes(slam_pgm())
    browser, s, _ = tab
    assert s.wait_idle(30)
    with caplog.at_level(logging.WARNING):
        upload(browser, s.panels.edit.upload, name, make(tmp_path))
        wait_for(lambda: "Not possible" in browser.notifications())
        assert s.wait_idle(30)
    refusal = next(b for m, b in zip(browser.notifications(), bodies(browser))
                   if m == "Not possible")
    assert words in refusal, refusal
    assert "\n" not in refusal and "antlink-map-" not in refusal  # no temporary path shown
    assert s.scene.name == "paper"
    check_working(s)
    assert not any(r.exc_info for r in caplog.records)
    # and the tab still takes a good map
    upload(browser, s.panels.edit.upload, "ok.zip",
           zip_bytes({"lab.yaml": slam_yaml(), "lab.pgm": slam_pgm()}))
    opened(s)
    check_working(s)


def test_a_huge_single_file_is_refused_by_its_size(tab):
    browser, s, _ = tab
    assert s.wait_idle(30)
    upload(browser, s.panels.edit.upload, "huge.pgm", b"P5 " + b"\0" * (2 * 1024 * 1024), 8)
    wait_for(lambda: "Not possible" in browser.notifications())
    assert any("upload limit" in b for b in bodies(browser))
    check_working(s)
