"""planner/formats/userscenes.py: names, atomic writes, autosaves, entries, loading identically."""

from __future__ import annotations

import os

import pytest

from planner.formats.load import load_scene
from planner.formats.userscenes import (
    MAX_AUTOSAVES,
    UserScenes,
    atomic_write,
    check_name,
    default_dir,
)
from planner.scene.edit import add_obstacle
from planner.scene.errors import SceneError


@pytest.fixture
def store(tmp_path):
    return UserScenes(tmp_path / "scenes")


def edited():
    return add_obstacle(load_scene("paper"), [(90.0, 90.0), (110.0, 90.0), (100.0, 110.0)])


def test_default_dir_is_the_users_data_dir(monkeypatch, tmp_path):
    monkeypatch.delenv("ANTLINK_SCENES_DIR", raising=False)
    d = default_dir()
    assert d.name == "scenes" and "antlink" in str(d)
    assert UserScenes().dir == d
    monkeypatch.setenv("ANTLINK_SCENES_DIR", str(tmp_path))
    assert UserScenes().dir == tmp_path


@pytest.mark.parametrize("name, stem", [
    ("my room", "my room"), ("  lab-2.json ", "lab-2"), ("A_1+b", "A_1+b")])
def test_good_names(name, stem):
    assert check_name(name) == stem


@pytest.mark.parametrize("name, words", [
    ("", "name first"), ("   ", "name first"), ("../etc/passwd", "no / or .."),
    ("a/b", "no / or .."), ("..", "no / or .."), ("a..b", "no / or .."), (".hidden", "starting"),
    ("x" * 65, "more than 64"), ("a\x00b", "letters"), ("autosave-x", "viewer's own"),
    ("C:\\x", "letters"), (3, "must be text")])
def test_bad_names(name, words):
    with pytest.raises(SceneError) as err:
        check_name(name)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_save_and_load_identically(store):
    scene = edited()
    entry = store.save(scene, "my room")
    assert entry == "user/my room" and entry in store.entries()
    again = store.load(entry)
    assert again.to_dict() == scene.to_dict()
    assert load_scene(store.dir / "my room.json").to_dict() == scene.to_dict()  # a scene file


def test_autosave_entries_newest_first_and_pruned(store):
    scene = edited()
    entries = []
    for k in range(MAX_AUTOSAVES + 5):
        e = store.new_autosave("paper")
        store.autosave(scene, e)
        os.utime(store.path(e), (1e9 + k, 1e9 + k))
        entries.append(e)
    listed = store.entries()
    assert len(listed) <= MAX_AUTOSAVES
    assert listed[0] == entries[-1] and entries[0] not in listed
    assert store.load(listed[0]).to_dict() == scene.to_dict()


def test_entries_of_a_missing_dir_are_empty(tmp_path):
    assert UserScenes(tmp_path / "nowhere").entries() == []


@pytest.mark.parametrize("entry", ["paper", "user/../x", "user/", "user/a/b", None, "user/.x"])
def test_foreign_entries_refused(store, entry):
    with pytest.raises(SceneError):
        store.path(entry)


def test_a_deleted_scene_is_a_one_line_refusal(store):
    entry = store.save(edited(), "gone")
    (store.dir / "gone.json").unlink()
    with pytest.raises(SceneError, match="is gone"):
        store.load(entry)


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path, monkeypatch):
    p = tmp_path / "x.json"
    atomic_write(p, b"old")

    def boom(*_a):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write(p, b"new")
    assert p.read_bytes() == b"old"
    assert [q.name for q in tmp_path.iterdir()] == ["x.json"]  # no temporary file left
