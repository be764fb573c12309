"""Handlers of the edit tab's file requests: Save as, download, upload, Random, reopen the
last autosave, and the autosave itself (into :mod:`planner.formats.userscenes`'s directory).

An upload is checked like a file given to ``antlink solve`` (it is loaded with
:func:`planner.formats.load.load_scene` from a private temporary directory, so every limit and check
of the loader applies), plus the viewer's own limits: its size and obstacle count. A ROS map
comes as one zip of its YAML and image, or as the YAML and the image one after the other
(either first; :class:`viewer.edit.map_files.MapParts` keeps the first until the second comes,
in the session's inbox :class:`viewer.edit.uploads.Uploads`);
its image is read from the upload only (:mod:`viewer.edit.map_files`).
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.formats.endpoints import placed_note
from planner.formats.load import load_scene
from planner.formats.userscenes import PREFIX, UserScenes, check_name, scene_bytes
from planner.scene.errors import SceneError
from planner.scene.model import Scene
from viewer.edit.editor import open_scene
from viewer.edit.map_files import (
    IMAGE_SUFFIXES,
    MAP_SUFFIXES,
    bundle_from_zip,
    read_map_bundle,
)
from viewer.edit.uploads import MAX_UPLOAD_BYTES

if TYPE_CHECKING:
    from viewer.session import Session

MAX_UPLOAD_OBSTACLES = 400
"""Most obstacles of an uploaded scene: its free space is built in the tab's worker."""
UPLOAD_SUFFIXES = frozenset({".json", ".geojson", ".wkt", ".txt"})
"""Scene files (one upload each)."""
ACCEPTED = UPLOAD_SUFFIXES | MAP_SUFFIXES | IMAGE_SUFFIXES | {".zip"}


def on_random(session: Session, _value: Any, client: Any) -> None:
    from planner.scene.random import random_scene

    panel = session.panels.edit
    n, seed = int(panel.random_n.value), int(panel.random_seed.value)
    scene = random_scene(n, seed)
    entry = None
    if session.editor.store is not None:
        entry = session.editor.store.new_autosave(f"random-{n}-{seed}")
        session.editor.store.autosave(scene, entry)
    open_scene(session, scene, entry, client, f"random scene ({n} obstacles, seed {seed})")
    panel.random_seed.value = seed + 1  # the next click gives another scene


def on_save_as(session: Session, value: Any, client: Any) -> None:
    editor = session.editor
    if editor.store is None:
        raise SceneError("this server has no scene directory")
    stem = check_name(value)
    scene = replace(editor.scene, name=stem)
    entry = editor.store.save(scene, stem)
    if editor.stack is not None:
        editor.stack.apply(scene)  # the name is part of the scene (undo gives the old one back)
    session.show_choices(entry)
    session.notify(client, "Saved", f"{entry} ({editor.store.dir / (stem + '.json')})",
                   color="green")
    editor.show(f"Saved as **{entry}**.")


def on_download(session: Session, _value: Any, client: Any) -> None:
    scene = session.editor.scene
    name = Path(session.entry).name.replace(" ", "_") if session.entry else scene.name
    data = scene_bytes(scene)
    for browser in ([client] if client is not None else session.clients()):
        browser.send_file_download(f"{name}.json", data, save_immediately=True)


def on_upload(session: Session, value: Any, client: Any) -> None:
    """Serve every waiting upload, each refused on its own (a notification each)."""
    uploads = session.panels.edit.uploads
    if value is not None:  # a request made with the file itself
        uploads.put(value, client)
    for name, content, by in uploads.take():
        session.serve("upload_file", (name, content), by)


def on_upload_file(session: Session, value: Any, client: Any) -> None:
    """One uploaded file: a scene file, a zip (a map, or one scene file), or half a map."""
    name, content = value
    shown = Path(str(name).replace("\\", "/")).name or "upload"
    if isinstance(content, int):
        raise SceneError(f"{shown}: {content} bytes, more than the upload limit of "
                         f"{MAX_UPLOAD_BYTES // (1024 * 1024)} MiB")
    if not isinstance(content, bytes):
        raise ValueError("the upload carried no file")
    suffix = Path(shown).suffix.lower()
    if suffix not in ACCEPTED:
        raise SceneError(f"{shown}: not a scene file (expected a scene file "
                         f"{', '.join(sorted(UPLOAD_SUFFIXES))}, a ROS map's .yaml and its "
                         f"image, or a .zip of both)")
    if suffix == ".zip":
        _open_zip(session, shown, content, client)
    elif suffix in MAP_SUFFIXES or suffix in IMAGE_SUFFIXES:
        got = session.panels.edit.uploads.parts.add(shown, content)
        if isinstance(got, str):
            session.notify(client, "Map upload", got, color="blue")
            session.editor.show(f"ROS map: {got}.")
            return
        files, yaml_name = got
        scene, placed = read_map_bundle(files, yaml_name, yaml_name)
        _open_upload(session, scene, yaml_name, client, placed)
    else:
        _open_upload(session, _scene_file(shown, suffix, content), shown, client, ())


def _scene_file(shown: str, suffix: str, content: bytes) -> Scene:
    """A scene file read by the loader from a private temporary directory."""
    with tempfile.TemporaryDirectory(prefix="antlink-upload-") as tmp:
        path = Path(tmp) / f"upload{suffix}"
        path.write_bytes(content)
        try:
            return load_scene(path)
        except SceneError as exc:
            raise SceneError(str(exc).replace(str(path), shown)) from None


def _open_zip(session: Session, shown: str, content: bytes, client: Any) -> None:
    """A zip: a ROS map (one YAML and its image), else a single scene file."""
    files = bundle_from_zip(shown, content, MAX_UPLOAD_BYTES)
    maps = sorted(n for n in files if Path(n).suffix.lower() in MAP_SUFFIXES)
    scenes = sorted(n for n in files if Path(n).suffix.lower() in UPLOAD_SUFFIXES - {".txt"})
    if len(maps) == 1:
        scene, placed = read_map_bundle(files, maps[0], shown)
        _open_upload(session, scene, shown, client, placed)
    elif not maps and len(scenes) == 1:
        name = scenes[0]
        scene = _scene_file(f"{shown}/{name}", Path(name).suffix.lower(), files[name])
        _open_upload(session, scene, Path(name).name, client, ())
    else:
        found = f"{len(maps)} map YAML files" if maps else "no map YAML and no scene file"
        raise SceneError(f"{shown}: a zip must hold one ROS map (its .yaml and its image) or "
                         f"one scene file; found {found}")


def _open_upload(session: Session, scene: Scene, shown: str, client: Any,
                 placed: tuple[str, ...]) -> None:
    """Open an uploaded scene in the tab, kept in the scene directory under its name."""
    editor = session.editor
    if len(scene.obstacles) > MAX_UPLOAD_OBSTACLES:
        raise SceneError(f"{shown}: {len(scene.obstacles)} obstacles, more than the viewer's "
                         f"upload limit of {MAX_UPLOAD_OBSTACLES} (antlink solve takes it)")
    note = placed_note(scene, placed) if placed else ""  # names the map's YAML
    scene = replace(scene, source=shown)
    entry = None
    if editor.store is not None:
        entry = editor.store.save(scene, _free_stem(editor.store, Path(shown).stem))
    open_scene(session, scene, entry, client, f"uploaded {shown}")
    if note:
        session.notify(client, "S and T placed", f"{note}: drag them, type them in the Scene tab "
                 f"or click to place them", color="blue")


def on_restore(session: Session, _value: Any, client: Any) -> None:
    editor = session.editor
    autos = [e for e in (editor.store.entries() if editor.store else [])
             if e.startswith(PREFIX + "autosave-")]
    if not autos:
        raise SceneError("no autosave yet: edits are autosaved as you make them")
    session.serve("scene", autos[0], client)  # the newest autosave, opened like a picked scene


def on_autosave(session: Session, _value: Any, _client: Any) -> None:
    session.editor.write()


def _free_stem(store: UserScenes, stem: str) -> str:
    try:
        stem = check_name(stem)
    except SceneError:
        stem = "upload"
    taken = set(store.entries())
    if PREFIX + stem not in taken:
        return stem
    k = 2
    while f"{PREFIX}{stem}-{k}" in taken:
        k += 1
    return f"{stem}-{k}"
